#!/usr/bin/env bash
# The examples that ship with OpenSCAD through `rangequad mesh`: each is exported to .csg by the openscad
# program, meshed with the CLI's defaults, and tabulated as valid (exit 0: a valid closed manifold quad
# mesh), refused (exit 2: the message, naming the construct and its .csg line), or failed (any other exit:
# an invalid mesh, a crash, or the time limit). Not part of CI (it takes minutes).
# Usage: scripts/openscad_examples.sh [EXAMPLES_DIR] [OUT.md]   (default /usr/share/openscad/examples, stdout)
# Environment: RQ_EXAMPLE_TIMEOUT seconds per example (default 600), RQ_MESH_ARGS extra `rangequad mesh` args.
set -uo pipefail
cd "$(dirname "$0")/.."
examples=${1:-/usr/share/openscad/examples}
out=${2:-/dev/stdout}
limit=${RQ_EXAMPLE_TIMEOUT:-600}
command -v openscad >/dev/null || { echo "openscad_examples: needs the openscad program (apt-get install openscad)" >&2; exit 2; }
cli=build/rangequad
[ -x "$cli" ] || { echo "build first: bash scripts/setup.sh" >&2; exit 2; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
valid=0 refused=0 failed=0 skipped=0
{
  echo "| example | result | seconds | detail |"
  echo "| --- | --- | --- | --- |"
} > "$tmp/table.md"
for scad in "$examples"/*/*.scad; do
  name="$(basename "$(dirname "$scad")")/$(basename "$scad" .scad)"
  base="$tmp/$(echo "$name" | tr '/' '_')"
  # An absolute output path: OpenSCAD 2021 writes a relative .csg path beside the input.
  if ! openscad -q -o "$base.csg" "$scad" > "$base.openscad.log" 2>&1; then
    skipped=$((skipped + 1))
    echo "| $name | not exported | - | openscad: $(grep -m1 -i 'error' "$base.openscad.log" | tr '|' '/' | cut -c1-160) |" >> "$tmp/table.md"
    continue
  fi
  start=$(date +%s.%N)
  timeout "$limit" "$cli" mesh "$base.csg" -o "$base.obj" ${RQ_MESH_ARGS:-} > "$base.out" 2> "$base.err"
  rc=$?
  seconds=$(printf '%.1f' "$(echo "$(date +%s.%N) - $start" | bc)")
  case $rc in
    0) valid=$((valid + 1)); result=valid
       detail=$(grep -m1 '^quads:' "$base.out" | sed 's/;.*//' | cut -c1-120) ;;
    2) refused=$((refused + 1)); result=refused
       detail=$(grep -m1 'error:' "$base.err" | sed "s|$tmp/||; s|rangequad: error: ||" | tr '|' '/' | cut -c1-220) ;;
    124) failed=$((failed + 1)); result="failed (over ${limit} s)"; detail="" ;;
    *) failed=$((failed + 1)); result="failed (exit $rc)"
       detail=$( (grep -m1 'not valid\|error' "$base.err" || tail -1 "$base.err") | tr '|' '/' | cut -c1-220) ;;
  esac
  echo "| $name | $result | $seconds | $detail |" >> "$tmp/table.md"
  echo "$name: $result ($seconds s)" >&2
done
{
  cat "$tmp/table.md"
  echo
  echo "$valid valid, $refused refused, $failed failed, $skipped not exported by openscad"
} > "$out"
