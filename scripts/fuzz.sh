#!/usr/bin/env bash
# Fuzzes the parsers (README "Hardening"): scripts/fuzz.sh [SECONDS] [TARGETS...]
#   SECONDS  time per target (default 60)
#   TARGETS  any of: scene_json openscad_csg exr pfm vdb obj ply stl off (default: all of them)
# Configures and builds build-fuzz/ (clang, -DRQ_FUZZ=ON: libFuzzer + AddressSanitizer + UndefinedBehaviorSanitizer;
# a full build of the library the first time), then runs each target for SECONDS, starting from the seeds of
# fuzz/corpus/<target>/ (kept small: they are committed) and from what earlier runs found
# (build-fuzz/corpus/<target>/, not committed). A finding is written to build-fuzz/artifacts/<target>/ (crash-*,
# timeout-*, leak-*, oom-*); minimise it with `build-fuzz/fuzz_<target> -minimize_crash=1 -runs=10000 FILE`,
# fix the parser and keep the input as a test in tests/data/fuzz/. Not run in CI. Exits 1 if anything was found.
# Environment: CXX (a clang++, default clang++-14), JOBS (build jobs, default 2), FUZZ_FLAGS (more libFuzzer flags).
set -euo pipefail
cd "$(dirname "$0")/.."

all_targets=(scene_json openscad_csg dxf exr pfm vdb obj ply stl off)
seconds=60
if [ $# -gt 0 ] && [[ "$1" =~ ^[0-9]+$ ]]; then
  seconds=$1
  shift
fi
targets=("$@")
[ ${#targets[@]} -gt 0 ] || targets=("${all_targets[@]}")
for t in "${targets[@]}"; do
  [[ " ${all_targets[*]} " == *" $t "* ]] || { echo "fuzz: unknown target '$t' (known: ${all_targets[*]})" >&2; exit 2; }
done

cxx=${CXX:-clang++-14}
command -v "$cxx" >/dev/null || { echo "fuzz: $cxx not found (set CXX to a clang++ with libFuzzer)" >&2; exit 2; }
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER="$cxx" "${launcher[@]}" \
  -DRQ_FUZZ=ON -DRANGEQUAD_BUILD_TESTS=OFF -DRANGEQUAD_BUILD_BENCHMARKS=OFF >/dev/null
build_targets=()
for t in "${targets[@]}"; do build_targets+=("fuzz_$t"); done
cmake --build build-fuzz -j"${JOBS:-2}" --target "${build_targets[@]}"

# Findings stop the run of their target; leaks are checked per input; an input slower than 10 s is a hang and
# an allocation above 1 GB a finding (no parser needs that much for the small inputs libFuzzer makes).
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:allocator_may_return_null=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$PWD/scripts/lsan.supp:print_suppressions=0}
found=0
summary=()
for t in "${targets[@]}"; do
  corpus=build-fuzz/corpus/$t
  artifacts=build-fuzz/artifacts/$t
  mkdir -p "$corpus" "$artifacts"
  echo "fuzz: $t for ${seconds}s"
  log=build-fuzz/fuzz_$t.log
  set +e
  # shellcheck disable=SC2086
  build-fuzz/fuzz_"$t" "$corpus" fuzz/corpus/"$t" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
    -malloc_limit_mb=1024 -max_len=16384 -print_final_stats=1 -artifact_prefix="$artifacts/" ${FUZZ_FLAGS:-} \
    >"$log" 2>&1
  status=$?
  set -e
  runs=$(grep -o 'stat::number_of_executed_units: *[0-9]*' "$log" | grep -o '[0-9]*$' || echo "?")
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | grep -o '[0-9]*' || echo "?")
  if [ $status -ne 0 ]; then
    found=1
    summary+=("$t: FOUND something after ${runs} runs (exit $status): see $log and $artifacts/")
    grep -E 'ERROR|SUMMARY|runtime error|uncaught|Test unit written' "$log" | head -5 | sed 's/^/    /'
  else
    summary+=("$t: ${runs} runs in ${seconds}s, coverage ${cov}, nothing found")
  fi
done
echo
printf 'fuzz: %s\n' "${summary[@]}"
exit $found
