#!/usr/bin/env bash
# Remakes the README tour's pictures (docs/images/) from the built CLI: the default scene's range images,
# cross-field and parametrization at a small resolution, its voxel quads at the defaults, a torus's
# parametrized quads, and the tardis door STL of ../shared/scenes-data when it is there. About a minute.
set -euo pipefail
cd "$(dirname "$0")/.."
R=./build/rangequad
out=docs/images
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
mkdir -p "$out"
$R render --resolution 64 -o "$tmp/scans.exr" -q
$R preview "$tmp/scans.exr" -o "$out/tour_scans.png" --tile 110 --layers 2
$R field --resolution 64 --preview "$out/tour_field.png" -q
$R param --resolution 64 --quads 300 -o "$tmp/param.exr" -q
$R preview "$tmp/param.exr" -o "$out/tour_param.png" --tile 150 --layers 1
$R mesh -o "$tmp/default.obj" -q
$R preview "$tmp/default.obj" -o "$out/tour_voxel_quads.png" --views 2 --tile 420
$R mesh scenes/torus.json --method param --quads 400 -o "$tmp/torus.obj" -q
$R preview "$tmp/torus.obj" -o "$out/tour_param_quads.png" --views 2 --tile 420
tardis=../shared/scenes-data/mesh/bad-stl-tardis.stl
if [ -f "$tardis" ]; then
  $R mesh "$tardis" -o "$tmp/tardis.obj" -q
  $R preview "$tmp/tardis.obj" -o "$out/tour_tardis.png" --views 2 --tile 420
fi
ls -l "$out"
