#!/usr/bin/env bash
# Installs every Debian 12 package libtraversable needs to build, test and run (clang and its
# runtime libraries: libFuzzer and the sanitizers of the `fuzz` preset, scripts/run-fuzz.sh;
# clang-format and clang-tidy: scripts/check-format.sh and scripts/run-clang-tidy.sh).
# Idempotent; run as root (or with sudo available). Nothing is downloaded from outside Debian.
set -euo pipefail
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
PKGS=(
  build-essential cmake ninja-build pkg-config git
  libeigen3-dev libopencv-dev libopencv-contrib-dev libpcl-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libcli11-dev nlohmann-json3-dev
  libfluidsynth-dev libopenal-dev timgm6mb-soundfont
  libopenni2-dev
  libusb-1.0-0-dev
  sox python3
  clang libclang-rt-dev
  clang-format clang-tidy
)
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ "${#missing[@]}" -eq 0 ]; then
  echo "install-deps: all ${#PKGS[@]} packages already installed"
  exit 0
fi
echo "install-deps: installing ${missing[*]}"
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
