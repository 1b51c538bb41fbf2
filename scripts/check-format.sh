#!/usr/bin/env bash
# Checks that every tracked C++ file (*.cpp, *.hpp) is formatted as the committed .clang-format says
# (STYLE.md: Google style, 100 columns). Changes nothing: prints each file's first differences and
# fails if any file would change. Usage: scripts/check-format.sh [FILE...]
# To fix a file: clang-format -i FILE.
set -euo pipefail
cd "$(dirname "$0")/.."
FORMAT="${CLANG_FORMAT:-$(command -v clang-format-14 || command -v clang-format)}"
if [ ! -f .clang-format ]; then
  echo "check-format: .clang-format not found" >&2
  exit 2
fi
if [ "$#" -gt 0 ]; then
  files=("$@")
else
  mapfile -t files < <(git ls-files '*.cpp' '*.hpp')
fi
bad=0
for f in "${files[@]}"; do
  if ! "$FORMAT" --style=file --dry-run --Werror "$f" > /dev/null 2>&1; then
    bad=$((bad + 1))
    echo "check-format: $f is not formatted (clang-format -i $f):"
    "$FORMAT" --style=file --dry-run "$f" 2>&1 | head -n 6 || true
  fi
done
echo "check-format: ${#files[@]} files, $bad not formatted ($FORMAT)"
[ "$bad" -eq 0 ]
