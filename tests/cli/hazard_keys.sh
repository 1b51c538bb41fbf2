# frames.jsonl's `encodable`, `scan` and `obstacles` keys exactly as DESIGN.md ("Contracts for what
# comes after the ground") fixes them, on the simulator (sim:dropoff, whose box on the right is a body obstacle) and on a
# frame whose IMU is stale (every bin unknown, no obstacles, null limits).
source "$(dirname "$0")/lib.sh"
"$BIN/trav-run" -q --source sim:dropoff -n 30 --overlay -o run > out.txt 2> err.txt
check "overlay written" test "$(ls run/overlay | wc -l)" -eq 30
"$BIN/trav-run" --source sim:hazard_room -n 4 -o room > room.txt 2>&1
check "the summary reports the scan figures against the truth" grep -q "^scan vs truth: body within" room.txt
check "summary.json has scan_evaluation" python3 -c "import json,sys; j=json.load(open('room/summary.json')); assert j['scan_evaluation']['body_bins'] > 0"
check "the summary reports the cues against the truth" grep -q "^cues vs truth: false clear" room.txt
check "summary.json has cue_evaluation: 4 frames of 5 cues" python3 -c "import json,sys; c=json.load(open('room/summary.json'))['cue_evaluation']; assert c['frames'] == 4 and c['ok'] + c['blocked'] + c['unknown'] == 20, c"
check "encodable/scan/obstacles keys as DESIGN.md fixes them" python3 - run <<'PY'
import json, math, os, sys
out = sys.argv[1]
scan_keys = ["from_deg", "bin_deg", "body", "head", "dropoff", "unknown"]
obst_keys = ["id", "kind", "bearing_deg", "from_deg", "to_deg", "distance_m", "width_m", "bottom_m",
             "top_m", "source"]
ok = boxes = 0
for line in open(os.path.join(out, "frames.jsonl")):
    j = json.loads(line)
    assert list(j["encodable"].keys()) == ["d1_m", "d2_m", "head_min_m"], j["encodable"]
    s = j["scan"]
    assert list(s.keys()) == scan_keys, list(s.keys())
    n = len(s["body"])
    assert n > 10 and all(len(s[k]) == n for k in scan_keys[2:]), n
    assert s["bin_deg"] > 0 and -40 < s["from_deg"] < 0
    assert all(v is None or v > 0 for k in ("body", "head", "dropoff") for v in s[k])
    assert all(isinstance(u, bool) for u in s["unknown"])
    for o in j["obstacles"]:
        assert list(o.keys()) == obst_keys, list(o.keys())
        assert o["kind"] in ("body", "head", "dropoff") and o["source"] == "depth"
        assert o["from_deg"] <= o["bearing_deg"] <= o["to_deg"] and o["id"] >= 1
        # the box (0.6 x 0.5 x 0.5 m) on the right, 5.5 m ahead at the start
        boxes += o["kind"] == "body" and 5 < o["bearing_deg"] < 40 and 2 < o["distance_m"] < 5
    if j["status"] == "ok":
        ok += 1
        e = j["encodable"]
        assert 0.5 < e["d1_m"] < 3 and e["d2_m"] > e["d1_m"] and 0.3 < e["head_min_m"] < 1, e
    else:
        assert all(s["unknown"]) and j["obstacles"] == [], "a frame not judged is unknown"
assert ok >= 5, ok
assert boxes >= 10, "the box on the right is a body obstacle in most frames (%d)" % boxes
print("hazard keys ok: %d ok frames, box reported in %d" % (ok, boxes))
PY

# A TUM-style folder whose IMU stops before the frame: no tilt -> unknown limits and scan.
d=seq; mkdir -p "$d/rgb" "$d/depth"
cp "$DATA/rgbd_slambook_tum_desk/1.png" "$d/rgb/1.000000.png"
cp "$DATA/rgbd_slambook_tum_desk/1_depth.png" "$d/depth/1.000000.png"
printf '# color images\n1.000000 rgb/1.000000.png\n' > "$d/rgb.txt"
printf '# depth maps\n1.000000 depth/1.000000.png\n' > "$d/depth.txt"
awk 'BEGIN { for (i = 0; i <= 10; ++i) printf "%.6f 0.0 8.9 -4.1\n", 0.10 + i * 0.003 }' > "$d/accelerometer.txt"
"$BIN/trav-run" -q --source tum:seq --calib tum-fr1 -o stale > out2.txt 2> err2.txt || true
check "no IMU for the frame: null limits, every bin unknown, no obstacles" python3 - stale <<'PY'
import json, sys
j = json.loads(open(sys.argv[1] + "/frames.jsonl").readline())
assert j["status"] != "ok", j["status"]
assert j["encodable"] == {"d1_m": None, "d2_m": None, "head_min_m": None}, j["encodable"]
assert all(j["scan"]["unknown"]) and all(v is None for v in j["scan"]["body"]), j["scan"]
assert j["obstacles"] == []
print("no IMU: status %s, limits null, every bin unknown" % j["status"])
PY
finish
