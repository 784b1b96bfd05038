#!/usr/bin/env bash
# Builds the libFuzzer targets (clang, ASan + UBSan, debug assertions on) in build/fuzz and runs
# each for N seconds (default 600) on its corpus in fuzz/corpus/<target>/. New inputs go to
# build/fuzz/corpus/<target>/ (merge the interesting ones into fuzz/corpus by hand:
# fuzz_<target> -merge=1 fuzz/corpus/<target> build/fuzz/corpus/<target>); crashes go to
# build/fuzz/artifacts/.
#
#   bash fuzz/run.sh [seconds] [target...]      targets: obj_loader frame presenter
set -euo pipefail
cd "$(dirname "$0")/.."
seconds=${1:-600}
shift || true
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=(obj_loader frame presenter)

TILERAST_EXTRA_PACKAGES="clang ${TILERAST_EXTRA_PACKAGES:-}" bash cmake/install-deps.sh
cmake -S . -B build/fuzz -DCMAKE_BUILD_TYPE=Fuzz -DCMAKE_CXX_COMPILER=clang++ \
  -DCMAKE_CXX_FLAGS="-O1 -g -fno-omit-frame-pointer -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined" \
  -DTILERAST_BUILD_FUZZERS=ON -DTILERAST_BUILD_TESTS=OFF -DTILERAST_BUILD_BENCH=OFF >/dev/null
cmake --build build/fuzz -j2 --target "${targets[@]/#/fuzz_}"

export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
mkdir -p build/fuzz/artifacts
for t in "${targets[@]}"; do
  mkdir -p "build/fuzz/corpus/$t"
  echo "fuzz: $t for ${seconds}s" >&2
  "build/fuzz/fuzz/fuzz_$t" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=4096 -max_len=16384 \
    -print_final_stats=1 -artifact_prefix="build/fuzz/artifacts/$t-" \
    "build/fuzz/corpus/$t" "fuzz/corpus/$t" 2>&1 | tee "build/fuzz/$t.log" | grep -E '^#[0-9]+ +(INITED|DONE|pulse)|ERROR|SUMMARY|stat::' >&2 || true
done
