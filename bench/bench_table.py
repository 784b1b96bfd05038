#!/usr/bin/env python3
"""Markdown table of the Scene/<scene>/<backend>/threads:<n> benchmarks in a Google Benchmark JSON
file: one row per scene and thread count, one column per backend, median ms per frame over the
repetitions (the median aggregate when present, else the median of the runs)."""
import json
import re
import statistics
import sys

NAME = re.compile(r"^Scene/([^/]+)/([^/]+)/threads:(\d+)")
BACKENDS = ["scalar", "sse41", "avx2", "avx512"]


def to_ms(value, unit):
    return value * {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}[unit]


def main(path):
    with open(path) as f:
        data = json.load(f)
    runs, medians, order = {}, {}, []
    for b in data.get("benchmarks", []):
        m = NAME.match(b.get("run_name", b["name"]))
        if not m:
            continue
        key = (m.group(1), m.group(2), int(m.group(3)))
        if key not in runs and key not in medians:
            order.append(key)
        ms = b.get("ms_per_frame")
        if ms is None:
            ms = to_ms(b["real_time"], b.get("time_unit", "ns"))
        if b.get("run_type") == "aggregate":
            if b.get("aggregate_name") == "median":
                medians[key] = ms
        else:
            runs.setdefault(key, []).append(ms)
    for key, values in runs.items():
        medians.setdefault(key, statistics.median(values))
    if not medians:
        print("no Scene/ benchmarks in " + path)
        return 1

    backends = [b for b in BACKENDS if any(k[1] == b for k in medians)]
    backends += sorted({k[1] for k in medians} - set(backends))
    rows = []
    for scene, _, threads in order:
        if (scene, threads) not in rows:
            rows.append((scene, threads))
    ctx = data.get("context", {})
    print(f"Median ms/frame ({ctx.get('num_cpus', '?')} CPUs at {ctx.get('mhz_per_cpu', '?')} MHz, "
          f"{ctx.get('date', '')})\n")
    print("| scene | threads | " + " | ".join(backends) + " |")
    print("| --- | ---: | " + " | ".join("---:" for _ in backends) + " |")
    for scene, threads in rows:
        cells = []
        for b in backends:
            v = medians.get((scene, b, threads))
            cells.append("-" if v is None else f"{v:.2f}")
        print(f"| {scene} | {threads} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else "build/bench.json"))
