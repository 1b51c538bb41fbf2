#!/usr/bin/env bash
# The test suite under sanitizers (docs/testing in README.md):
#   1. the `sanitize` preset (GCC, -O1, AddressSanitizer + LeakSanitizer + UndefinedBehaviorSanitizer):
#      everything built instrumented, the whole gating suite (`ctest --preset sanitize`);
#   2. the `tsan` preset (GCC, -O1, ThreadSanitizer): the threaded tests alone (driver and bounded
#      queue, live runner, live recorder, audio, and the two-task stages on OpenCV's pool:
#      registration and densifier), `ctest --preset tsan`. Of the audio tests only
#      audio_renderer_test: no audio test starts a thread (AudioRenderer runs on its caller's
#      thread; the only other threads are FluidSynth's OpenMP pool while a SoundFont loads, which
#      every AudioRenderer construction exercises, tests/sanitizers/tsan.supp), so audio_hazards_test
#      and audio_fairness_test add no thread to judge; under TSan they cost ~750 s of test time at
#      load 19 (rendering seconds of audio through instrumented loops) and run under ASan + UBSan.
#      For the same reason the tsan test preset leaves out audio_renderer_test's three tests that
#      render seconds of audio on one thread (NoClicksAtCueChanges, LoudnessFollowsGain,
#      SynthPerSectorMatchesSharedSynth: 63 s of its 292 s in .ci/run); its other tests construct
#      renderers, which is where FluidSynth's pool runs.
# Any sanitizer report fails its test (halt_on_error, -fno-sanitize-recover); suppressions are only for
# named third-party libraries, in tests/sanitizers/*.supp. Fails when any build or test fails; prints
# the time of each step.  SANITIZERS="asan tsan" (default) or one of them.
set -euo pipefail
cd "$(dirname "$0")/.."
which="${SANITIZERS:-asan tsan}"
times=()
timed() {
  local label="$1"
  shift
  local t0 rc=0
  t0=$(date +%s)
  "$@" || rc=$?
  times+=("$label: $(($(date +%s) - t0)) s$([ "$rc" -eq 0 ] || echo ", FAILED (exit $rc)")")
  return "$rc"
}
status=0
if [[ " $which " == *" asan "* ]]; then
  cmake --preset sanitize >/dev/null
  timed "asan+ubsan build" cmake --build --preset sanitize || status=1
  timed "asan+ubsan tests" ctest --preset sanitize || status=1
fi
if [[ " $which " == *" tsan "* ]]; then
  cmake --preset tsan >/dev/null
  timed "tsan build" cmake --build --preset tsan || status=1
  timed "tsan tests" ctest --preset tsan || status=1
fi
for t in "${times[@]}"; do echo "run-sanitizers: $t"; done
exit "$status"
