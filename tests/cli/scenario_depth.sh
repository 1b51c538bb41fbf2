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
# ground.method cross-check: every stereo line says what the v-disparity ground found and whether it
# agreed with RANSAC's plane (it does on this scene: within 1.3 deg / 4 cm, pipeline_ground_test).
"$BIN/trav-run" -q --source "sim:office?frames=2" --mode stereo --out rg > /dev/null
sed "s/^   method: ransac/   method: cross-check/" rg/params.yaml > cross.yaml
check "the params.yaml names the ground method" grep -q "^   method: cross-check" cross.yaml
"$BIN/trav-run" -q --source "sim:office?frames=2&stereo=1" --config cross.yaml --out rc > /dev/null
check "cross-check lines carry ground_check, agreeing" \
  test "$(grep -c '"ground_check":{"method":"cross-check","vdisparity_status":"ok","roll_compensated":true,.*"compared":true,"agree":true' rc/frames.jsonl)" -eq 2
check "RANSAC-only lines have no ground_check" bash -c "! grep -q ground_check rg/frames.jsonl"
finish
