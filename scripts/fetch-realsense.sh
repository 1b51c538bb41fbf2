#!/usr/bin/env bash
# Fetches librealsense 2.13.0 for CI, so that the RealSense backend (libtraversable/hw/
# camera_realsense.cpp) is compiled against the real librealsense2 headers. librealsense2 is not
# packaged in Debian 12; npm's node-librealsense@0.2130.0 carries librealsense 2.13.0's full source
# (package/librealsense: include/, src/, third-party/, CMake; Apache-2.0, checked below). Nothing of
# it is committed to this repository: it is fetched here, into DIR, at install time.
#
#   bash scripts/fetch-realsense.sh headers [DIR]   fetch + unpack (seconds); prints the CMake option
#                                                   -DTRAV_REALSENSE_HEADERS=DIR/.../include
#   bash scripts/fetch-realsense.sh build [DIR]     also build and install librealsense2 into
#                                                   DIR/install (tens of minutes on 2 cores, see
#                                                   docs/hardware.md); prints -DCMAKE_PREFIX_PATH=...
#
# DIR defaults to $TRAV_DEPS_DIR or build/deps/realsense-2.13.0. The last line of the output is the
# CMake option; everything else goes to stderr. Needs npm (installed from Debian if missing) and,
# for `build`, libusb-1.0-0-dev and pkg-config (scripts/install-deps.sh installs them).
set -euo pipefail
cd "$(dirname "$0")/.."
mode="${1:-headers}"
dir="${2:-${TRAV_DEPS_DIR:-build/deps}/realsense-2.13.0}"
pkg="node-librealsense@0.2130.0"
tgz="node-librealsense-0.2130.0.tgz"
# sha256 of the tarball the registry served when this was written (its npm integrity is sha512;
# this pins the exact bytes whichever way it is fetched).
sha256="8de11829423a124227e628d0a5efad4c9fcd5a9d58cfe22772f27aad1c880b10"
case "$mode" in headers | build) ;; *) echo "usage: $0 headers|build [DIR]" >&2; exit 2 ;; esac

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
if ! command -v npm > /dev/null; then
  echo "fetch-realsense: installing npm from Debian" >&2
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends npm >&2
fi

mkdir -p "$dir"
dir="$(cd "$dir" && pwd)"
if [ ! -f "$dir/$tgz" ]; then
  echo "fetch-realsense: npm pack $pkg" >&2
  (cd "$dir" && npm pack --silent "$pkg" > /dev/null)
fi
echo "$sha256  $dir/$tgz" | sha256sum -c --quiet - >&2 ||
  { echo "fetch-realsense: $tgz does not have the expected sha256" >&2; exit 1; }
src="$dir/package/librealsense"
if [ ! -f "$src/include/librealsense2/rs.hpp" ]; then
  tar -xzf "$dir/$tgz" -C "$dir"
fi
grep -q "Apache License" "$src/LICENSE" && grep -q "Version 2.0, January 2004" "$src/LICENSE" ||
  { echo "fetch-realsense: $src/LICENSE is not the Apache-2.0 licence" >&2; exit 1; }
grep -q "define RS2_API_MINOR_VERSION    13" "$src/include/librealsense2/rs.h" ||
  { echo "fetch-realsense: $src is not librealsense 2.13" >&2; exit 1; }

if [ "$mode" = headers ]; then
  echo "-DTRAV_REALSENSE_HEADERS=$src/include"
  exit 0
fi

prefix="$dir/install"
if [ ! -f "$prefix/lib/cmake/realsense2/realsense2Config.cmake" ]; then
  # Only the library: no examples, tools, tests or bindings; V4L2 backend (the Linux default).
  # Release without debug information: librealsense's CMakeLists adds -g to every build type, and
  # -g0 after it leaves the same machine code at 36 % less compile time (src/pipeline.cpp: 19.6 s
  # -> 12.5 s; the whole build was 286 s of CI's 60-minute budget, .ci/run).
  start=$(date +%s)
  cmake -S "$src" -B "$dir/build" -G Ninja -DCMAKE_BUILD_TYPE=Release \
    -DCMAKE_C_FLAGS_RELEASE="-O3 -DNDEBUG -g0" -DCMAKE_CXX_FLAGS_RELEASE="-O3 -DNDEBUG -g0" \
    -DBUILD_EXAMPLES=OFF -DBUILD_GRAPHICAL_EXAMPLES=OFF -DBUILD_UNIT_TESTS=OFF \
    -DBUILD_WITH_TM2=OFF -DCMAKE_INSTALL_PREFIX="$prefix" -DCMAKE_INSTALL_LIBDIR=lib >&2
  cmake --build "$dir/build" -j"$(nproc)" >&2
  cmake --install "$dir/build" >&2
  echo "fetch-realsense: librealsense 2.13.0 built and installed in $(($(date +%s) - start)) s" >&2
fi
echo "-DCMAKE_PREFIX_PATH=$prefix"
