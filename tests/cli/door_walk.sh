# Issue 13 end to end through trav-run: the walk of sim:doors (a closed, an open and an ajar door in
# the wall ahead, walked up to from 4.0 to 2.2 m) with params.yaml's doors stage on.
#  - frames.jsonl: "doors" on every record, a list with exactly DESIGN.md's keys where the stage
#    ran; the three doors reported with their states, widths within 0.08 m of the truth (closed
#    0.8 m at -18..-22 deg, open 1.0 m straight ahead, ajar 0.7 m at 20-23 deg);
#  - announce.mode path: the open door the walk leads into is announced once ("doors announced:
#    1"), and --wav carries it: the run's WAV equals the one of the same run with announce.mode
#    off until the announcement, then differs for the motif (two vibraphone notes at C5 / E5,
#    523 / 659 Hz, ringing out) and is the same again from 1.5 s after it to the end (84 frames: the second pass of the walk has
#    not reached the door yet).
source "$(dirname "$0")/lib.sh"
"$BIN/trav-run" -q --source "sim:doors?frames=1" --out r0 > /dev/null
doors_on() {  # doors: enabled 1, announce: mode $1
  sed -e "/^doors:/,/^[a-z]/ s/^\( *enabled:\).*/\1 1/" \
      -e "/^announce:/,/^[a-z]/ s/^\( *mode:\).*/\1 $1/" r0/params.yaml > "doors_$1.yaml"
}
doors_on path
doors_on off
check "params.yaml turns the doors on" grep -q "^ *enabled: 1$" doors_path.yaml
check "params.yaml sets announce.mode" grep -q "^ *mode: off$" doors_off.yaml
for m in path off; do
  "$BIN/trav-run" --source "sim:doors?frames=84" --config "doors_$m.yaml" --wav "$m.wav" \
    --out "run_$m" > "out_$m.txt"
done
check "the path leads into one door: announced once" grep -q "^doors announced: 1$" out_path.txt
check "announce.mode off: none" grep -q "^doors announced: 0$" out_off.txt
check "frames.jsonl: DESIGN.md's doors keys, the three doors, states and widths" python3 - <<'PY'
import json, sys
keys = ["bearing_deg", "distance_m", "width_m", "height_m", "state"]
seen = {}
ok = True
recs = [json.loads(l) for l in open("run_path/frames.jsonl")]
for j in recs:
    if "doors" not in j:
        print("a record without \"doors\""); sys.exit(1)
    for d in j["doors"] or []:
        if list(d.keys()) != keys:
            print("keys", list(d.keys())); ok = False
        seen.setdefault(d["state"], []).append(d)
want = {"closed": (0.8, -23.0, -17.0), "open": (1.0, -3.0, 3.0), "ajar": (0.7, 19.0, 24.0)}
for state, (width, b0, b1) in want.items():
    ds = seen.get(state, [])
    right = [d for d in ds if b0 <= d["bearing_deg"] <= b1 and abs(d["width_m"] - width) <= 0.08]
    print("%-6s reported on %2d frames, %2d at its bearing with its width" % (state, len(ds), len(right)))
    ok &= len(ds) >= 3 and len(right) == len(ds)
other = set(seen) - set(want)
if other:
    print("unexpected states", other); ok = False
sys.exit(0 if ok else 1)
PY
for m in path off; do sox "$m.wav" -b 16 -e signed-integer "${m}16.wav"; done
check "--wav: the motif at the announcement, once" python3 - <<'PY'
import json, math, struct, sys, wave
def pcm(name):
    w = wave.open(name)
    n = w.getnframes()
    return w.getframerate(), struct.unpack("<%dh" % (2 * n), w.readframes(n))
rate, a = pcm("path16.wav")
_, b = pcm("off16.wav")
if len(a) != len(b):
    print("lengths differ", len(a), len(b)); sys.exit(1)
diff = [x - y for x, y in zip(a, b)]
nz = [i // 2 for i, d in enumerate(diff) if abs(d) > 8]
if not nz:
    print("the WAVs are the same: no announcement heard"); sys.exit(1)
first, last = nz[0] / rate, nz[-1] / rate
# The frame the open door was first reported within the path distance (3 m).
recs = [json.loads(l) for l in open("run_path/frames.jsonl")]
at = next(k for k, j in enumerate(recs)
          if any(d["state"] == "open" and d["distance_m"] <= 3.0 for d in (j["doors"] or [])))
print("WAVs differ from %.3f s to %.3f s; the open door within 3 m from frame %d (%.3f s)"
      % (first, last, at, at / 30.0))
ok = abs(first - at / 30.0) <= 0.06 and last - first <= 1.5 and len(a) // 2 / rate - last >= 0.5
def band(x, f, s, e):
    c = 2.0 * math.cos(2.0 * math.pi * f / rate)
    s1 = s2 = 0.0
    for i in range(s, e):
        s0 = x[i] + c * s1 - s2
        s2, s1 = s1, s0
    return s1 * s1 + s2 * s2 - c * s1 * s2
mono = [diff[2 * i] + diff[2 * i + 1] for i in range(len(diff) // 2)]
s, e = nz[0], min(len(mono), nz[0] + rate)
motif = band(mono, 523.25, s, e) + band(mono, 659.26, s, e)
others = max(band(mono, f, s, e) for f in (392.0, 440.0, 587.33, 784.0, 880.0))
print("difference in its first second: C5+E5 band energy / the strongest of G4 A4 D5 G5 A5 = %.1f"
      % (motif / max(others, 1e-9)))
ok &= motif >= 10.0 * others
sys.exit(0 if ok else 1)
PY
finish
