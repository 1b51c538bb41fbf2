# Fatal problems: non-zero exit and one clear line naming the file and the reason.
# A single corrupt or missing frame: that frame's record has a non-ok status and the run goes on.
source "$(dirname "$0")/lib.sh"
expect_fatal "missing folder" "/nonexistent/seq" -- --source tum:/nonexistent/seq --calib tum-fr1
expect_fatal "unknown scheme" "unknown scheme" -- --source foo:bar
expect_fatal "unknown simulator scene" "office" -- --source sim:moon

# A small TUM folder made from the real frames in shared/data.
mk_tum() {
  local d="$1"; mkdir -p "$d/rgb" "$d/depth"
  # rgbd_slambook_tum_desk: 1.png colour, 1_depth.png uint16 depth /5000 (see its README).
  cp "$DATA/rgbd_slambook_tum_desk/1.png" "$d/rgb/1.000000.png"
  cp "$DATA/rgbd_slambook_tum_desk/1_depth.png" "$d/depth/1.000000.png"
  cp "$d/rgb/1.000000.png" "$d/rgb/1.033333.png"; cp "$d/depth/1.000000.png" "$d/depth/1.033333.png"
  cp "$d/rgb/1.000000.png" "$d/rgb/1.066667.png"; cp "$d/depth/1.000000.png" "$d/depth/1.066667.png"
  printf '# color images\n1.000000 rgb/1.000000.png\n1.033333 rgb/1.033333.png\n1.066667 rgb/1.066667.png\n' > "$d/rgb.txt"
  printf '# depth maps\n1.000000 depth/1.000000.png\n1.033333 depth/1.033333.png\n1.066667 depth/1.066667.png\n' > "$d/depth.txt"
  # Camera pitched down ~25 deg, at rest, in the TUM accelerometer axes (x left, y up, z forward; docs/formats.md).
  : > "$d/accelerometer.txt"
  awk 'BEGIN { for (i = 0; i <= 40; ++i) printf "%.6f 0.0 8.9 -4.1\n", 0.95 + i * 0.003 }' > "$d/accelerometer.txt"
}
mk_tum seq
expect_fatal "TUM folder without calib.yaml or preset" "calib" -- --source tum:seq
cat > seq/calib.yaml <<'Y'
%YAML:1.0
color: { width: 640, height: 480, fx: "five hundred", fy: 521.0, cx: 325.1, cy: 249.7 }
depth: { scale: 0.0002, registered_to_color: 1 }
rig: { camera_height: -1.5 }
Y
expect_fatal "calib.yaml with a string where a number belongs" "color.fx" -- --source tum:seq
expect_fatal "calib.yaml with a negative camera height" "camera_height" -- --source tum:seq
printf '%%YAML:1.0\ncolor: { width: 640, height: [\n' > seq/calib.yaml
expect_fatal "malformed calib.yaml" "calib.yaml" -- --source tum:seq
rm seq/calib.yaml
expect_fatal "params.yaml that does not exist" "nope.yaml" -- --source tum:seq --calib tum-fr2 --config nope.yaml
mv seq/rgb.txt seq/rgb.txt.bak; mkdir seq/rgb.txt
expect_fatal "unreadable list file" "rgb.txt" -- --source tum:seq --calib tum-fr2
rmdir seq/rgb.txt; mv seq/rgb.txt.bak seq/rgb.txt

# One corrupt and one missing frame: records with a non-ok status, the run goes on.
printf 'not a png' > seq/rgb/1.033333.png
rm seq/depth/1.066667.png
set +e
"$BIN/trav-run" -q --source tum:seq --calib tum-fr2 --out run > out.txt 2> err.txt
rc=$?
set -e
check "run with a corrupt frame finishes (exit $rc)" test "$rc" -eq 0
check "three records" test "$(wc -l < run/frames.jsonl)" -eq 3
check "the corrupt frame is bad_frame" grep -q '"stamp":"1.033333","status":"bad_frame"' run/frames.jsonl
check "the frame without depth is not ok" sh -c "grep '\"stamp\":\"1.066667\"' run/frames.jsonl | grep -vq '\"status\":\"ok\"'"
check "no traversable pixel in the corrupt frame" sh -c "grep '\"stamp\":\"1.033333\"' run/frames.jsonl | grep -q '\"trav_px\":0,'"
check "its mask exists" test -s run/masks/1.033333.png
# Hostile input (issue 14): each of these crashed, hung, wrapped or exhausted memory before.
# `timeout` turns a regression into a failure instead of a hung test.
tf() { local what="$1" want="$2"; shift 3; expect_fatal "$what" "$want" -- "$@"; }
python3 -c 'print("a: " + "[" * 80000)' > deep.yaml
tf "calib.yaml nested 80000 deep (was a segfault)" "deep.yaml: malformed YAML: line 1" -- --source tum:seq --calib deep.yaml
printf '%%YAML:1.0\ncolor: { : 1 }\n' > flowmap.yaml
tf "calib.yaml with a malformed flow map (was an internal error)" "flowmap.yaml: malformed YAML" -- --source tum:seq --calib flowmap.yaml
printf '   -h\n0\n\n' > hang.yaml
set +e; timeout 20 "$BIN/trav-run" -q --source tum:seq --calib hang.yaml --out hangrun > out.txt 2> err.txt; rc=$?; set -e
check "the 9-byte calib.yaml ends at once with exit 2 (was a hang)" test "$rc" -eq 2
printf 'color: { width: 4294967936, height: 480, fx: 525, fy: 525, cx: 319.5, cy: 239.5 }\ndepth: { scale: 0.0002, registered_to_color: 1 }\n' > wrap.yaml
tf "calib.yaml width 4294967936 (was read as 640)" "integer '4294967936' is out of range" -- --source tum:seq --calib wrap.yaml
set +e; timeout 20 "$BIN/trav-run" -q --source tum:seq --calib /dev/zero --out zerorun > out.txt 2> err.txt; rc=$?; set -e
check "calib.yaml = /dev/zero is refused at once (was 10 GB in 90 s)" sh -c "test $rc -eq 2 && grep -q 'not a regular file' err.txt"
mkfifo fifo.yaml
set +e; timeout 20 "$BIN/trav-run" -q --source tum:seq --calib fifo.yaml --out fiforun > out.txt 2> err.txt; rc=$?; set -e
check "calib.yaml = a FIFO is refused at once (was blocked forever)" sh -c "test $rc -eq 2 && grep -q 'not a regular file' err.txt"
printf '%%YAML:1.0\nransac:\n  iterations: 4294967336\n' > wrap_params.yaml
tf "params.yaml with a wrapping integer" "wrap_params.yaml: malformed YAML: line 3" -- --source tum:seq --calib tum-fr2 --config wrap_params.yaml

# Time options and flag values: exit 2 with a message, before anything runs.
tf "--start-stamp 1e300" "--start-stamp" -- --source tum:seq --calib tum-fr2 --start-stamp 1e300 --out t1
tf "--start-stamp inf" "--start-stamp" -- --source tum:seq --calib tum-fr2 --start-stamp inf --out t1
tf "--start-stamp nan" "--start-stamp" -- --source tum:seq --calib tum-fr2 --start-stamp nan --out t1
tf "--start-stamp -3" "--start-stamp" -- --source tum:seq --calib tum-fr2 --start-stamp -3 --out t1
tf "--seconds -5" "--seconds" -- --source sim-live:office --seconds -5
tf "--seconds nan" "--seconds" -- --source sim-live:office --seconds nan
tf "--seconds inf" "--seconds" -- --source sim-live:office --seconds inf
tf "sim-live replug=inf" "replug=inf must be finite" -- --source 'sim-live:office?unplug=1&replug=inf' --seconds 2
tf "a non-number flag value exits 2, not CLI11's 105" "--frames" -- --source tum:seq --calib tum-fr2 --frames abc
tf "an unknown flag exits 2" "--no-such-flag" -- --source tum:seq --calib tum-fr2 --no-such-flag

# Output safety: never overwrite a file the run reads; refuse an empty --out.
tf "--out ''" "--out: must name a folder" -- --source tum:seq --calib tum-fr2 --out ''
mkdir -p D; printf '%%YAML:1.0\n# my comments\nransac:\n  iterations: 40\n' > D/params.yaml; cp D/params.yaml D/params.orig
tf "--config D/params.yaml --out D" "D/params.yaml: the run would overwrite this file it reads" -- --source tum:seq --calib tum-fr2 --config D/params.yaml --out D
check "the user's params.yaml is untouched" cmp -s D/params.yaml D/params.orig
tf "--config inside --out via another spelling" "the run would overwrite" -- --source tum:seq --calib tum-fr2 --config ./D/../D/params.yaml --out D/.

# A PNG header claiming 100000x100000: that frame is bad_frame, the run goes on (was exit 1).
mk_tum big
{ printf '\x89PNG\r\n\x1a\n\x00\x00\x00\x0dIHDR\x00\x01\x86\xa0\x00\x01\x86\xa0\x08\x02\x00\x00\x00'; head -c 64 /dev/zero; } > big/rgb/1.033333.png
set +e; "$BIN/trav-run" -q --source tum:big --calib tum-fr2 --out bigrun > out.txt 2> err.txt; rc=$?; set -e
check "a 100000x100000 PNG header does not end the run (exit $rc)" test "$rc" -eq 0
check "its frame is bad_frame" grep -q '"stamp":"1.033333","status":"bad_frame"' bigrun/frames.jsonl
finish
