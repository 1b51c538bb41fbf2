# Live trav-run --mode: stereo and dual on the simulator's rig with its stereo camera (sim-live
# renders the pair on request, and on its own for --mode stereo|dual|auto), every frame in the
# mode asked for, the depth from the pair; a mode the source cannot run is a clear error, never a
# quiet fall-back to another mode.
source "$(dirname "$0")/lib.sh"
for mode in stereo dual; do
  "$BIN/trav-run" -q --source "sim-live:office?loop=6" --mode "$mode" --seconds 2 --out "run_$mode" > "out_$mode.txt"
  check "live --mode $mode: frames written" test "$(wc -l < "run_$mode/frames.jsonl")" -ge 1
  check "live --mode $mode: every frame in $mode mode" \
    jq -se --arg m "$mode" 'all(.[]; .scenario.mode == $m)' "run_$mode/frames.jsonl"
  check "live --mode $mode: the report says $mode" grep -q "; $mode: --mode" "out_$mode.txt"
  if [ -z "${TRAV_SANITIZE:-}" ]; then
    # (a sanitizer build processes a frame or two in 2 s: no ok frame is promised there)
    check "live --mode $mode: ok frames with depth from the pair" \
      jq -se 'map(select(.status == "ok" and .density.stereo > 0.3)) | length >= 3' "run_$mode/frames.jsonl"
  fi
done
"$BIN/trav-run" -q --source "sim-live:office?loop=4" --seconds 1 --out run_structure > out_structure.txt
check "live default: structure mode" jq -se 'all(.[]; .scenario.mode == "structure")' run_structure/frames.jsonl
expect_fatal "live --mode stereo on a source without a pair" \
  "mode stereo: the live source 'sim-live:office?loop=4&stereo=0' gives no stereo pair (sim-live: add ?stereo=1)" -- \
  --source "sim-live:office?loop=4&stereo=0" --mode stereo --seconds 1
expect_fatal "live --mode dual on a source without a pair" "mode dual: the live source" -- \
  --source "sim-live:office?loop=4&stereo=0" --mode dual --seconds 1
expect_fatal "a params.yaml in stereo mode on a source without a pair" "mode stereo: the live source" -- \
  --source "sim-live:office?loop=4" --config run_stereo/params.yaml --seconds 1
finish
