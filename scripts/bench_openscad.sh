#!/usr/bin/env bash
# OpenSCAD benchmark: ray throughput on scenes/grid200.scad (200 primitives) read as CSG (smooth primitives,
# BVH over the union), against the same model exported by OpenSCAD as a mesh and traced with Embree.
# Needs the openscad program (apt-get install openscad) and a build (scripts/setup.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
command -v openscad >/dev/null || { echo "bench_openscad: needs the openscad program (apt-get install openscad)" >&2; exit 2; }
bench=build/rangequad_bench
[ -x "$bench" ] || { echo "build first: bash scripts/setup.sh" >&2; exit 2; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
openscad -q -o "$tmp/grid200.csg" scenes/grid200.scad
openscad -q -o "$tmp/grid200.stl" scenes/grid200.scad
"$bench" "$tmp/grid200.csg" --views 26 --resolution 256 --runs 3 "$@"
"$bench" "$tmp/grid200.stl" --views 26 --resolution 256 --runs 3 "$@"
