#!/usr/bin/env bash
# Builds if needed (installing what is missing) and runs the whole test suite.
set -euo pipefail
cd "$(dirname "$0")/.."
# --sanitize: the same suite built with AddressSanitizer + UndefinedBehaviorSanitizer in build-asan/ instead.
if [ "${1:-}" = "--sanitize" ]; then
  shift
  exec bash scripts/test_sanitize.sh "$@"
fi
bash scripts/setup.sh
# The OpenSCAD tests compare .scad input, exported through the openscad program, with OpenSCAD's own .csg:
# install it when it is missing (best effort: without it those tests are skipped with a message).
if ! command -v openscad >/dev/null 2>&1 && [ "$(id -u)" -eq 0 ]; then
  echo "test: installing openscad for the OpenSCAD tests"
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends openscad >/dev/null 2>&1 ||
    echo "test: could not install openscad; its tests will be skipped"
fi
# The mesh output tests open the written .msh files with Gmsh: install it when missing (best effort, as above).
if ! command -v gmsh >/dev/null 2>&1 && [ "$(id -u)" -eq 0 ]; then
  echo "test: installing gmsh for the MSH output tests"
  DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends gmsh >/dev/null 2>&1 ||
    echo "test: could not install gmsh; its test will be skipped"
fi
ctest --test-dir build --output-on-failure -j"$(nproc 2>/dev/null || echo 2)" "$@"
