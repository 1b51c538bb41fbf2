# Issue 14 s3: sonify.sectors other than 5 made every --wav run (offline and live) exit 2
# ("AudioRenderer::update: 3 cues, expected 5"). The instrument profile now follows the sector
# count (1..7); other counts are refused before the first frame, with the reason.
source "$(dirname "$0")/lib.sh"
"$BIN/trav-run" -q --source "sim:corridor?frames=2" --out r0 > /dev/null
with_sectors() { sed "/^sonify:/,/^[a-z]/ s/^\( *sectors:\).*/\1 $1/" r0/params.yaml > "p$1.yaml"; }
rms_of() { sox "$1" -n stat 2>&1 | awk '/RMS +amplitude/ { print $3 }'; }
for n in 1 3 7; do
  with_sectors "$n"
  check "params.yaml has sectors: $n" grep -q "^ *sectors: $n$" "p$n.yaml"
  set +e
  "$BIN/trav-run" -q --source "sim:corridor?frames=20" --config "p$n.yaml" --wav "off$n.wav" \
      --out "r$n" > /dev/null 2> "err$n.txt"
  rc=$?
  set -e
  check "offline --wav with $n sectors runs (exit $rc)" test "$rc" -eq 0
  check "offline --wav with $n sectors is not silent (RMS $(rms_of "off$n.wav"))" \
      awk -v r="$(rms_of "off$n.wav")" 'BEGIN { exit !(r > 0.001) }'
done
with_sectors 3
set +e
"$BIN/trav-run" --source "sim-live:office?loop=3" --seconds 1 --config p3.yaml --wav live3.wav \
    > live3.txt 2> live3.err
rc=$?
set -e
check "live run with 3 sectors and --wav (exit $rc)" test "$rc" -eq 0
check "live run with 3 sectors is not silent (RMS $(rms_of live3.wav))" \
    awk -v r="$(rms_of live3.wav)" 'BEGIN { exit !(r > 0.001) }'
with_sectors 9
expect_fatal "9 sectors are refused with the reason" "sonify.sectors = 9" -- \
    --source "sim:corridor?frames=20" --config p9.yaml --wav off9.wav --out r9
check "... before any frame is processed" test ! -s r9/frames.jsonl
expect_fatal "9 sectors are refused live too" "sonify.sectors = 9" -- \
    --source "sim-live:office?loop=3" --seconds 1 --config p9.yaml --wav live9.wav
finish
