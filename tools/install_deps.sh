#!/usr/bin/env bash
# Installs the Debian packages the project builds and tests with. Idempotent: when every
# package is already installed it does nothing (no apt-get update, no network).
set -euo pipefail
packages=(
  build-essential cmake ninja-build pkg-config clang-14 libclang-rt-14-dev
  libglm-dev libtbb-dev nlohmann-json3-dev libopenimageio-dev openimageio-tools
  zlib1g-dev libimath-dev  # the PNG writer's deflate, exr --half's conversion
  libgtest-dev libgmock-dev libbenchmark-dev libhwy-dev libcli11-dev
  fonts-dejavu-core python3-matplotlib
  # The Python module: its build, and its tests (which read images back through OIIO's).
  pybind11-dev python3-dev python3-numpy python3-pytest python3-openimageio
  # Imath's CMake config (found through OpenImageIO's) lists its Python module among its
  # targets and warns on every configure when the module is not installed.
  python3-imath
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]} == 0)); then
  exit 0
fi
echo "install_deps: installing ${missing[*]}" >&2
SUDO=""
if [[ $(id -u) -ne 0 ]]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
