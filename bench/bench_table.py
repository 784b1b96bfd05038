#!/usr/bin/env python3
"""Markdown tables of a Google Benchmark JSON file from tilerast_bench.

First the Scene/<scene>/<backend>/threads:<n> table: one row per scene and thread count, one column
per backend, median ms per frame over the repetitions (the median aggregate when present, else the
median of the runs), and where those frames' time goes: the stage times of the best backend
(FrameStats::stages, counters vertex_ms, primitive_ms and raster_ms), the stage that dominates, and
the raster stage of each SIMD backend against the scalar one. Then, for whichever families the
file holds:
  Scaling/triangles  ms per frame and ns per triangle against the triangle count, per backend and
                     thread count, the local growth exponent and notes where growth is not linear
  Scaling/pixels     the same against the frame size (ns per pixel)
  Fillrate/          covered Gpixels/s per triangle size and backend (FillrateShaded/ too)
  Stage/             per-stage time and throughput
  Present/           encoded bytes per frame against the naive encoder
Every value is the median over the repetitions, as above.

  bench_table.py [build/bench.json] [--scene-only]"""
import json
import math
import re
import statistics
import sys

NAME = re.compile(r"^Scene/([^/]+)/([^/]+)/threads:(\d+)")
BACKENDS = ["scalar", "sse41", "avx2", "avx512"]


def to_ms(value, unit):
    return value * {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}[unit]


def collect_medians(benchmarks, pattern, key_of, name_of=lambda b: b.get("run_name", b["name"])):
    """Median ms per frame for every benchmark whose name matches `pattern`, keyed by
    key_of(match): the median aggregate where the file has one, else the median of the runs.
    Returns (medians, keys in first-seen order)."""
    runs, medians, order = {}, {}, []
    for b in benchmarks:
        m = pattern.match(name_of(b))
        if not m:
            continue
        key = key_of(m)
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
    return medians, order


def load_report(path, tool):
    """The Google Benchmark JSON report at `path`, without the benchmarks that reported an error
    (a run skipped for what this machine lacks has no time, and would read as 0 ms); exits with a
    one-line message naming `tool` when the file is missing or is no such report."""
    try:
        with open(path) as f:
            data = json.load(f)
    except OSError as e:
        sys.exit(f"{tool}: cannot read {path}: {e.strerror}")
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        sys.exit(f"{tool}: {path} is not a JSON benchmark report ({e})")
    if not isinstance(data, dict) or not isinstance(data.get("benchmarks"), list):
        sys.exit(f"{tool}: {path} is not a Google Benchmark JSON report (no \"benchmarks\" list)")
    errored = sorted({b.get("run_name", b.get("name", "?")) for b in data["benchmarks"] if b.get("error_occurred")})
    if errored:
        print(f"{tool}: left out {len(errored)} benchmark(s) that reported an error: {', '.join(errored)}",
              file=sys.stderr)
    data["benchmarks"] = [b for b in data["benchmarks"] if isinstance(b, dict) and "name" in b and not b.get("error_occurred")]
    return data


def main(path, scene_only=False):
    data = load_report(path, "bench_table")
    medians, order = collect_medians(data.get("benchmarks", []), NAME,
                                     lambda m: (m.group(1), m.group(2), int(m.group(3))))
    if not medians:
        print("no Scene/ benchmarks in " + path)
        if not print_other_families(data, scene_only):
            print("bench_table: no benchmarks of the families it tabulates in " + path)
        return 0

    backends = [b for b in BACKENDS if any(k[1] == b for k in medians)]
    backends += sorted({k[1] for k in medians} - set(backends))
    rows = []
    for scene, _, threads in order:
        if (scene, threads) not in rows:
            rows.append((scene, threads))
    ctx = data.get("context", {})
    # The machine's cross-core round trip in this run (bench_machine.cpp), which two-thread frames
    # on a VM follow.
    trips = [to_ms(b["real_time"], b.get("time_unit", "ns")) * 1e6 for b in data.get("benchmarks", [])
             if b.get("run_name", b.get("name", "")) == "Machine/cross_core_round_trip" and b.get("run_type") != "aggregate"]
    trip = f", cross-core round trip {statistics.median(trips):.0f} ns" if trips else ""
    print(f"Median ms/frame ({ctx.get('num_cpus', '?')} CPUs at {ctx.get('mhz_per_cpu', '?')} MHz, "
          f"{ctx.get('date', '')}{trip})\n")
    print("| scene | threads | " + " | ".join(backends) + " |")
    print("| --- | ---: | " + " | ".join("---:" for _ in backends) + " |")
    for scene, threads in rows:
        cells = []
        for b in backends:
            v = medians.get((scene, b, threads))
            cells.append("-" if v is None else f"{v:.2f}")
        print(f"| {scene} | {threads} | " + " | ".join(cells) + " |")
    print_scene_stages(data)
    print_other_families(data, scene_only)
    return 0


STAGES = ["vertex_ms", "primitive_ms", "raster_ms"]


def print_scene_stages(data):
    med = median_fields(data, re.compile(r"^Scene/([^/]+)/([^/]+)/threads:(\d+)$"))
    if not any(STAGES[0] in f for f in med.values()):
        return False  # (a file from before the stage counters)
    backends = sorted({b for _, b, _ in med}, key=backend_rank)
    best, simd = backends[-1], [b for b in backends if b != "scalar"]
    print(f"\nWhere the time goes: ms per frame of each stage ({best}; in a banded frame, the band that "
          f"ended last), and the raster stage of each SIMD backend against the scalar reference's\n")
    rows = []
    for (scene, backend, threads), f in med.items():
        if backend != best or STAGES[0] not in f:
            continue
        stages = [f.get(s) for s in STAGES]
        dominant = STAGES[max(range(len(STAGES)), key=lambda i: stages[i] or 0)].removesuffix("_ms")
        scalar = med.get((scene, "scalar", threads), {}).get("raster_ms")
        ratios = []
        for b in simd:
            r = med.get((scene, b, threads), {}).get("raster_ms")
            ratios.append(f"{scalar / r:.2f}x" if scalar and r else "-")
        rows.append([scene, threads] + [fmt(v) for v in stages] + [dominant] + ratios)
    table(["scene", "threads", "vertex", "primitive", "raster", "dominant"] + [f"scalar / {b} raster" for b in simd],
          ["---", "---:", "---:", "---:", "---:", "---"] + ["---:"] * len(simd), rows)
    return True


# ---------------------------------------------------------------------------------------------
# The other families. median_fields(data, regex) -> {match groups: {field: median}} in file order.

def run_fields(b):
    f = {k: v for k, v in b.items() if isinstance(v, (int, float)) and not isinstance(v, bool)}
    unit = b.get("time_unit", "ns")
    if "real_time" in b:
        f["real_ms"] = to_ms(b["real_time"], unit)
    if "cpu_time" in b:
        f["cpu_ms"] = to_ms(b["cpu_time"], unit)
    return f


SUFFIX = re.compile(r"(/(?:min_time:[^/]+|real_time|manual_time|repeats:\d+|iterations:\d+))+$")


def base_name(b):
    """The registered name without Google Benchmark's option suffixes (/min_time:0.300/real_time)."""
    return SUFFIX.sub("", b.get("run_name", b["name"]))


def median_fields(data, regex):
    runs, aggs, order = {}, {}, []
    for b in data.get("benchmarks", []):
        m = regex.match(base_name(b))
        if not m:
            continue
        key = m.groups()
        if key not in runs and key not in aggs:
            order.append(key)
        if b.get("run_type") == "aggregate":
            if b.get("aggregate_name") == "median":
                aggs[key] = run_fields(b)
        else:
            runs.setdefault(key, []).append(run_fields(b))
    out = {}
    for key in order:
        if key in aggs:
            out[key] = aggs[key]
        else:
            fields = set().union(*(r.keys() for r in runs[key]))
            out[key] = {f: statistics.median([r[f] for r in runs[key] if f in r]) for f in fields}
    return out


def backend_rank(name):
    return BACKENDS.index(name) if name in BACKENDS else len(BACKENDS)


def fmt(v, digits=None):
    if v is None:
        return "-"
    if digits is not None:
        return f"{v:.{digits}f}"
    a = abs(v)
    if a >= 100:
        return f"{v:,.0f}"
    if a >= 10:
        return f"{v:.1f}"
    if a >= 1:
        return f"{v:.2f}"
    return f"{v:.3f}"


def table(header, align, rows):
    print("| " + " | ".join(header) + " |")
    print("| " + " | ".join(align) + " |")
    for r in rows:
        print("| " + " | ".join(r) + " |")
    print()


def growth_notes(label, points, unit_name):
    """points: [(size, ms)] in increasing size. Local exponent e = dlog(ms)/dlog(size) between
    neighbouring sizes: 1 is linear, 0 is flat (a fixed per-frame cost dominates), above 1 is worse
    than linear. One note line per configuration."""
    if len(points) < 2:
        return []
    exps = [(n0, n1, math.log(t1 / t0) / math.log(n1 / n0))
            for (n0, t0), (n1, t1) in zip(points, points[1:]) if t0 > 0 and t1 > 0]
    per = [t * 1e6 / n for n, t in points]  # ns per unit
    parts = [f"ns/{unit_name} {fmt(per[0])} -> {fmt(per[-1])}"
             + (f" ({max(per) / min(per):.0f}x range: not linear overall)" if max(per) > 2 * min(per)
                else " (within 2x: about linear throughout)")]
    flat_to = None
    for n0, n1, e in exps:
        if e < 0.5:
            flat_to = n1
        else:
            break
    if flat_to is not None:
        parts.append(f"nearly flat (fixed per-frame cost) up to {flat_to:,}")
    linear_from = next((n0 for i, (n0, _, _) in enumerate(exps) if all(x[2] >= 0.75 for x in exps[i:])), None)
    if linear_from is None:
        parts.append("not yet linear at the top of the range (last step exponent "
                     f"{exps[-1][2]:.2f})")
    elif linear_from != points[0][0]:
        parts.append(f"near linear (exponent >= 0.75) from {linear_from:,} on")
    changes = [f"{n0:,}->{n1:,}" for (n0, _), (n1, _), a, b in
               zip(points, points[1:], per, per[1:]) if max(a, b) > 2 * min(a, b)]
    if changes:
        parts.append(f"ns/{unit_name} changes by >2x at " + ", ".join(changes))
    worse = [f"{n0:,}->{n1:,} ({e:.2f})" for n0, n1, e in exps if e > 1.2]
    if worse:
        parts.append("worse than linear at " + ", ".join(worse))
    return [f"- **{label}**: " + "; ".join(parts)]


def print_scaling(data, family, unit_name, size_of, size_label):
    rx = re.compile(r"^Scaling/" + family + r"/([^/]+)/threads:(\d+)/(?:tris:)?([0-9x]+)$")
    med = median_fields(data, rx)
    if not med:
        return False
    configs = sorted({(k[0], int(k[1])) for k in med}, key=lambda c: (backend_rank(c[0]), -c[1]))
    sizes = []
    for k in med:
        if k[2] not in sizes:
            sizes.append(k[2])
    sizes.sort(key=size_of)
    cols = [f"{b} x{t}" for b, t in configs]
    per_key = "ns_per_triangle" if family == "triangles" else "ns_per_pixel"

    def get(b, t, s, field):
        f = med.get((b, str(t), s))
        if f is None:
            return None
        if field == "ms":
            return f.get("ms_per_frame", f.get("real_ms"))
        return f.get(field)

    what = "triangle count (UV sphere, 1920x1080)" if family == "triangles" else "frame size (spot, 5,856 triangles)"
    print(f"### Scaling: {what}\n")
    print(f"Median ms per frame (backend x threads):\n")
    rows = [[size_label(s)] + [fmt(get(b, t, s, "ms")) for b, t in configs] for s in sizes]
    table([unit_name + "s"] + cols, ["---:"] * (1 + len(cols)), rows)
    print(f"ns per {unit_name} (frame time / {unit_name}s):\n")
    rows = [[size_label(s)] + [fmt(get(b, t, s, per_key)) for b, t in configs] for s in sizes]
    table([unit_name + "s"] + cols, ["---:"] * (1 + len(cols)), rows)
    print("Local growth exponent d log(time) / d log(" + unit_name + "s) between neighbouring rows "
          "(1 = linear, 0 = flat):\n")
    rows = []
    for s0, s1 in zip(sizes, sizes[1:]):
        cells = []
        for b, t in configs:
            t0, t1 = get(b, t, s0, "ms"), get(b, t, s1, "ms")
            cells.append("-" if not t0 or not t1 else f"{math.log(t1 / t0) / math.log(size_of(s1) / size_of(s0)):.2f}")
        rows.append([f"{size_label(s0)} -> {size_label(s1)}"] + cells)
    table(["step"] + cols, ["---"] + ["---:"] * len(cols), rows)
    notes = []
    for b, t in configs:
        pts = [(size_of(s), get(b, t, s, "ms")) for s in sizes if get(b, t, s, "ms")]
        notes += growth_notes(f"{b} x{t}", pts, unit_name)
    print("\n".join(notes) + "\n")
    return True


def print_fillrate(data, family="Fillrate", what="unlit right triangles"):
    med = median_fields(data, re.compile(r"^" + family + r"/([^/]+)/px:(\d+)$"))
    if not med:
        return False
    backends = sorted({k[0] for k in med}, key=backend_rank)
    areas = sorted({int(k[1]) for k in med})
    print(f"### {family} (raster only, 1024x1024, {what})\n")
    print("Covered Gpixels/s (Mtris/s), one thread:\n")
    rows = []
    for a in areas:
        cells = []
        for b in backends:
            f = med.get((b, str(a)))
            cells.append("-" if f is None else f"{fmt(f.get('Gpixels/s'))} ({fmt(f.get('Mtris/s'))})")
        rows.append([f"{a} px"] + cells)
    table(["triangle"] + backends, ["---:"] * (1 + len(backends)), rows)
    return True


def print_stage(data):
    med = median_fields(data, re.compile(r"^(Stage/[^/]+/[^/]+(?:/[^/]+)?)$"))
    if not med:
        return False
    print("### Stages (1920x1080, frame 17, one thread)\n")
    rows = []
    for (name,), f in med.items():
        rate = []
        for c in ("Mverts/s", "Mtris/s", "Gpixels/s"):
            if c in f:
                rate.append(f"{fmt(f[c])} {c}")
        rows.append([name, fmt(f.get("real_ms")), ", ".join(rate)])
    table(["stage", "ms", "throughput"], ["---", "---:", "---"], rows)
    return True


def print_present(data):
    med = median_fields(data, re.compile(r"^(Present/.*)$"))
    if not med:
        return False
    print("### Console presenter (240x134 frames, 240x67 cells)\n")
    rows = []
    for (name,), f in med.items():
        bytes_ = f.get("bytes/frame")
        naive = f.get("naive_bytes/frame")
        cells = f.get("cells_changed/frame", f.get("cells/frame"))
        ratio = f"{naive / bytes_:.1f}x" if bytes_ and naive else "-"
        rows.append([name, fmt(f["real_ms"] * 1e3) if "real_ms" in f else "-",
                     fmt(bytes_, 0) if bytes_ is not None else "-", fmt(naive, 0) if naive is not None else "-",
                     ratio, fmt(cells, 0) if cells is not None else "-"])
    table(["benchmark", "us/frame", "bytes/frame", "naive bytes/frame", "naive / this", "cells changed/frame"],
          ["---", "---:", "---:", "---:", "---:", "---:"], rows)
    return True


def tri_size(s):
    return int(s)


def px_size(s):
    w, h = s.split("x")
    return int(w) * int(h)


def print_other_families(data, scene_only=False):
    if scene_only:
        return False
    any_ = False
    print()
    any_ |= print_scaling(data, "triangles", "triangle", tri_size, lambda s: f"{int(s):,}")
    any_ |= print_scaling(data, "pixels", "pixel", px_size, lambda s: f"{s} ({px_size(s):,})")
    any_ |= print_fillrate(data)
    any_ |= print_fillrate(data, "FillrateShaded", "right triangles, Phong, checker texture")
    any_ |= print_stage(data)
    any_ |= print_present(data)
    return any_


if __name__ == "__main__":
    import argparse
    import signal
    signal.signal(signal.SIGPIPE, signal.SIG_DFL)  # (| head: end quietly, as a shell tool does)
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("json", nargs="?", default="build/bench.json", help="tilerast_bench's JSON output (default: %(default)s)")
    ap.add_argument("--scene-only", action="store_true", help="only the Scene/ tables")
    args = ap.parse_args()
    sys.exit(main(args.json, args.scene_only))
