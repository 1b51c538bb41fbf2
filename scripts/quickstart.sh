#!/usr/bin/env bash
# Installs the dependencies, builds trav-run, and runs it on its built-in default input
# (the simulator's office scene), printing where the results went.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
# Explicit, since the options are cached and the same build folder serves run-tests.sh.
cmake --preset release -DTRAV_DEVELOPER_MODE=OFF -DTRAV_BUILD_TESTS=OFF -DTRAV_BUILD_BENCH=OFF
cmake --build --preset release --target trav-run
build/release/apps/trav-run --overlay "$@"
