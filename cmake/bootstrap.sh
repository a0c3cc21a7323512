#!/usr/bin/env bash
# Installs clpt's build dependencies (Debian 12 packages) and builds the release preset.
#   bash cmake/bootstrap.sh            # as root, or with sudo available
# Afterwards: build/release/host/clpt, and `ctest --test-dir build/release`.
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(
  build-essential cmake pkg-config
  ocl-icd-opencl-dev opencl-headers pocl-opencl-icd   # OpenCL loader + headers, PoCL CPU device
  libglm-dev libtinygltf-dev nlohmann-json3-dev libstb-dev libtinyexr-dev
  libgtest-dev libbenchmark-dev
  libglfw3-dev libgl-dev libopengl-dev libimgui-dev   # the viewer (clpt view)
  xvfb xauth libgl1-mesa-dri                          # viewer tests: X server, Mesa llvmpipe GL
)
sudo=""
if [ "$(id -u)" -ne 0 ]; then
  command -v sudo >/dev/null || { echo "bootstrap: run as root or install sudo" >&2; exit 1; }
  sudo=sudo
fi
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "bootstrap: installing ${missing[*]}"
  $sudo apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

cmake --preset release >/dev/null
cmake --build --preset release -j "$(nproc)"
