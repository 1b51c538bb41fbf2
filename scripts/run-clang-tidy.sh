#!/usr/bin/env bash
# Runs the checks of .clang-tidy over the library's and the apps' sources (libtraversable/**/*.cpp
# and apps/**/*.cpp that the compile database builds) and fails on any finding. Usage:
#   scripts/run-clang-tidy.sh [--ci] [BUILD_DIR] [FILE...]
# BUILD_DIR (default build/release) must hold compile_commands.json, i.e. be configured (the
# generated export headers exist after `cmake --preset release`; no build is needed). FILEs limit
# the run to those sources. JOBS (default 2) files run at once, at nice 10. Prints the wall time.
# --ci (.ci/run): only the checks of CI_CHECKS below, about a third of the CPU time of the full
# set. Most of a run is the checks' AST matching over every header of a translation unit (Eigen,
# OpenCV, the standard library), not the parse, so the set of checks is what the time depends
# on. CI_CHECKS keeps the checks that found bugs or waste in this codebase (branch clones,
# use-after-move, copies of parameters, redundant expressions, misleading indentation, unused
# usings, forward declarations in the wrong namespace) and the cheap bug patterns; the full set
# stays for a local run before a release.
set -euo pipefail
cd "$(dirname "$0")/.."
CI_CHECKS='-*,bugprone-branch-clone,bugprone-use-after-move,bugprone-dangling-handle,'\
'bugprone-forward-declaration-namespace,bugprone-integer-division,bugprone-sizeof-expression,'\
'bugprone-string-constructor,bugprone-undefined-memory-manipulation,bugprone-unused-raii,'\
'bugprone-misplaced-operator-in-strlen-in-alloc,bugprone-suspicious-memset-usage,'\
'bugprone-parent-virtual-call,bugprone-copy-constructor-init,bugprone-unhandled-self-assignment,'\
'performance-unnecessary-value-param,performance-unnecessary-copy-initialization,'\
'performance-inefficient-vector-operation,performance-for-range-copy,performance-move-const-arg,'\
'performance-noexcept-move-constructor,misc-redundant-expression,misc-unused-using-decls,'\
'readability-misleading-indentation,readability-redundant-smartptr-get,modernize-use-override'
checks=()
if [ "${1:-}" = "--ci" ]; then
  checks=("--checks=$CI_CHECKS")
  shift
fi
BUILD_DIR="${1:-build/release}"
shift || true
JOBS="${JOBS:-2}"
TIDY="${CLANG_TIDY:-$(command -v clang-tidy-14 || command -v clang-tidy)}"
DB="$BUILD_DIR/compile_commands.json"
if [ ! -f "$DB" ]; then
  echo "run-clang-tidy: $DB not found: configure first (cmake --preset release)" >&2
  exit 2
fi
if [ "$#" -gt 0 ]; then
  files=("$@")
else
  # Tracked library sources that the compile database knows (a source of a target that is not
  # configured, e.g. trav::hw without its SDK, has no command line to check it with).
  mapfile -t files < <(git ls-files 'libtraversable/*.cpp' 'apps/*.cpp' | while read -r f; do
    grep -q "\"file\": \"$PWD/$f\"" "$DB" && echo "$f"; done)
fi
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
start=$(date +%s)
# GCC's -Wshadow=local etc. are unknown to clang; the database holds GCC's command lines.
printf '%s\n' "${files[@]}" | nice -n 10 xargs -P "$JOBS" -I{} sh -c \
  '"$0" -p "$1" --quiet --extra-arg=-Wno-unknown-warning-option ${4:+"$4"} "$2" > "$3/$(echo "$2" | tr / _).log" 2>&1 || true' \
  "$TIDY" "$BUILD_DIR" {} "$out" "${checks[*]:-}"
end=$(date +%s)
cat "$out"/*.log | grep -E '(warning|error):' | sort -u > "$out/findings" || true
n=$(wc -l < "$out/findings")
if [ "$n" -gt 0 ]; then
  cat "$out"/*.log | grep -v -E '^[0-9]+ warnings? (and [0-9]+ errors? )?generated\.$' || true
fi
echo "run-clang-tidy: ${#files[@]} files, $n findings, $((end - start)) s wall with $JOBS jobs" \
  "(${checks:+CI checks, }$TIDY, load $(cut -d' ' -f1 /proc/loadavg))"
[ "$n" -eq 0 ]
