#!/usr/bin/env bash
# Builds the libFuzzer harnesses (the `fuzz` preset: clang, ASan + UBSan) and runs each for a
# bounded time from its seed corpus in tests/fuzz/corpus/<harness>/. Fails on any crash, hang
# (one input taking more than 10 s), leak, out-of-memory (> 2 GB) or sanitizer report, and prints
# the executions run per harness. tests/fuzz/README.md explains the harnesses.
#   FUZZ_SECONDS=45 (per harness)  FUZZ_ONLY=calibration_fuzz (one harness)
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${FUZZ_SECONDS:-45}"
start=$(date +%s)
cmake --preset fuzz >/dev/null
cmake --build --preset fuzz
built=$(date +%s)
echo "run-fuzz: harnesses built in $((built - start)) s"
work="$(mktemp -d "${TMPDIR:-/tmp}/trav-fuzz.XXXXXX")"
trap 'rm -rf "$work"' EXIT
export ASAN_OPTIONS="detect_leaks=1:abort_on_error=0:allocator_may_return_null=0"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
# Two harnesses at a time (FUZZ_JOBS, default the cores, at most 2): each libFuzzer process is
# single-threaded, so on CI's 2 cores the 8 harnesses take 4 x FUZZ_SECONDS instead of 8 x.
jobs="${FUZZ_JOBS:-$(nproc)}"
[ "$jobs" -ge 1 ] 2>/dev/null || jobs=1
[ "$jobs" -le 2 ] || jobs=2
run_harness() {  # run_harness NAME SEEDS: its report lines in $work/NAME/report, pass (0) or fail in .../status
  local name="$1" seeds="$2" bin="build/fuzz/tests/fuzz/$1" rc execs
  mkdir -p "$work/$name/corpus" "$work/$name/artifacts"
  if [ ! -x "$bin" ]; then
    echo "run-fuzz: $name not built (its target is missing from this build)" > "$work/$name/report"
    echo 1 > "$work/$name/status"
    return 0
  fi
  set +e
  # New inputs go to the scratch corpus; the seeds in the repository are only read.
  # A fixed seed: CI explores the same input sequence on every run (a slower machine a prefix of it),
  # so a submission cannot fail on an input nobody has seen; FUZZ_SEED explores further.
  "$bin" -seed="${FUZZ_SEED:-1}" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=8192 \
    -print_final_stats=1 -artifact_prefix="$work/$name/artifacts/" \
    "$work/$name/corpus" "$seeds" >"$work/$name/log" 2>&1
  rc=$?
  set -e
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$work/$name/log" | tail -n 1)
  echo "${execs:-0}" > "$work/$name/execs"
  if [ "$rc" -ne 0 ]; then
    {
      echo "run-fuzz: FAIL $name (exit $rc) after ${execs:-?} executions:"
      grep -E "ERROR|SUMMARY|runtime error|Test unit written|timeout|out-of-memory|terminate called|what\(\)|^    #[0-9]+ .* in trav::" "$work/$name/log" | head -n 20
      for a in "$work/$name"/artifacts/*; do
        [ -e "$a" ] || continue
        echo "  reproducer ($(stat -c %s "$a") bytes): $(head -c 200 "$a" | od -An -c | head -n 4 | tr -s ' ')"
      done
    } > "$work/$name/report"
    echo 1 > "$work/$name/status"
    return 0
  fi
  echo "run-fuzz: ok   $name: ${execs:-?} executions in ${seconds} s, corpus $(ls "$work/$name/corpus" | wc -l) inputs" \
    > "$work/$name/report"
  echo 0 > "$work/$name/status"
}
names=()
pids=()
for seeds in tests/fuzz/corpus/*/; do
  name="$(basename "$seeds")"
  if [ -n "${FUZZ_ONLY:-}" ] && [ "$name" != "$FUZZ_ONLY" ]; then continue; fi
  while [ "$(jobs -rp | wc -l)" -ge "$jobs" ]; do wait -n || true; done
  run_harness "$name" "$seeds" &
  names+=("$name")
  pids+=("$!")
done
failed=0
total=0
wait "${pids[@]}" 2>/dev/null || true
for i in "${!names[@]}"; do
  [ "$(cat "$work/${names[$i]}/status" 2>/dev/null)" = 0 ] || failed=1
  cat "$work/${names[$i]}/report" 2>/dev/null || echo "run-fuzz: FAIL ${names[$i]}: its run ended without a report"
  total=$((total + $(cat "$work/${names[$i]}/execs" 2>/dev/null || echo 0)))
done
echo "run-fuzz: $total executions in total ($jobs at a time), $(( $(date +%s) - start )) s including the build"
exit "$failed"
