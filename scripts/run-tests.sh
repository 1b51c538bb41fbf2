#!/usr/bin/env bash
# Builds everything (library, apps, tests, benchmarks) in Release and runs the whole test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
# Tests and benches explicitly ON: the options are cached, and a build folder first configured by
# quickstart.sh (which turns them off) would otherwise keep them off and find no tests.
cmake --preset release -DTRAV_DEVELOPER_MODE=ON -DTRAV_BUILD_TESTS=ON -DTRAV_BUILD_BENCH=ON
cmake --build --preset release
# First, the tests of targets not met yet (named in the issue notes): run and shown, not gating.
ctest --preset target-not-met ||
  echo "run-tests: the target-not-met tests above show where targets are not met yet (not gating)"
# Then the gating suite, whose result is this script's exit status.
ctest --preset release
