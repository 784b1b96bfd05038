#!/usr/bin/env bash
# Builds the release preset, runs the whole benchmark suite with fixed settings, writes the JSON
# (build/bench.json), prints the Markdown tables (bench/bench_table.py) and plots frame time against
# triangle count (build/bench-scaling.png, bench/bench_plot.py, needs gnuplot).
#
#   bench/run_bench.sh [--peer] [--no-build] [tilerast_bench arguments...]
#
# --no-build: run the benchmarks already built in build/release (otherwise the release preset is
# configured and tilerast_bench built first, which takes minutes the first time).
# 3 repetitions of every benchmark: >= 1 s each for Scene/, Fillrate/, Stage/, Present/, and
# >= 0.3 s each for Scaling/ (set in bench_scaling.cpp). The whole suite takes about 10 minutes on
# 2 cores (the README's Performance section gives the measured time); under 15.
# --peer: afterwards, tilerast_peer --threads 2 --frames 30 with llvmpipe on 2 and on 1 thread
# (tilerast against Mesa's llvmpipe on the canonical scenes), when it was built (needs EGL +
# libOpenGL).
# Extra arguments go to tilerast_bench (e.g. --benchmark_filter='Scene/|Scaling/').
set -euo pipefail
cd "$(dirname "$0")/.."

peer=0
build=1
args=()
for a in "$@"; do
  case "$a" in
    --peer) peer=1 ;;
    --no-build) build=0 ;;
    -h | --help)
      sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//'
      exit 0
      ;;
    *) args+=("$a") ;;
  esac
done

if [[ $build == 1 ]]; then
  cmake --preset release
  cmake --build --preset release --target tilerast_bench
  if [[ $peer == 1 ]]; then
    cmake --build --preset release --target tilerast_peer || echo "tilerast_peer did not build; --peer will be skipped"
  fi
elif [[ ! -x build/release/bench/tilerast_bench ]]; then
  echo "run_bench: --no-build, but build/release/bench/tilerast_bench is not built" >&2
  exit 1
fi

mkdir -p build
# How long a cache line takes between the first two CPUs and back (bench_machine.cpp): on a VM it
# changes from minute to minute, and two-thread frames with it.
round_trip() {
  ./build/release/bench/tilerast_bench --benchmark_filter='^Machine/cross_core_round_trip$' --benchmark_min_time=0.2 2>/dev/null |
    awk '/^Machine\//{print $2 " " $3}'
}
echo "load before: $(uptime); cross-core round trip: $(round_trip)"
start=$(date +%s)
rm -f build/bench.json  # (a stale file must not be tabulated as this run's)
./build/release/bench/tilerast_bench \
  --benchmark_repetitions=3 \
  --benchmark_min_time=1.0 \
  --benchmark_report_aggregates_only=false \
  --benchmark_out=build/bench.json \
  --benchmark_out_format=json \
  "${args[@]+"${args[@]}"}"
end=$(date +%s)
echo "suite: $((end - start)) s; load after: $(uptime); cross-core round trip: $(round_trip)"
echo
# Google Benchmark exits 0 when its filter matches nothing, leaving an empty file.
if [[ ! -s build/bench.json ]]; then
  echo "run_bench: no benchmark ran (does the filter match any? tilerast_bench --benchmark_list_tests lists them)" >&2
  exit 1
fi

python3 bench/bench_table.py build/bench.json
python3 bench/bench_plot.py build/bench.json build/bench-scaling.png

if [[ $peer == 1 ]]; then
  echo
  if [[ -x build/release/bench/peer/tilerast_peer ]]; then
    # llvmpipe at both of its thread settings (LP_NUM_THREADS is read once per process); the
    # README compares against the faster one.
    # Exit 3: llvmpipe is not to be had here (said on stderr); the rest of the run stands.
    peer_run() { ./build/release/bench/peer/tilerast_peer --threads 2 --gl-threads "$1" --frames 30 || [[ $? == 3 ]]; }
    peer_run 2
    echo
    peer_run 1
  else
    echo "tilerast_peer was not built (EGL/libOpenGL missing); peer comparison skipped"
  fi
fi
