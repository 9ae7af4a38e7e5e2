#!/usr/bin/env bash
# Acquisition benchmark: hits/s (median of 5 runs) and peak memory per source kind at 26 views x 256 px.
# Usage: scripts/bench.sh [extra rangequad_bench options]. Needs a build (scripts/setup.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
data=../shared/scenes-data
bench=build/rangequad_bench
[ -x "$bench" ] || { echo "build first: bash scripts/setup.sh" >&2; exit 2; }
inputs=(scenes/bracket.json scenes/sphere.json default)
[ -d "$data" ] && inputs+=("$data/mesh/bunny.obj" "$data/soup/homer_soup.stl" "$data/vdb/fandisk.vdb")
for i in "${inputs[@]}"; do
  "$bench" "$i" --views 26 --resolution 256 --runs 5 "$@"
done
