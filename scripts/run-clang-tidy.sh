#!/usr/bin/env bash
# Runs the checks of .clang-tidy over the library's sources (libtraversable/**/*.cpp that the
# compile database builds) and fails on any finding. Usage:
#   scripts/run-clang-tidy.sh [BUILD_DIR] [FILE...]
# BUILD_DIR (default build/release) must hold compile_commands.json, i.e. be configured (the
# generated export headers exist after `cmake --preset release`; no build is needed). FILEs limit
# the run to those sources. JOBS (default 2) files run at once, at nice 10. Prints the wall time.
set -euo pipefail
cd "$(dirname "$0")/.."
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
  mapfile -t files < <(git ls-files 'libtraversable/*.cpp' | while read -r f; do
    grep -q "\"file\": \"$PWD/$f\"" "$DB" && echo "$f"; done)
fi
out="$(mktemp -d)"
trap 'rm -rf "$out"' EXIT
start=$(date +%s)
# GCC's -Wshadow=local etc. are unknown to clang; the database holds GCC's command lines.
printf '%s\n' "${files[@]}" | nice -n 10 xargs -P "$JOBS" -I{} sh -c \
  '"$0" -p "$1" --quiet --extra-arg=-Wno-unknown-warning-option "$2" > "$3/$(echo "$2" | tr / _).log" 2>&1 || true' \
  "$TIDY" "$BUILD_DIR" {} "$out"
end=$(date +%s)
cat "$out"/*.log | grep -E '(warning|error):' | sort -u > "$out/findings" || true
n=$(wc -l < "$out/findings")
if [ "$n" -gt 0 ]; then
  cat "$out"/*.log | grep -v -E '^[0-9]+ warnings? (and [0-9]+ errors? )?generated\.$' || true
fi
echo "run-clang-tidy: ${#files[@]} files, $n findings, $((end - start)) s wall with $JOBS jobs ($TIDY)"
[ "$n" -eq 0 ]
