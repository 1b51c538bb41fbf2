# Issue 11 s3/s4: --mode auto writes the decision into every frames.jsonl line (env, light, mode,
# why) and the summary; --dump-depth writes the depth used (uint16 mm) and its source per pixel
# (0 none, 1 sensor, 2 stereo, 3 filled); stereo/dual lines carry the density breakdown.
source "$(dirname "$0")/lib.sh"
"$BIN/trav-run" -q --source "sim:office?frames=2" --mode auto --dump-depth --out ra > /dev/null
check "every line has the scenario" test "$(grep -c '"scenario":{"env":"indoor","light":"normal","mode":"dual","why":"indoor: rig.environment' ra/frames.jsonl)" -eq 2
check "dual lines have the density breakdown" grep -q '"density":{"sensor":' ra/frames.jsonl
check "the summary has the decision" grep -q '"switches": 0' ra/summary.json
check "depth/ has one 16-bit PNG per frame" test "$(file ra/depth/*.png | grep -c '16-bit grayscale')" -eq 2
check "depth_source/ has one 8-bit PNG per frame" test "$(file ra/depth_source/*.png | grep -c '8-bit grayscale')" -eq 2
"$BIN/trav-run" -q --source "sim:office?frames=1" --out rs > /dev/null
check "without --dump-depth no depth/ folder" test ! -e rs/depth
check "structure mode has no density key" bash -c "! grep -q '\"density\"' rs/frames.jsonl"
finish
