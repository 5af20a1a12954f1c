#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Speed against accuracy (issue 6): every knob as points of time against error, one chart per
dataset, the Pareto front marked and the default settings highlighted.

Knobs, one at a time from the defaults (N 4, lossless, LOD off, step 0.5, every brick loaded):
collapse threshold (fractions of the value range), lod_pixels, step, brick size N, the gradient
(forward differences and the analytic gradient, at step 0.5 and 1.0), the adaptive step's
tolerance (at step 0.5 and 1.0), and seconds of
progressive streaming from the roots (`--time-budget`); lod_pixels and streaming with the level
step (the default, docs/SEMANTICS.md) and with `--fixed-step`. Time is bt-render's own render time of a
preloaded frame (Vulkan, this machine's device), or for streaming the seconds granted. Error is
against gold (the CPU reference on the dense volume, lossless, no LOD, step / 4): RMSE and PSNR
in linear RGB and mean FLIP, from tools/charts/image_error.py. Run with the chart tooling's
Python (.venv-charts/bin/python: numpy, matplotlib, flip-evaluator). Writes CSV and a PNG chart."""
import argparse
import json
import os
import re
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import benchlib  # noqa: E402
from integrity_cost import cpu_model  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))


def render_ms(cmd):
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return float(re.search(r"render ([0-9.]+) ms", out).group(1))


def error(gold, img):
    out = subprocess.run([sys.executable, os.path.join(HERE, "../charts/image_error.py"), gold, img], check=True,
                         capture_output=True, text=True).stdout.strip().splitlines()[-1]
    rmse, psnr, flip = (float(v) for v in out.split(","))
    return rmse, psnr, flip


def pareto(points):
    """Indices of the points no other point beats in both time and PSNR."""
    best = []
    for i, (t, q) in enumerate(points):
        if not any((t2 <= t and q2 >= q) and (t2 < t or q2 > q) for j, (t2, q2) in enumerate(points) if j != i):
            best.append(i)
    return sorted(best, key=lambda i: points[i][0])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default="build/bin")
    ap.add_argument("--raw", default="assets/volumes/md_water_density_nachr.raw")
    ap.add_argument("--tf", default="", help="transfer function (default: the data's default)")
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--quick", action="store_true", help="fewer points (CI smoke test)")
    ap.add_argument("--reps", type=int, default=3, help="renders per point; the fastest counts (BENCH.md: noisy machine)")
    ap.add_argument("--csv", default="out/bench/speed_accuracy.csv")
    ap.add_argument("--chart", default="", help="PNG chart (default: beside the CSV)")
    a = ap.parse_args()
    name = os.path.splitext(os.path.basename(a.raw))[0]
    chart = a.chart or os.path.splitext(a.csv)[0] + ".png"
    rev = benchlib.git_rev()
    thresholds = [0.0, 0.03, 0.3] if a.quick else [0.0, 0.01, 0.03, 0.1, 0.3]
    lods = [0.0, 4.0] if a.quick else [0.0, 1.0, 2.0, 4.0, 8.0]
    steps = [0.5, 2.0] if a.quick else [0.25, 0.5, 1.0, 2.0]
    sizes = [4, 16] if a.quick else [4, 8, 16]
    budgets = [0.5] if a.quick else [0.5, 1.0, 2.0, 4.0]
    tolerances = [0.1] if a.quick else [0.03, 0.1, 0.3]
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        def forest(n, t_frac):
            path = os.path.join(tmp, f"f_{n}_{t_frac}.btf")
            if not os.path.exists(path):
                cmd = [f"{a.bin}/bt-build", a.raw, "-o", path, "-q", "--no-fsync", "-N", str(n)]
                if t_frac > 0:
                    meta = json.load(open(os.path.join(forest(4, 0.0), "forest.json")))
                    lo, hi = meta["value_range"]
                    cmd += ["-t", str(t_frac * (hi - lo))]
                subprocess.run(cmd, check=True)
            return path

        base = os.path.join(tmp, "scene.json")
        cmd = [f"{a.bin}/bt-render", forest(4, 0.0), "-o", os.path.join(tmp, "s.png"), "--size", str(a.size), "--frames", "1",
               "--save-scene", base]
        if a.tf:
            cmd += ["--tf", a.tf]
        subprocess.run(cmd, check=True, capture_output=True)
        gold = os.path.join(tmp, "gold.png")
        subprocess.run([f"{a.bin}/bt-render", forest(4, 0.0), "-o", gold, "--scene", base, "--gold", "--cpu"], check=True,
                       capture_output=True)

        def point(knob, value, path, extra, default=False, seconds=None):
            img = os.path.join(tmp, f"{knob}_{value}.png")
            cmd = [f"{a.bin}/bt-render", path, "-o", img, "--scene", base] + extra
            ms = min(render_ms(cmd) for _ in range(max(1, a.reps)))
            rmse, psnr, flip = error(gold, img)
            t = seconds if seconds is not None else ms / 1000.0
            rows.append({"rev": rev, "dataset": name, "size": a.size, "knob": knob, "value": value, "seconds": f"{t:.4f}",
                         "rmse": f"{rmse:.6g}", "psnr": f"{psnr:.3f}", "flip": f"{flip:.5f}", "default": int(default)})
            print(f"{knob:<14} {value:>8} {t:9.3f} s  PSNR {psnr:6.2f} dB  FLIP {flip:.4f}" + ("  (default)" if default else ""))

        # A first render compiles the pipelines (or reads them from the cache): not part of a point.
        subprocess.run([f"{a.bin}/bt-render", forest(4, 0.0), "-o", os.path.join(tmp, "w.png"), "--scene", base, "--preload"],
                       check=True, capture_output=True)
        point("default", "-", forest(4, 0.0), ["--preload"], default=True)
        for t in thresholds[1:]:
            point("threshold", t, forest(4, t), ["--preload"])
        for lod in lods[1:]:
            point("lod_pixels", lod, forest(4, 0.0), ["--preload", "--lod-pixels", str(lod)])
            point("lod, fixed step", lod, forest(4, 0.0), ["--preload", "--lod-pixels", str(lod), "--fixed-step"])
        for st in steps:
            if st != 0.5:
                point("step", st, forest(4, 0.0), ["--preload", "--step", str(st)])
        for g in ["forward", "analytic"]:
            point("gradient", g, forest(4, 0.0), ["--preload", "--gradient", g])
            point("gradient, step 1", g, forest(4, 0.0), ["--preload", "--gradient", g, "--step", "1.0"])
        for t in tolerances:
            point("adaptive", t, forest(4, 0.0), ["--preload", "--adaptive", str(t)])
            point("adaptive, step 1", t, forest(4, 0.0), ["--preload", "--adaptive", str(t), "--step", "1.0"])
        for n in sizes:
            if n != 4:
                point("brick size", n, forest(n, 0.0), ["--preload"])
        for b in budgets:
            point("streaming s", b, forest(4, 0.0), ["--time-budget", str(b)], seconds=b)
            point("streaming, fixed step", b, forest(4, 0.0), ["--time-budget", str(b), "--fixed-step"], seconds=b)
    benchlib.write_csv(a.csv, rows)
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("speed_accuracy.py: matplotlib missing: no chart (scripts/chart-deps.sh installs it)")
        return 0
    fig, ax = plt.subplots(figsize=(7, 4.5))
    markers = {"gradient": "P", "gradient, step 1": "X", "adaptive": "*", "adaptive, step 1": "h", "threshold": "s", "lod_pixels": "^", "lod, fixed step": ">", "step": "o", "brick size": "D", "streaming s": "v",
               "streaming, fixed step": "<"}
    pts = [(float(r["seconds"]), float(r["psnr"])) for r in rows]
    for knob, m in markers.items():
        sel = [r for r in rows if r["knob"] == knob]
        if sel:
            ax.scatter([float(r["seconds"]) for r in sel], [float(r["psnr"]) for r in sel], marker=m, label=knob)
            for r in sel:
                ax.annotate(str(r["value"]), (float(r["seconds"]), float(r["psnr"])), fontsize=7, xytext=(3, 3),
                            textcoords="offset points")
    d = [r for r in rows if r["default"]][0]
    ax.scatter([float(d["seconds"])], [float(d["psnr"])], s=30, color="red")
    ax.scatter([float(d["seconds"])], [float(d["psnr"])], s=140, facecolors="none", edgecolors="red", linewidths=2,
               label="default settings")
    front = pareto(pts)
    ax.plot([pts[i][0] for i in front], [pts[i][1] for i in front], "k--", linewidth=1, label="Pareto front")
    ax.set_xscale("log")
    ax.set_xlabel("seconds (render time of a preloaded frame; streaming: seconds granted)")
    ax.set_ylabel("PSNR against gold (dB)")
    ax.set_title(f"{name}, {a.size}x{a.size}, rev {rev}\n{cpu_model()}", fontsize=9)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(chart + ".partial.png", dpi=110)
    os.replace(chart + ".partial.png", chart)
    print(f"chart: {chart}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
