#!/usr/bin/env bash
# Regenerates the derived files of scenes/: torus_levelset.vdb (the level set of torus.json) and
# torus_soup.obj (a triangle soup of the same torus). See tools/make_scene_data.cpp.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
[ -d "$root/build" ] || bash "$root/scripts/setup.sh"
cmake --build "$root/build" --target rangequad_make_scene_data >/dev/null
"$root/build/rangequad_make_scene_data" "$root/scenes"
