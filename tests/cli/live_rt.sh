# Live trav-run --rt-priority: SCHED_FIFO for the pipeline and audio threads where permitted; where
# not (no CAP_SYS_NICE, rtprio limit 0), one line says why and the run goes on (exit 0).
source "$(dirname "$0")/lib.sh"
set +e
"$BIN/trav-run" --source "sim-live:office?loop=3" --seconds 1 --rt-priority 5 --wav a.wav > out.txt 2> err.txt
rc=$?
set -e
check "--rt-priority run exits 0 (exit $rc)" test "$rc" -eq 0
check "the outcome for the pipeline thread is said" grep -Eq "^real-time priority: pipeline thread (SCHED_FIFO priority 5|not granted: .*CAP_SYS_NICE)" out.txt
check "the outcome for the audio thread is said" grep -Eq "^real-time priority: audio thread (SCHED_FIFO priority 5|not granted: .*CAP_SYS_NICE)" out.txt
if command -v setpriv > /dev/null && setpriv --bounding-set=-sys_nice true 2> /dev/null; then
  set +e
  setpriv --bounding-set=-sys_nice --inh-caps=-sys_nice "$BIN/trav-run" --source "sim-live:office?loop=3" --seconds 1 \
    --rt-priority 5 --wav b.wav > out2.txt 2> err2.txt
  rc=$?
  set -e
  check "without CAP_SYS_NICE the run still exits 0 (exit $rc)" test "$rc" -eq 0
  check "and says the priority was not granted, and why" grep -q "^real-time priority: pipeline thread not granted: SCHED_FIFO priority 5: Operation not permitted" out2.txt
  check "frames were processed anyway" grep -Eq "^frames processed: [1-9]" out2.txt
else
  echo "skip - setpriv cannot drop CAP_SYS_NICE here"
fi
expect_fatal "an out-of-range priority is a clear error" "realtime_priority = 100" -- --source "sim-live:office?loop=2" --seconds 1 --rt-priority 100
finish
