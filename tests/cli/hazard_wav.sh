# Issue 10 s3 at the WAV level, through trav-run: the hazard channel's sound in --wav, judged against
# the obstacles trav-run wrote to frames.jsonl for the same frames (sim:hazard_room: the hanging
# sign ahead comes within the 3 m warning distance after ~0.6 s and nearer to 0.9 m). The Head ping
# is MIDI note 96 (2093 Hz, default "beacon" profile), far above the path cues (220-880 Hz).
#  - presence: the 2093 Hz band carries >= 10x the energy per frame while a head hazard is within
#    3 m than while none is;
#  - bearing by interaural level: while only the sign (|bearing| < 5 deg) sounds, |L - R| < 3 dB in
#    that band;
#  - urgency: the pings repeat faster nearer (interval 700 ms at 3 m to 140 ms at 0.5 m): see below.
# Then sim:hazard_signs (a sign 0.7 m to the left of the path, passed, then one 0.7 m to the right):
#  - lateral bearing by interaural level: while only the left sign is within 3 m (bearing -11 to
#    -29 deg) L - R > 3 dB in the ping's band, while only the right one is (+9 to +22 deg) L - R <
#    -3 dB (the renderer's own test measures +3.4 / +7 dB at 20 / 40 deg on rendered stereo).
source "$(dirname "$0")/lib.sh"
# Shared by both checks: per video frame the head/drop-off hazards within the warning distance (from
# frames.jsonl), per 10 ms window of the WAV the Head ping band's energy (Goertzel) in each ear.
cat > hazard_band.py <<'PY'
import json, math, struct, wave
FPS, NOTE_HZ, WARN = 30.0, 2093.0, 3.0
def band(frames_jsonl, wav16):
    heads = []
    for line in open(frames_jsonl):
        j = json.loads(line)
        heads.append([(o["distance_m"], o["bearing_deg"]) for o in (j.get("obstacles") or [])
                      if o["kind"] in ("head", "dropoff") and o["distance_m"] <= WARN])
    w = wave.open(wav16)
    rate, n = w.getframerate(), w.getnframes()
    pcm = struct.unpack("<%dh" % (2 * n), w.readframes(n))
    hop = rate // 100
    coef = 2.0 * math.cos(2.0 * math.pi * NOTE_HZ / rate)
    def goertzel(ch, a, b):
        s1 = s2 = 0.0
        for i in range(a, b):
            s0 = pcm[2 * i + ch] + coef * s1 - s2
            s2, s1 = s1, s0
        return s1 * s1 + s2 * s2 - coef * s1 * s2
    env = [(goertzel(0, a, a + hop), goertzel(1, a, a + hop)) for a in range(0, n - hop, hop)]
    def frame_of(k):  # the video frame a 10 ms window belongs to
        return min(len(heads) - 1, int(k * 0.01 * FPS))
    return heads, env, frame_of
PY
"$BIN/trav-run" -q --source "sim:hazard_room?frames=90" --wav room.wav --out room > out.txt
check "the WAV is written" test -s room.wav
sox room.wav -b 16 -e signed-integer room16.wav
check "hazard sound present, centred, faster nearer" python3 - <<'PY'
import math, sys
from hazard_band import band
heads, env, frame_of = band("room/frames.jsonl", "room16.wav")
on = [l + r for k, (l, r) in enumerate(env) if heads[frame_of(k)]]
off = [l + r for k, (l, r) in enumerate(env) if not heads[frame_of(k)]]
ok = True
if not on or not off:
    print("need frames with and without a hazard: %d / %d windows" % (len(on), len(off))); sys.exit(1)
ratio = (sum(on) / len(on)) / max(1e-9, sum(off) / len(off))
print("presence: band energy with / without a hazard = %.1f" % ratio)
ok &= ratio >= 10.0
# Bearing: windows where only a centred hazard sounds.
L = sum(l for k, (l, r) in enumerate(env) if len(heads[frame_of(k)]) == 1 and abs(heads[frame_of(k)][0][1]) < 5)
R = sum(r for k, (l, r) in enumerate(env) if len(heads[frame_of(k)]) == 1 and abs(heads[frame_of(k)][0][1]) < 5)
ild = 10.0 * math.log10(max(L, 1e-9) / max(R, 1e-9))
print("bearing: centred sign, L - R = %.2f dB" % ild)
ok &= L > 0 and abs(ild) < 3.0
# Urgency: every ping of the "beacon" profile has the same level (urgency is its rate alone), so
# the band's energy per second is proportional to the ping rate. While only the sign sounds beyond
# 2.2 m (~650 ms apart) against the frames where the nearest hazard is nearer than 1.4 m (the sign
# at 1.3-0.9 m, ~290 ms apart, plus the open cabinet door at 2.8-2.9 m, ~650 ms apart: alone it
# would add as much as the far sign): >= 2.5x needs the near sign to ping >= 1.5x faster.
far_w = [l + r for k, (l, r) in enumerate(env)
         if len(heads[frame_of(k)]) == 1 and heads[frame_of(k)][0][0] > 2.2]
near_w = [l + r for k, (l, r) in enumerate(env)
          if heads[frame_of(k)] and min(h[0] for h in heads[frame_of(k)]) < 1.4]
if len(far_w) < 50 or len(near_w) < 50:
    print("too few windows: %d far, %d near" % (len(far_w), len(near_w))); sys.exit(1)
urg = (sum(near_w) / len(near_w)) / (sum(far_w) / len(far_w))
print("urgency: band energy per second nearer than 1.4 m / beyond 2.2 m = %.2f" % urg)
ok &= urg >= 2.5
sys.exit(0 if ok else 1)
PY
# A sanitizer build stops here: the walk below runs the same trav-run --wav path as the room's, for
# 160 more frames (~40 s of CPU under ASan + UBSan, of CI's budget), and what it adds is the WAV's
# analysis; the release suite runs it.
if [ -n "${TRAV_SANITIZE:-}" ]; then
  echo "skip - the left/right sign walk ($TRAV_SANITIZE build: the same path as above, release only)"
  finish
  exit
fi
"$BIN/trav-run" -q --source "sim:hazard_signs?frames=160" --wav signs.wav --out signs > out_signs.txt
check "the second WAV is written" test -s signs.wav
sox signs.wav -b 16 -e signed-integer signs16.wav
check "a sign on the left is heard on the left, one on the right on the right" python3 - <<'PY'
import math, sys
from hazard_band import band
heads, env, frame_of = band("signs/frames.jsonl", "signs16.wav")
ok = True
for side, sel in (("left", lambda b: b < -8.0), ("right", lambda b: b > 8.0)):
    wins = [e for k, e in enumerate(env)
            if len(heads[frame_of(k)]) == 1 and sel(heads[frame_of(k)][0][1])]
    L, R = sum(l for l, r in wins), sum(r for l, r in wins)
    if len(wins) < 100 or L <= 0 or R <= 0:
        print("%s: too few windows or silence: %d windows" % (side, len(wins))); sys.exit(1)
    ild = 10.0 * math.log10(L / R)
    print("bearing: the %s sign alone, %d windows, L - R = %+.2f dB" % (side, len(wins), ild))
    ok &= ild > 3.0 if side == "left" else ild < -3.0
sys.exit(0 if ok else 1)
PY
finish
