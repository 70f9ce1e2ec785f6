#!/usr/bin/env bash
# Installs the Debian/Ubuntu packages vifault needs. Idempotent: does nothing when all are
# present, otherwise says what it installs. Set VIFAULT_NO_INSTALL=1 to only check.
set -euo pipefail

PKGS=(
  build-essential cmake pkg-config ccache
  libeigen3-dev nlohmann-json3-dev libyaml-cpp-dev libcli11-dev doctest-dev libbenchmark-dev
  libopencv-core-dev libopencv-imgproc-dev libopencv-imgcodecs-dev libopencv-features2d-dev
  libopencv-video-dev libopencv-calib3d-dev libspng-dev
  libassimp-dev libosmesa6-dev libegl-dev libgl-dev libegl-mesa0 libgl1-mesa-dri
  python3 python3-matplotlib python3-numpy ffmpeg parallel
  clang libclang-rt-dev
  chromium-headless-shell
  slurm-wlm munge
)

missing=()
for p in "${PKGS[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi

echo "install_deps: installing ${missing[*]}"
if [ "${VIFAULT_NO_INSTALL:-0}" = "1" ]; then
  echo "install_deps: VIFAULT_NO_INSTALL=1, not installing; the build needs them" >&2
  exit 1
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
