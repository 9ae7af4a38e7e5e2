#!/usr/bin/env bash
# Scene regression suite: scripts/regress.sh [--update] [--fast] [--out DIR] [SCENES...]
# Runs every scene (default: this checkout's scenes/ folder) through the whole pipeline with the parameters
# stored with it, compares the result with its stored expectations, prints one row per scene, writes the
# table as DIR/regress.json and DIR/regress.md (default DIR: out/regress) and exits 1 if any scene fails.
# --fast: only the scenes marked "fast"; --update: rewrite the expectations from the results (shows the diff).
# A thin wrapper over `build/rangequad regress` (builds it first when needed); see scenes/README.md.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
if [ ! -x "$root/build/rangequad" ]; then
  bash "$root/scripts/setup.sh"
else
  cmake --build "$root/build" --target rangequad >/dev/null
fi
options=()
scenes=()
out="$root/out/regress"
while [ $# -gt 0 ]; do
  case "$1" in
    --update|--fast|-q|--quiet) options+=("$1") ;;
    --out) [ $# -ge 2 ] || { echo "regress.sh: --out needs a folder" >&2; exit 2; }; out="$2"; shift ;;
    --out=*) out="${1#--out=}" ;;
    -h|--help) sed -n '2,7p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
    -*) echo "regress.sh: unknown option $1 (see --help)" >&2; exit 2 ;;
    *) scenes+=("$1") ;;
  esac
  shift
done
[ ${#scenes[@]} -gt 0 ] || scenes=("$root/scenes")
exec "$root/build/rangequad" regress "${options[@]+"${options[@]}"}" --out "$out" "${scenes[@]}"
