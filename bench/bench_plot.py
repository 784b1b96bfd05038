#!/usr/bin/env python3
"""Plot of the Scaling/triangles/<backend>/threads:<n>/tris:<count> benchmarks in a Google Benchmark
JSON file: median ms per frame (log scale) against the triangle count (log scale), one line per
backend and thread count, drawn by gnuplot (pngcairo, else png) from a temporary data file.
Without gnuplot it says so and exits 0 (the tables do not need it).

  bench_plot.py [build/bench.json] [build/bench-scaling.png]"""
import math
import os
import re
import shutil
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_table import collect_medians, load_report  # noqa: E402

NAME = re.compile(r"^Scaling/triangles/([^/]+)/threads:(\d+)/tris:(\d+)$")
SUFFIX = re.compile(r"(/(?:min_time:[^/]+|real_time|manual_time|repeats:\d+|iterations:\d+))+$")
BACKENDS = ["scalar", "sse41", "avx2", "avx512"]


def load(path):
    data = load_report(path, "bench_plot")
    medians, _ = collect_medians(data.get("benchmarks", []), NAME,
                                 lambda m: (m.group(1), int(m.group(2)), int(m.group(3))),
                                 lambda b: SUFFIX.sub("", b.get("run_name", b["name"])))
    return data, medians


def main(argv):
    import argparse
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("json", nargs="?", default="build/bench.json", help="tilerast_bench's JSON output (default: %(default)s)")
    ap.add_argument("png", nargs="?", default="build/bench-scaling.png", help="the plot to write (default: %(default)s)")
    args = ap.parse_args(argv[1:])
    src, out = args.json, args.png
    gnuplot = shutil.which("gnuplot")
    if gnuplot is None:
        print("bench_plot: gnuplot not found (apt-get install gnuplot-nox); plot skipped")
        return 0
    data, medians = load(src)
    if not medians:
        print(f"bench_plot: no Scaling/triangles benchmarks in {src}; plot skipped")
        return 0
    configs = sorted({(k[0], k[1]) for k in medians},
                     key=lambda c: (BACKENDS.index(c[0]) if c[0] in BACKENDS else 99, -c[1]))
    terminals = subprocess.run([gnuplot, "-e", "set terminal"], capture_output=True, text=True).stdout
    terminals += subprocess.run([gnuplot, "-e", "set terminal"], capture_output=True, text=True).stderr
    term = ("set terminal pngcairo size 900,560 font 'sans,10'" if "pngcairo" in terminals
            else "set terminal png size 900,560")
    ctx = data.get("context", {})
    title = f"tilerast: UV sphere at 1920x1080, frame time vs triangle count ({ctx.get('date', '')[:10]})"

    with tempfile.TemporaryDirectory() as tmp:
        dat = os.path.join(tmp, "scaling.dat")
        with open(dat, "w") as f:
            for i, (b, t) in enumerate(configs):
                f.write(f"# {b} threads:{t}\n")
                for (kb, kt, n), ms in sorted(medians.items(), key=lambda kv: kv[0][2]):
                    if (kb, kt) == (b, t):
                        f.write(f"{n} {ms}\n")
                f.write("\n\n")  # gnuplot data block separator (index i)
        best = max(configs, key=lambda c: (BACKENDS.index(c[0]) if c[0] in BACKENDS else -1, c[1]))
        top = max((k for k in medians if (k[0], k[1]) == best), key=lambda k: k[2], default=None)
        guide = (f", {medians[top]} * x / {top[2]} with lines dt 2 lc rgb 'gray50' title 'linear (through {best[0]}, {best[1]} thread{'s' if best[1] > 1 else ''} at {top[2]:,})'") if top else ""
        plots = ", ".join(
            f"'{dat}' index {i} using 1:2 with linespoints lw 2 pt 7 ps 0.8 title '{b}, {t} thread{'s' if t > 1 else ''}'"
            for i, (b, t) in enumerate(configs))
        # Tics at 1, 2 and 5 of each decade in range: gnuplot's own, a decade apart, left a range
        # within one decade without a label.
        y_lo, y_hi = min(medians.values()) / 1.5, max(medians.values()) * 3
        y_tics = ", ".join(f"'{m * 10.0 ** k:g}' {m * 10.0 ** k:g}"
                           for k in range(math.floor(math.log10(y_lo)), math.ceil(math.log10(y_hi)) + 1)
                           for m in (1, 2, 5) if y_lo <= m * 10.0 ** k <= y_hi)
        script = "\n".join([
            term,
            f"set output '{out}'",
            f"set title \"{title}\"",
            "set logscale xy",
            "set xlabel 'triangles'",
            "set ylabel 'ms per frame (median)'",
            "set xtics ('1k' 1024, '4k' 4096, '16k' 16384, '64k' 65536, '256k' 262144, '1M' 1048576, "
            "'4M' 4194304)",
            "set xrange [800:5.5e6]",
            f"set yrange [{y_lo}:{y_hi}]",
            f"set ytics ({y_tics})",
            "set grid xtics ytics mytics",
            "set key top left",
            "plot " + plots + guide,
        ]) + "\n"
        os.makedirs(os.path.dirname(os.path.abspath(out)), exist_ok=True)
        r = subprocess.run([gnuplot], input=script, text=True, capture_output=True)
        if r.returncode != 0:
            print("bench_plot: gnuplot failed:\n" + r.stderr)
            return 1
    print(f"bench_plot: wrote {out} ({len(configs)} lines)")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
