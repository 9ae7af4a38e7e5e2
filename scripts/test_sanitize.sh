#!/usr/bin/env bash
# The test suite under AddressSanitizer + UndefinedBehaviorSanitizer (README "Hardening"); also run as
# `scripts/test.sh --sanitize [CTEST ARGS...]`. Builds build-asan/ (clang, -DRQ_SANITIZE=ON, RelWithDebInfo; a
# full build of the library the first time, about 15 minutes on 2 cores) and runs the suite there with ctest;
# extra arguments go to ctest (e.g. -R 'MeshIo|RangeImageIo' for a subset). Any sanitizer report fails its
# test: UB aborts (-fno-sanitize-recover), ASan stops at the first error, LeakSanitizer checks at exit.
# Environment: CXX (default clang++-14, else c++), JOBS (build jobs, default 2).
set -euo pipefail
cd "$(dirname "$0")/.."
cxx=${CXX:-clang++-14}
command -v "$cxx" >/dev/null || cxx=c++
launcher=()
command -v ccache >/dev/null && launcher=(-DCMAKE_CXX_COMPILER_LAUNCHER=ccache)
cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_COMPILER="$cxx" "${launcher[@]}" \
  -DRQ_SANITIZE=ON -DRANGEQUAD_BUILD_BENCHMARKS=OFF >/dev/null
cmake --build build-asan -j"${JOBS:-2}" --target rangequad rangequad_tests
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:strict_string_checks=1:detect_stack_use_after_return=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$PWD/scripts/lsan.supp:print_suppressions=0}
ctest --test-dir build-asan --output-on-failure -j"$(nproc 2>/dev/null || echo 2)" "$@"
