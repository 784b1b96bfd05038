#!/usr/bin/env python3
"""Two builds of tilerast_bench side by side, interleaved: A, B, A, B, ... for N rounds.

On a shared VM the speed of a core drifts by tens of percent over minutes, so two benchmark runs
made a few minutes apart cannot be compared; alternating the two binaries round by round puts both
in the same spells. Prints, per benchmark, the median and the minimum over the rounds of each
build (ms of real time) and the ratio of the medians.

  bench/ab_compare.py BASE_BENCH NEW_BENCH --filter REGEX [--rounds 5] [--min-time 0.3]

For example, against the last commit (the build directory of a worktree of it):
  git worktree add /tmp/base HEAD && (cd /tmp/base && cmake --preset release &&
    cmake --build --preset release --target tilerast_bench)
  bench/ab_compare.py /tmp/base/build/release/bench/tilerast_bench \\
    build/release/bench/tilerast_bench --filter '^Scene/spot-console/avx512/'
(Run it from the directory the benchmarks find their assets from, the repository's root.)

On the 2-core VM of this project the two cores have not always been equally fast (one ran 20-35%
slower than the other for minutes at a time, 2026-12-13), so one-thread runs left to the scheduler
land on either; --cpu pins every run to the given CPUs (taskset -c), e.g. --cpu 1 for one-thread
benchmarks. Runs of two threads need both cores and show the slower one in their figures."""
import argparse
import json
import statistics
import subprocess
import sys

UNIT_MS = {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}


def run_once(binary, regex, min_time, cpus=None):
    """{benchmark name: ms of real time per iteration} of one run of `binary` (on `cpus`, when given)."""
    cmd = [binary, f"--benchmark_filter={regex}", f"--benchmark_min_time={min_time}", "--benchmark_format=json"]
    if cpus:
        cmd = ["taskset", "-c", cpus] + cmd
    try:
        done = subprocess.run(cmd, capture_output=True, text=True)
    except OSError as e:
        sys.exit(f"ab_compare: cannot run {binary}: {e.strerror}")
    if done.returncode != 0:
        sys.exit(f"ab_compare: {binary} failed (exit {done.returncode}): {done.stderr.strip()[-300:]}")
    if not done.stdout.strip():
        sys.exit(f"ab_compare: no benchmark of {binary} matches {regex!r}")
    try:
        report = json.loads(done.stdout)
    except json.JSONDecodeError as e:
        sys.exit(f"ab_compare: {binary} did not print JSON ({e})")
    times, errored = {}, []
    for b in report.get("benchmarks", []):
        if b.get("run_type", "iteration") != "iteration":
            continue
        if b.get("error_occurred"):  # (skipped on this machine: no time to compare)
            errored.append(f"{b['name']} ({b.get('error_message', 'error')})")
            continue
        times[b["name"]] = b["real_time"] * UNIT_MS[b.get("time_unit", "ns")]
    if errored:
        print(f"ab_compare: left out of {binary}'s run: {', '.join(errored)}", file=sys.stderr)
    if not times:
        sys.exit(f"ab_compare: no benchmark of {binary} that matches {regex!r} ran")
    return times


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("base", help="tilerast_bench of the build to compare against")
    ap.add_argument("new", help="tilerast_bench of the build being measured")
    ap.add_argument("--filter", required=True, help="--benchmark_filter regular expression")
    ap.add_argument("--rounds", type=int, default=5)
    ap.add_argument("--min-time", type=float, default=0.3, help="--benchmark_min_time per benchmark and run")
    ap.add_argument("--cpu", help="run every benchmark process on these CPUs (taskset -c list, e.g. 1)")
    args = ap.parse_args()
    if args.rounds < 1:
        sys.exit("ab_compare: --rounds must be at least 1")

    samples = {"base": {}, "new": {}}
    for r in range(args.rounds):
        for side in ("base", "new"):
            for name, ms in run_once(getattr(args, side), args.filter, args.min_time, args.cpu).items():
                samples[side].setdefault(name, []).append(ms)
        print(f"round {r + 1}/{args.rounds} done", file=sys.stderr)

    names = [n for n in samples["base"] if n in samples["new"]]
    if not names:
        sys.exit("ab_compare: the two builds ran no benchmark in common")
    width = max(len(n) for n in names)
    print(f"{'benchmark':<{width}}  {'base median':>11}  {'base min':>9}  {'new median':>10}  {'new min':>9}  {'new/base':>8}")
    for n in names:
        b, v = samples["base"][n], samples["new"][n]
        bm, vm = statistics.median(b), statistics.median(v)
        print(f"{n:<{width}}  {bm:11.4g}  {min(b):9.4g}  {vm:10.4g}  {min(v):9.4g}  {vm / bm:8.3f}")
    for side in ("base", "new"):
        other = "new" if side == "base" else "base"
        only = sorted(set(samples[side]) - set(samples[other]))
        if only:
            print(f"only in {side}: {', '.join(only)}")


if __name__ == "__main__":
    main()
