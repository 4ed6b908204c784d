#!/usr/bin/env bash
# README command 2: build and run the whole test suite -- the release build (with MPI), then the
# same suite built under AddressSanitizer + UndefinedBehaviorSanitizer (any report fails), then
# each libFuzzer target (clang) for a short fixed time on a seed corpus of small valid inputs.
# VSLCUTS_QUICK=1 runs the release suite only; VSLCUTS_FUZZ_SECONDS sets the fuzz time.
set -euo pipefail
cd "$(dirname "$0")/.."
# The release build with MPI (Open MPI), so that the distributed tests run (mpiexec -n 3 on
# loopback); the sanitizer and fuzz builds below are the builds without it.
# The tests of `pip install .`, of the Blender add-on (Debian's Blender 3.4, headless) and of the
# format (clang-format).
scripts/deps.sh python3-pip python3-venv python3-setuptools python3-wheel blender clang-format
VSLCUTS_MPI=1 scripts/build.sh
ctest --test-dir build --output-on-failure -j"$(nproc)"
# Images.BitIdenticalToTheRecord skips itself on a machine or build unlike its record's: say why.
sed -n '/^SKIPPED: this machine/,/^(re-record/p' build/Testing/Temporary/LastTest.log
[ "${VSLCUTS_QUICK:-0}" = 1 ] && exit 0

# The suite under the sanitizers, built with the same compiler as the release run (random
# realisations depend on the compiler: C++ leaves the order of function arguments open).
export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1:strict_string_checks=1
export UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DVSLCUTS_SANITIZE=ON -DVSLCUTS_BUILD_BENCH=OFF >/dev/null
cmake --build build-asan -j"$(nproc)"
ctest --test-dir build-asan --output-on-failure -j"$(nproc)"

# Fuzzing (libFuzzer needs clang): seeds are the test scenes and a tiny EXR.
scripts/deps.sh clang
CC=clang CXX=clang++ cmake -S . -B build-fuzz -DCMAKE_BUILD_TYPE=RelWithDebInfo -DVSLCUTS_FUZZ=ON \
  -DVSLCUTS_BUILD_TESTS=OFF -DVSLCUTS_BUILD_BENCH=OFF >/dev/null
cmake --build build-fuzz -j"$(nproc)" --target fuzz_gltf fuzz_exr
secs="${VSLCUTS_FUZZ_SECONDS:-45}"
corpus=build-fuzz/corpus
rm -rf "$corpus" && mkdir -p "$corpus/gltf" "$corpus/exr"
cp tests/data/*.gltf "$corpus/gltf/"
build/cli/vslcuts render builtin:cornell_box --width 8 --height 8 --spp 1 --no-png -q -o "$corpus/exr/seed.exr"
for t in gltf exr; do
  echo "fuzz_$t: ${secs} s"
  log=build-fuzz/fuzz_$t.log
  if ! build-fuzz/tests/fuzz/fuzz_$t -max_total_time="$secs" -timeout=30 -rss_limit_mb=4096 \
      -print_final_stats=1 -artifact_prefix=build-fuzz/fuzz_$t- "$corpus/$t" > "$log" 2>&1; then
    tail -n 60 "$log"
    echo "fuzz_$t found a failure (the input is in build-fuzz/fuzz_$t-*)"
    exit 1
  fi
  grep -E "^stat::number_of_executed_units|^stat::peak_rss_mb|Done [0-9]+ runs" "$log" || true
done
