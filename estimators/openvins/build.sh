#!/usr/bin/env bash
# Builds OpenVINS's ov_msckf library without ROS from a checkout, then the vifault_openvins
# runner against it, into estimators/openvins/build/ (or $OPENVINS_BUILD), and copies the
# checkout's EuRoC configuration there (openvins.json uses it with overrides).
#   OPENVINS_DIR=/path/to/open_vins estimators/openvins/build.sh
# OPENVINS_DIR: a clone of https://github.com/rpng/open_vins (a release tag, e.g. v2.7, or
# HEAD). Needs the Debian packages below (installed when missing, as root).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
: "${OPENVINS_DIR:?set OPENVINS_DIR to an OpenVINS checkout (git clone https://github.com/rpng/open_vins)}"
OPENVINS_DIR="$(cd "$OPENVINS_DIR" && pwd)"
B="${OPENVINS_BUILD:-$here/build}"
JOBS="${JOBS:-$(nproc)}"
if [ ! -f "$OPENVINS_DIR/ov_msckf/CMakeLists.txt" ]; then
  echo "build.sh: $OPENVINS_DIR: not an OpenVINS checkout (no ov_msckf/CMakeLists.txt)" >&2
  exit 2
fi
pkgs=(libopencv-dev libceres-dev libboost-system-dev libboost-filesystem-dev
      libboost-thread-dev libboost-date-time-dev libeigen3-dev cmake g++)
missing=()
for p in "${pkgs[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "build.sh: installing ${missing[*]}"
  SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO=sudo
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
mkdir -p "$B"
# OpenVINS's library: its own CMake project, ROS off, no ArUco (needs opencv contrib).
cmake -S "$OPENVINS_DIR/ov_msckf" -B "$B/ov" -DCMAKE_BUILD_TYPE=Release -DENABLE_ROS=OFF \
  -DENABLE_ARUCO_TAGS=OFF > "$B/ov-configure.log"
cmake --build "$B/ov" --target ov_msckf_lib -j "$JOBS"
cmake -S "$here" -B "$B/runner" -DOPENVINS_DIR="$OPENVINS_DIR" \
  -DOPENVINS_LIB="$B/ov/libov_msckf_lib.so" > "$B/runner-configure.log"
cmake --build "$B/runner" -j "$JOBS"
cp "$B/runner/vifault_openvins" "$B/vifault_openvins"
rm -rf "$B/euroc_mav"
cp -r "$OPENVINS_DIR/config/euroc_mav" "$B/euroc_mav"
rev="${OPENVINS_VERSION:-$(git -C "$OPENVINS_DIR" describe --tags --always 2>/dev/null || echo unknown)}"
echo "$rev" > "$B/openvins_version.txt"
echo "build.sh: $B/vifault_openvins (OpenVINS $rev)"
