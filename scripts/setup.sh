#!/usr/bin/env bash
# Installs Parsimony's dependencies from Debian packages (idempotent: quick
# when they are already there) and builds it in build/ (Release).
#   scripts/setup.sh            install + build
#   scripts/setup.sh --deps     install only
set -euo pipefail
cd "$(dirname "$0")/.."

PACKAGES=(
  build-essential cmake pkg-config
  libopencv-dev libopencv-contrib-dev   # images, segmentation, morphology, ximgproc thinning
  libcgal-dev                           # Delaunay triangulations
  libceres-dev libeigen3-dev            # nonlinear least squares, linear algebra
  libflann-dev                          # nearest neighbours
  libpotrace-dev                        # region outlines
  libpng-dev libjpeg-dev                # PNG/JPEG read directly (silent, damage detected)
  libgoogle-glog-dev libgtest-dev       # logging, tests
  libboost-dev                          # tests: chi-square distribution
  nlohmann-json3-dev                    # JSON reports, journals, constraint files
  librsvg2-bin                          # tests render SVG with rsvg-convert
  chromium                              # tests: SVG renders the same in a browser
  slurm-wlm munge                       # tests: a real Slurm cluster runs a sharded batch (label cluster)
)

missing=()
for p in "${PACKAGES[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  SUDO=""
  [ "$(id -u)" -ne 0 ] && SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "setup: all dependencies present"
fi

[ "${1:-}" = "--deps" ] && exit 0

JOBS=$(nproc 2>/dev/null || echo 2)
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release
cmake --build build -j"$JOBS"
echo "setup: built build/scheduler/parsimony"
