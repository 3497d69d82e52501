#!/bin/bash
# Builds the fuzz targets with clang and runs each for a bounded time:
#   run-fuzzers.sh [BUILD_DIR] [SECONDS]   (defaults: build/fuzz, 60)
# What tests/run-all.sh runs after the sanitizer builds.
set -euo pipefail
cd "$(dirname "$0")/../.."
dir=${1:-build/fuzz}
seconds=${2:-60}
CC=clang CXX=clang++ cmake -S . -B "$dir" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DIMUFUSE_FUZZ=ON \
  -DIMUFUSE_BUILD_BENCHMARKS=OFF -DIMUFUSE_FUZZ_SECONDS="$seconds" >/dev/null
cmake --build "$dir" -j "${JOBS:-$(nproc)}" --target fuzz_config fuzz_command fuzz_frame fuzz_csv
ctest --test-dir "$dir" -L fuzz --output-on-failure -j "${JOBS:-$(nproc)}"
