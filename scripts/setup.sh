#!/usr/bin/env bash
# Installs what is missing (Debian 12, as root), then configures and builds rangequad in Release in build/.
set -euo pipefail
cd "$(dirname "$0")/.."

packages=(build-essential cmake pkg-config libopenvdb-dev libboost-iostreams-dev libembree-dev libeigen3-dev libtbb-dev
          libopenexr-dev libimath-dev libsuitesparse-dev nlohmann-json3-dev libcli11-dev libgtest-dev
          libbenchmark-dev zlib1g-dev libopenblas0-serial libfreetype-dev fontconfig fonts-liberation2)
# libfreetype-dev, fontconfig, fonts-liberation2: OpenSCAD's text(), in the font OpenSCAD uses by default.
# libopenblas0-serial: CHOLMOD's supernodal factorization (the parametrization's solve) runs 3x faster on it
# than on the reference BLAS; the serial build keeps results independent of the thread count.
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  SUDO=""
  [ "$(id -u)" -eq 0 ] || SUDO="sudo"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

jobs=$(nproc 2>/dev/null || echo 2)
cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j"$jobs"
mkdir -p out
