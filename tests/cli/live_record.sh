# Live trav-run: --record on its own writer thread (every completed frame set is written or listed
# as dropped, never silently lost; the recording plays back), and reopening a camera that went
# (Gone) once the device is back.
source "$(dirname "$0")/lib.sh"
set +e
"$BIN/trav-run" --source "sim-live:office?loop=6" --seconds 3 --record rec > out.txt 2> err.txt
rc=$?
set -e
check "live --record exits 0 (exit $rc)" test "$rc" -eq 0
line=$(grep '^recording: rec:' out.txt || true)
echo "     $line"
written=$(echo "$line" | sed -n 's/.*: \([0-9]*\) frames written of \([0-9]*\) completed, \([0-9]*\) dropped.*/\1/p')
completed=$(echo "$line" | sed -n 's/.*: \([0-9]*\) frames written of \([0-9]*\) completed, \([0-9]*\) dropped.*/\2/p')
dropped=$(echo "$line" | sed -n 's/.*: \([0-9]*\) frames written of \([0-9]*\) completed, \([0-9]*\) dropped.*/\3/p')
check "the run reports written / completed / dropped" test -n "$written" -a -n "$completed" -a -n "$dropped"
check "3 s at 30 fps completes most of its 90 frame sets (>= 45 on a loaded machine)" test "${completed:-0}" -ge 45
check "written + dropped = completed" test $((written + dropped)) -eq "${completed:-0}"
check "rgb.txt holds the written frames" test "$(grep -vc '^#' rec/rgb.txt)" -eq "${written:-0}"
check "dropped.txt lists the dropped frames" test "$(grep -c ' \(queue_full\|writer_failed\)$' rec/dropped.txt || true)" -eq "${dropped:-0}"
unmatched=$(sed -n 's/.*unmatched frames \([0-9]*\).*/\1/p' out.txt)
check "dropped.txt lists the frames the sync could not complete (${unmatched:-?} unmatched)" test "$(grep -c ' unmatched$' rec/dropped.txt || true)" -eq "${unmatched:--1}"
check "dropped.txt ends with the totals" grep -q "^# end: $written frames recorded, $dropped dropped" rec/dropped.txt
if [ "${dropped:-0}" -gt 0 ]; then
  check "drops are said on stderr" grep -q "the writer cannot keep up" err.txt
fi
"$BIN/trav-run" -q --source rec:rec --out play > /dev/null
check "the live recording plays back frame for frame" test "$(wc -l < play/frames.jsonl)" -eq "${written:-0}"
expect_fatal "bad --record-queue is a clear error" "queue_capacity = 0" -- --source "sim-live:office?loop=2" --seconds 1 --record rec2 --record-queue 0

# The camera goes (Gone) at 1 s and is back at 2 s: reopened with the backoff, frames again after.
set +e
"$BIN/trav-run" --source "sim-live:office?loop=6&unplug=1&gone=1&replug=2" --seconds 3.5 --reopen-first-ms 100 --reopen-max-ms 400 > out2.txt 2> err2.txt
rc=$?
set -e
check "reopen run exits 0 (exit $rc)" test "$rc" -eq 0
check "the camera went" grep -q "\[event\] source_gone" err2.txt
check "reopen attempts failed while it was away" grep -q "\[event\] reopen_failed color: reopening the sensors (attempt 1): sim-live: camera not present" err2.txt
check "then it was reopened" grep -q "\[event\] reopened" err2.txt
check "the summary says so" grep -q "^reopened: 1 time(s)" out2.txt
# With --no-reopen the camera stays gone: the audio stays in no data to the end.
"$BIN/trav-run" --source "sim-live:office?loop=6&unplug=1&gone=1&replug=2" --seconds 2.5 --no-reopen > out3.txt 2> err3.txt
check "--no-reopen: no reopen" sh -c '! grep -q "reopen" err3.txt && ! grep -q "^reopened" out3.txt'
finish
