# trav-calibrate on OpenCV's real stereo views (shared/data/calib_opencv_chessboard: left01.jpg ...,
# right01.jpg ... in one folder, 9x6 inner corners, 25 mm): report.json keys of DESIGN.md, a
# calib.yaml that trav-run accepts for stereo and dual mode, and bad input that writes nothing.
source "$(dirname "$0")/lib.sh"
D="$DATA/calib_opencv_chessboard"
CAL="$BIN/trav-calibrate"

# Camera pitched down 22.5 deg at rest: the accelerometer reads g along world up, in camera axes
# (x right, y down, z forward) (0, -g cos 22.5, -g sin 22.5).
"$CAL" --left "$D" --right "$D" --board 9x6 --square 0.025 --user-height 1.80 --accel 0,-9.063,-3.754 \
  --out calib.yaml --report report.json > out.txt 2> err.txt
check "calib.yaml and report.json written" test -s calib.yaml -a -s report.json
check "report.json has the keys of DESIGN.md (and tilt)" \
  jq -e '(keys == ["cameras", "rejected", "stereo", "tilt"]) and ((.cameras | keys) == ["left", "right"])
         and ((.cameras.left | keys) == ["coverage", "per_view_px", "rms_px"])
         and ((.cameras.left.coverage | keys) == ["size", "skew", "x", "y"])
         and ((.stereo | keys) == ["baseline_m", "epipolar_px", "rms_px"])
         and (.rejected | type) == "array"' report.json
check "per-view errors of all 13 views, view 02 among them" \
  jq -e '(.cameras.left.per_view_px | length) == 13 and (.cameras.left.per_view_px["02"] < 0.45)
         and (.cameras.right.per_view_px | length) == 13' report.json
check "RMS, epipolar error and baseline are those of the library test" \
  jq -e '.cameras.left.rms_px < 0.3 and .stereo.rms_px < 0.35 and .stereo.epipolar_px < 0.2
         and .stereo.baseline_m > 0.080 and .stereo.baseline_m < 0.086' report.json
check "summary on stdout" grep -q "^left-right: 13 views" out.txt
check "tilt: measured 22.5 deg, camera at eye height 0.936 x 1.80 m, figures per sensor" \
  jq -e '(.tilt.measured_deg - 22.5 | fabs) < 0.05 and (.tilt.camera_height_m - 1.6848 | fabs) < 1e-3
         and .tilt.recommended_deg > 15 and .tilt.sensors.stereo.at_measured.d1_m > 0.5
         and .tilt.sensors.stereo.at_measured.d2_m > 5' report.json
check "rig.camera_height from --user-height" grep -q "camera_height: 1.6848" calib.yaml
check "calib.yaml: rectified colour, raw and rectified stereo keys" \
  sh -c 'grep -q "registered_to_color: 1" calib.yaml && grep -q "R_right_left" calib.yaml && grep -q "T_color_left" calib.yaml'

# trav-run takes it with no edits, for stereo and dual mode, on a recording with a stereo pair.
"$BIN/trav-run" -q --source "sim:corridor?frames=3&stereo=1" --mode dual --record rec --out run_rec > /dev/null
"$BIN/trav-run" -q --source rec:rec --calib calib.yaml --mode stereo --out run_stereo > /dev/null
check "trav-run --mode stereo with the written calib.yaml" test "$(wc -l < run_stereo/frames.jsonl)" -eq 3

# With an IR folder (here the right views under the IR role, paired by name): depth in the IR
# camera, registered_to_color 0, T_color_depth; trav-run's dual mode reads it.
mkdir ir
for f in "$D"/right*.jpg; do b=$(basename "$f"); ln -s "$f" "ir/${b#right}"; done
"$CAL" -q --left "$D" --right "$D" --ir ir --board 9x6 --square 0.025 --depth-scale 0.0002 --out calib_ir.yaml \
  --report report_ir.json 2> err_ir.txt
check "with --ir: an ir camera in the report" jq -e '.cameras | has("ir")' report_ir.json
check "with --ir: depth is the IR camera" \
  sh -c 'grep -q "registered_to_color: 0" calib_ir.yaml && grep -q "T_color_depth" calib_ir.yaml && grep -q "scale: 2e-04" calib_ir.yaml'
"$BIN/trav-run" -q --source rec:rec --calib calib_ir.yaml --mode dual --out run_dual > /dev/null
check "trav-run --mode dual with the written calib.yaml" test "$(wc -l < run_dual/frames.jsonl)" -eq 3

# A right folder missing views: a warning naming them, the rest calibrates.
mkdir r9
for v in 01 03 04 05 06 07 08 09 11; do ln -s "$D/right$v.jpg" "r9/right$v.jpg"; done
"$CAL" -q --left "$D" --right r9 --board 9x6 --square 0.025 --out calib_r9.yaml 2> err_r9.txt
check "missing right views are named in a warning" grep -q "right: no image for view(s) 02, 12, 13, 14" err_r9.txt
check "and the pair uses the 9 shared views" test -s calib_r9.yaml

# Fatal problems: exit 2, one clear line, nothing written.
expect_calib_fatal() {
  local what="$1" want="$2"; shift 3
  rm -f bad.yaml bad.json
  set +e
  "$CAL" -q "$@" --out bad.yaml --report bad.json > out.txt 2> err.txt
  local rc=$?
  set -e
  if [ "$rc" -eq 2 ] && grep -qF -- "$want" err.txt && [ ! -e bad.yaml ] && [ ! -e bad.json ] && [ ! -e bad.yaml.tmp ]; then
    echo "ok   - $what (exit 2: $(head -c 200 err.txt))"
  else
    echo "FAIL - $what: exit $rc, wanted 2, '$want' in stderr and no output files:"; cat err.txt; ls; fails=$((fails + 1))
  fi
}
# (SB finds a 7x5 block inside the 9x6 board in one view: still too few, and the message asks.)
expect_calib_fatal "a board size that is not in the images" "does --board count the inner corners" -- \
  --left "$D" --right "$D" --board 7x5 --square 0.025
expect_calib_fatal "a malformed board" "expected COLSxROWS" -- --left "$D" --right "$D" --board 9by6 --square 0.025
expect_calib_fatal "a negative square" "square_m = -0.025" -- --left "$D" --right "$D" --board 9x6 --square -0.025
expect_calib_fatal "an accelerometer reading that is not gravity" "--accel" -- --left "$D" --right "$D" \
  --board 9x6 --square 0.025 --accel 0,1,2
printf '01 0 -9.8 0.3\n03 0.1 -9.7 x\n' > gravity_bad.txt
expect_calib_fatal "a malformed --gravity line, with its line number" "gravity_bad.txt:2: expected '<view> ax ay az'" -- \
  --left "$D" --right "$D" --board 9x6 --square 0.025 --gravity gravity_bad.txt
printf '# two poses leave a family of rotations\n01 0 -9.8 0.3\n03 0.4 -9.7 1.0\n' > gravity_two.txt
expect_calib_fatal "two gravity readings do not give the IMU rotation" "2 views have both a board pose and a reading, at least 3" -- \
  --left "$D" --right "$D" --board 9x6 --square 0.025 --gravity gravity_two.txt
check "without --gravity the report says R_camera_imu was not observed" \
  jq -e '.tilt.R_camera_imu | test("not observable from image folders without --gravity")' report.json
expect_calib_fatal "a missing folder" "/nonexistent: not a folder" -- --left "$D" --right /nonexistent --board 9x6 --square 0.025
mkdir few; for v in 01 03 04; do ln -s "$D/left$v.jpg" "few/left$v.jpg"; done
expect_calib_fatal "too few views" "camera left: chessboard found in 3 of 3 views, at least 6" -- \
  --left few --right "$D" --board 9x6 --square 0.025
mkdir empty
expect_calib_fatal "a folder without images" "no images" -- --left empty --right "$D" --board 9x6 --square 0.025
mkdir corrupt; cp "$D"/left0[1-7].jpg corrupt/; printf 'not a jpeg' > corrupt/left08.jpg
expect_calib_fatal "a corrupt image" "left08.jpg: cannot read the image" -- --left corrupt --right "$D" --board 9x6 --square 0.025
finish
