#!/usr/bin/env bash
# Meshes the shared real models (../shared/scenes-data) at the defaults and measures each against its
# reference: validity, genus, corners in [70, 110] degrees, the two-sided distance. One row per model,
# tab-separated, on stdout. Usage: scripts/shared_models.sh [OUTDIR] [-- extra mesh options]
# Needs a built ./build/rangequad and python3.
set -euo pipefail
here="$(cd "$(dirname "$0")/.." && pwd)"
bin="$here/build/rangequad"
data="${SCENES_DATA:-$here/../shared/scenes-data}"
out="${1:-/tmp/rangequad-shared}"
shift || true
[ "${1:-}" = "--" ] && shift
mkdir -p "$out"
models=(
  "csg/sphere_bores.csg csg/sphere_bores.ref.ply"
  "csg/pavilion.csg csg/pavilion.ref.ply"
  "csg/candle_stand.csg csg/candle_stand.ref.ply"
  "csg/torus_shell_cut.csg csg/torus_shell_cut.ref.ply"
  "csg/cone_box.csg csg/cone_box.ref.ply"
  "mesh/bunny.obj mesh/bunny.obj"
  "mesh/elephant.off mesh/elephant.off"
  "mesh/lever.stl mesh/lever.stl"
  "mesh/bad-stl-tardis.stl mesh/bad-stl-tardis.stl"
  "mesh/adns2610_dev_circuit_inv.stl mesh/adns2610_dev_circuit_inv.stl"
  "soup/homer_soup.stl soup/homer.ref.ply"
  "broken/bull_nonmanifold_holes.off broken/bull.ref.ply"
  "vdb/fandisk.vdb vdb/fandisk.ref.ply"
  "vdb/skull_ct.vdb vdb/skull_ct.ref.ply"
)
printf 'model\tvalid\tquads\tgenus\tcorners_in_range\tmin_corner\tmax_corner\tmesh_to_ref_max\tmesh_to_ref_p95\tref_to_mesh_max\tref_to_mesh_p95\tseconds\n'
for row in "${models[@]}"; do
  read -r model ref <<<"$row"
  name="$(basename "${model%.*}")"
  start=$(date +%s.%N)
  "$bin" mesh "$data/$model" -o "$out/$name.obj" --stats "$out/$name.stats.json" -q "$@" || true
  end=$(date +%s.%N)
  "$bin" check "$out/$name.obj" --reference "$data/$ref" --json "$out/$name.check.json" \
    --no-self-intersections -q || true
  python3 - "$out/$name.check.json" "$name" "$start" "$end" <<'PY'
import json, sys
c = json.load(open(sys.argv[1]))
rd = c.get("reference_distance", {})
a, b = rd.get("mesh_to_reference", {}), rd.get("reference_to_mesh", {})
q = c.get("quality", {})
corners = q.get("quad_corner_angles_deg", {})
genus = "+".join(str(p.get("genus")) for p in c.get("components", []))
d = rd.get("diagonal", 1.0)
pct = lambda v: round(100.0 * v / d, 3) if v is not None else None
print("\t".join(str(x) for x in [
    sys.argv[2], c.get("valid"), c.get("counts", {}).get("faces"), genus,
    round(100.0 * q.get("good_corner_fraction", 0.0), 1),
    round(corners.get("min", 0.0), 1), round(corners.get("max", 0.0), 1),
    pct(a.get("max")), pct(a.get("p95")), pct(b.get("max")), pct(b.get("p95")),
    round(float(sys.argv[4]) - float(sys.argv[3]), 1)]))
PY
done
