#!/usr/bin/env bash
# Builds the release preset, runs the whole benchmark suite with fixed settings and prints the
# per-scene table. 3 repetitions x >= 1 s per benchmark: about 6 minutes on 2 cores (under 15).
# Extra arguments go to tilerast_bench (e.g. --benchmark_filter='Scene/').
set -euo pipefail
cd "$(dirname "$0")/.."

cmake --preset release
cmake --build --preset release

mkdir -p build
./build/release/bench/tilerast_bench \
  --benchmark_repetitions=3 \
  --benchmark_min_time=1.0 \
  --benchmark_report_aggregates_only=false \
  --benchmark_out=build/bench.json \
  --benchmark_out_format=json \
  "$@"

python3 bench/bench_table.py build/bench.json
