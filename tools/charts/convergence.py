#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Convergence curve: error against gold versus seconds since the forest was opened, one line per
streaming strategy. Each strategy streams the same view from its roots with
`bt-render --save-frames`, which writes every frame and the second it was ready; each frame is
compared with the gold image (CPU reference, dense, no LOD, step / 4) by bt-compare (RMSE in
linear RGB). Writes CSV and, with matplotlib, a PNG chart. Run with .venv-charts/bin/python or
any python3 that has matplotlib (scripts/chart-deps.sh)."""
import argparse
import csv
import os
import re
import subprocess
import sys


def rmse(bin_dir, a, b):
    out = subprocess.run([f"{bin_dir}/bt-compare", a, b, "-t", "1"], capture_output=True, text=True).stdout
    m = re.search(r"rmse ([0-9.eE+-]+)", out)
    if not m:
        sys.exit(f"convergence.py: bt-compare gave no rmse for {b}")
    return float(m.group(1))


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("forest")
    ap.add_argument("--bin", default="build/bin")
    ap.add_argument("--out", default="out/bench/convergence")
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--budget", default="", help="pool budget for bt-render (default: its own)")
    ap.add_argument("--tf", default="", help="transfer function JSON")
    ap.add_argument("--strategies", default="level,brick,tree")
    ap.add_argument("--plot-only", action="store_true", help="chart an existing convergence.csv")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    if a.plot_only:
        with open(os.path.join(a.out, "convergence.csv")) as f:
            rows = [{"strategy": r["strategy"], "frame": int(r["frame"]), "seconds": float(r["seconds"]),
                     "resident": int(r["resident"]), "rmse": float(r["rmse"])} for r in csv.DictReader(f)]
        plot(a, rows)
        return
    scene = os.path.join(a.out, "scene.json")
    gold = os.path.join(a.out, "gold.exr")
    base = [f"{a.bin}/bt-render", a.forest, "--size", str(a.size)] + (["--tf", a.tf] if a.tf else [])
    # The view at the default step; gold is the same view at step / 4, dense, no LOD.
    subprocess.run(base + ["-o", os.path.join(a.out, "first.exr"), "--frames", "1", "--save-scene", scene], check=True,
                   stdout=subprocess.DEVNULL)
    subprocess.run([f"{a.bin}/bt-render", a.forest, "-o", gold, "--scene", scene, "--gold"], check=True, stdout=subprocess.DEVNULL)
    rows = []
    for strategy in a.strategies.split(","):
        frames = os.path.join(a.out, strategy)
        cmd = [f"{a.bin}/bt-render", a.forest, "-o", os.path.join(a.out, f"{strategy}.exr"), "--scene", scene,
               "--strategy", strategy, "--save-frames", frames] + (["--budget", a.budget] if a.budget else [])
        subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        with open(os.path.join(frames, "frames.csv")) as f:
            for r in csv.DictReader(f):
                e = rmse(a.bin, gold, os.path.join(frames, r["image"]))
                rows.append({"strategy": strategy, "frame": int(r["frame"]), "seconds": float(r["seconds"]),
                             "resident": int(r["resident"]), "rmse": e})
        last = [r for r in rows if r["strategy"] == strategy][-1]
        print(f"{strategy:6s} {last['frame']:4d} frames, {last['seconds']:7.2f} s, final rmse {last['rmse']:.5f}")
    out_csv = os.path.join(a.out, "convergence.csv")
    with open(out_csv, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    print(f"CSV: {out_csv}")
    plot(a, rows)


def plot(a, rows):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("convergence.py: no matplotlib, chart skipped (scripts/chart-deps.sh)", file=sys.stderr)
        return
    fig, ax = plt.subplots(figsize=(6, 4))
    for strategy in a.strategies.split(","):
        pts = [r for r in rows if r["strategy"] == strategy]
        ax.step([p["seconds"] for p in pts], [p["rmse"] for p in pts], where="post", marker="o", ms=3, label=strategy)
    ax.set_xlabel("seconds since opening")
    ax.set_ylabel("RMSE against gold (linear RGB)")
    ax.set_yscale("log")
    ax.set_title(f"Convergence, {os.path.basename(a.forest.rstrip('/'))}, {a.size}x{a.size}")
    ax.legend()
    fig.tight_layout()
    png = os.path.join(a.out, "convergence.png")
    fig.savefig(png, dpi=120)
    print(f"chart: {png}")


if __name__ == "__main__":
    main()
