#!/usr/bin/env bash
# Installs vc3d's build and test dependencies from Debian's packages, only when some are missing.
# Run as root (or with sudo available). Idempotent: a second run does nothing.
# Usage: install-deps.sh [--test]   (--test adds what the test suite needs: Chromium for the
# report's browser test, Open3D, libFuzzer)
set -euo pipefail
packages=(
  build-essential cmake ccache pkg-config
  libpcl-dev libcgal-dev libeigen3-dev libflann-dev libnanoflann-dev
  libopencv-dev libtorch-dev libopenblas0-openmp
  libboost-test-dev libgif-dev zlib1g-dev libyaml-cpp-dev libcli11-dev nlohmann-json3-dev
  libcmark-gfm-dev libcmark-gfm-extensions-dev
  # Optional components, switched on when found: MPI (vc3d-reconstruct across processes),
  # libtorch's c10d over Gloo, the Python module (Debian's python3-torch is the same libtorch).
  libopenmpi-dev openmpi-bin libgloo-dev
  pybind11-dev python3-dev python3-pytest python3-torch
)
# The report inlines three.js and Chart.js from the npm registry: Node.js and npm are needed.
command -v npm >/dev/null 2>&1 || packages+=(nodejs npm)
if [ "${1:-}" = "--test" ]; then
  # Chromium for the report's browser test; Open3D as the peer of the surface and point
  # benchmarks; clang's libFuzzer for the fuzz targets.
  packages+=(chromium python3-open3d clang-14 libfuzzer-14-dev)
fi
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi
echo "install-deps: installing ${missing[*]}" >&2
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO=sudo; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
