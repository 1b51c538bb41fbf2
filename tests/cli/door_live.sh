# Issue 13 live: trav-run --source sim-live:doors (the walk up to a closed, an open and an ajar door,
# looped) with the doors stage on and announce.mode on_request. Without a request nothing is
# announced; SIGUSR1 sent to the run (kill -USR1 on the PID this script started) while doors are
# in view is answered: "doors announced" >= 1, at most one per request, and frames.jsonl shows the
# doors the requests were answered from.
source "$(dirname "$0")/lib.sh"
"$BIN/trav-run" -q --source "sim:doors?frames=1" --out r0 > /dev/null
sed -e "/^doors:/,/^[a-z]/ s/^\( *enabled:\).*/\1 1/" \
    -e "/^announce:/,/^[a-z]/ s/^\( *mode:\).*/\1 on_request/" r0/params.yaml > doors.yaml
check "params.yaml: doors on, announce on request" \
  bash -c 'grep -q "^ *enabled: 1$" doors.yaml && grep -q "^ *mode: on_request$" doors.yaml'
"$BIN/trav-run" --source "sim-live:doors?loop=54" --config doors.yaml --seconds 4 --out quiet \
  > quiet.txt
check "no request: no announcement" grep -q "^doors announced: 0$" quiet.txt
"$BIN/trav-run" --source "sim-live:doors?loop=54" --config doors.yaml --seconds 5 --out asked \
  > asked.txt &
pid=$!
# The loop is rendered before the run starts; the run says when SIGUSR1 is taken.
for _ in $(seq 1 600); do
  grep -q "^doors: SIGUSR1" asked.txt && break
  kill -0 "$pid" 2>/dev/null || break
  sleep 0.1
done
check "the run says how to ask" grep -q "^doors: SIGUSR1 (kill -USR1 $pid)" asked.txt
sleep 1
sent=0
while kill -0 "$pid" 2>/dev/null && [ "$sent" -lt 8 ]; do
  kill -USR1 "$pid" 2>/dev/null && sent=$((sent + 1))
  sleep 0.4
done
wait "$pid"
n=$(sed -n 's/^doors announced: \([0-9]*\)$/\1/p' asked.txt)
echo "requests sent: $sent, doors announced: ${n:-none}"
check "requests while doors are in view are answered, at most once each" \
  test -n "$n" -a "${n:-0}" -ge 1 -a "${n:-0}" -le "$sent"
check "frames.jsonl shows the doors" python3 -c '
import json, sys
n = sum(1 for l in open("asked/frames.jsonl") if (json.loads(l).get("doors") or []))
print("records with doors:", n); sys.exit(0 if n >= 2 else 1)'
finish
