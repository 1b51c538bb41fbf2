# One run-output path for offline and live runs (trav::RunLoop + RunOutputs, run_outputs.hpp): the same
# frames.jsonl record keys, a mask per record, params.yaml and summary.json, whether the frames came
# from sim:office (playback) or sim-live:office (live, LiveRunner's pipeline thread); a live run
# without --out writes nothing; a registry error names the scheme.
source "$(dirname "$0")/lib.sh"
"$BIN/trav-run" -q --source "sim:office?frames=3" --out off > off.txt 2>&1
"$BIN/trav-run" --source "sim-live:office?loop=3" --seconds 1.5 --out live > live.txt 2> live_err.txt
check "offline: 3 frames.jsonl records" test "$(wc -l < off/frames.jsonl)" -eq 3
check "live: frames.jsonl records for the frames processed" \
  test "$(wc -l < live/frames.jsonl)" -eq "$(sed -n 's/^frames processed: \([0-9]*\).*/\1/p' live.txt)"
# A real-time figure: release builds only (under a sanitizer a live frame costs ~80 ms of CPU).
if [ -z "${TRAV_SANITIZE:-}" ]; then
  check "live: at least 10 frames in 1.5 s" test "$(wc -l < live/frames.jsonl)" -ge 10
else
  check "live: frames processed ($TRAV_SANITIZE build: no real-time figure)" \
    test "$(wc -l < live/frames.jsonl)" -ge 1
fi
# Same keys in the same order for an ok frame (DESIGN.md fixes them; a frame that is not ok adds
# "reason"), offline and live, "scenario" included: --preset auto runs the ScenarioSelector in both
# (issue 11 §3).
off_keys=$(jq -c -s '[.[] | select(.status == "ok")][0] | keys_unsorted' off/frames.jsonl)
live_keys=$(jq -c -s '[.[] | select(.status == "ok")][0] | keys_unsorted' live/frames.jsonl)
check "frames.jsonl keys of an ok frame are the same offline and live ($off_keys)" \
  test -n "$off_keys" -a "$off_keys" = "$live_keys"
check "both records end with the scenario ($off_keys)" bash -c "echo '$off_keys' | grep -q ',\"scenario\"\]$'"
check "live: one mask per record" test "$(ls live/masks | wc -l)" -eq "$(wc -l < live/frames.jsonl)"
check "live: every record's mask exists" \
  bash -c 'jq -r .stamp live/frames.jsonl | while read -r s; do test -f "live/masks/$s.png" || exit 1; done'
check "live: params.yaml and summary.json" test -s live/params.yaml -a -s live/summary.json
check "summary.json run keys are the same offline and live" \
  test "$(jq -c '.run | keys_unsorted' off/summary.json)" = "$(jq -c '.run | keys_unsorted' live/summary.json)"
check "live: summary counts the records" \
  test "$(jq .run.frames live/summary.json)" -eq "$(wc -l < live/frames.jsonl)"
# The live twin carries no truth (SimLiveRig): the scoring shared with offline says nothing then.
check "offline scores the simulator's truth" bash -c "jq -e '.evaluation.frames == 3' off/summary.json > /dev/null"
check "live has no truth and no score" bash -c '! grep -q "^ground truth" live.txt && jq -e "has(\"evaluation\") | not" live/summary.json > /dev/null'
check "live: results line" grep -q "^results: .*/live (masks/, frames.jsonl, summary.json)" live.txt
mkdir quiet && cd quiet
"$BIN/trav-run" --source "sim-live:office?loop=2" --seconds 0.5 > out.txt 2>&1
check "live without --out writes no folder" test "$(ls | tr '\n' ' ')" = "out.txt "
cd ..
expect_fatal "an unknown scheme is named" "unknown scheme 'kinect'" -- --source kinect:0
expect_fatal "a malformed option is named" "option 'frames' given twice" -- --source "sim:office?frames=1&frames=2"
expect_fatal "an IMU scheme is not a --source" "not a playback source" -- --source lpms:/dev/null
finish
