#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""The paper's Figure 7 and beyond (issue 6): the collapse threshold against build time, tree size
over raw size, frame rate, the largest per-voxel error and the image error against gold.

For each threshold (a fraction of the data's value range) the forest is built from a raw volume
with its JSON sidecar (bt-build -t), reconstructed at full resolution (bt-extract) and compared
voxel by voxel with the input (the bound every voxel must keep: |error| <= threshold), rendered
with every brick loaded (bt-render --preload, the fastest of --reps) and compared with gold (the
CPU reference on the dense volume, lossless, no LOD, step / 4) by RMSE, PSNR and mean FLIP
(tools/charts/image_error.py). Build time is the fastest of --reps wall-clock runs of bt-build.
Run with the chart tooling's Python (.venv-charts/bin/python: numpy, matplotlib, flip-evaluator).
Writes CSV and a PNG chart; exits 1 if any voxel breaks its bound."""
import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import time

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import benchlib  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
DTYPES = {"uint8": np.uint8, "uint16": np.uint16, "int16": np.int16, "float32": np.float32, "float64": np.float64}
# PSNR below which we call the image's error visible (a common bound for "visually lossless");
# the chart marks the first threshold past it, where the paper saw artifacts start.
VISIBLE_PSNR = 40.0


def volume(raw_path, sidecar):
    meta = json.load(open(sidecar))
    x, y, z = meta["dims"]
    return np.fromfile(raw_path, dtype=DTYPES[meta["dtype"]]).astype(np.float64).reshape(z, y, x)


def render_ms(cmd):
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return float(re.search(r"render ([0-9.]+) ms", out).group(1))


def forest_bytes(path):
    return sum(os.path.getsize(os.path.join(path, f)) for f in os.listdir(path))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default="build/bin")
    ap.add_argument("--raw", default="assets/volumes/md_water_density_nachr.raw", help="raw volume with NAME.json beside it")
    ap.add_argument("--tf", default="", help="transfer function (default: the data's default)")
    ap.add_argument("-N", type=int, default=4, help="brick size")
    ap.add_argument("--size", type=int, default=256, help="image width and height")
    ap.add_argument("--thresholds", default="0,0.001,0.003,0.01,0.03,0.1,0.2,0.3", help="fractions of the value range")
    ap.add_argument("--reps", type=int, default=3, help="builds and renders per point; the fastest counts (BENCH.md)")
    ap.add_argument("--csv", default="out/bench/collapse.csv")
    ap.add_argument("--chart", default="", help="PNG chart (default: beside the CSV)")
    a = ap.parse_args()
    sidecar = os.path.splitext(a.raw)[0] + ".json"
    if not os.path.exists(sidecar):
        sys.exit(f"collapse_sweep.py: {a.raw}: no sidecar {sidecar}")
    name = os.path.splitext(os.path.basename(a.raw))[0]
    chart = a.chart or os.path.splitext(a.csv)[0] + ".png"
    fracs = [float(v) for v in a.thresholds.split(",")]
    if not fracs or fracs[0] != 0.0:
        fracs = [0.0] + fracs
    rev = benchlib.git_rev()
    data = volume(a.raw, sidecar)
    lo, hi = float(np.nanmin(data)), float(np.nanmax(data))
    raw_bytes = os.path.getsize(a.raw)
    rows, broken = [], 0
    with tempfile.TemporaryDirectory() as tmp:
        def build(frac):
            path = os.path.join(tmp, f"f_{frac}.btf")
            cmd = [f"{a.bin}/bt-build", a.raw, "-o", path, "-q", "--force", "--no-fsync", "-N", str(a.N)]
            if frac > 0:
                cmd += ["-t", repr(frac * (hi - lo))]
            best = float("inf")
            for _ in range(max(1, a.reps)):
                t0 = time.perf_counter()
                subprocess.run(cmd, check=True)
                best = min(best, time.perf_counter() - t0)
            return path, best

        lossless, _ = build(0.0)
        scene = os.path.join(tmp, "scene.json")
        cmd = [f"{a.bin}/bt-render", lossless, "-o", os.path.join(tmp, "s.png"), "--size", str(a.size), "--frames", "1",
               "--save-scene", scene]
        if a.tf:
            cmd += ["--tf", a.tf]
        subprocess.run(cmd, check=True, capture_output=True)
        gold = os.path.join(tmp, "gold.png")
        subprocess.run([f"{a.bin}/bt-render", lossless, "-o", gold, "--scene", scene, "--gold", "--cpu"], check=True, capture_output=True)
        # A first render compiles the pipelines (or reads them from the cache): not part of a point.
        subprocess.run([f"{a.bin}/bt-render", lossless, "-o", os.path.join(tmp, "w.png"), "--scene", scene, "--preload"], check=True,
                       capture_output=True)
        for frac in fracs:
            path, build_s = build(frac)
            out_raw = os.path.join(tmp, "x.raw")
            subprocess.run([f"{a.bin}/bt-extract", path, "-o", out_raw, "--force"], check=True, capture_output=True)
            err = float(np.nanmax(np.abs(volume(out_raw, os.path.splitext(out_raw)[0] + ".json") - data)))
            bound = frac * (hi - lo)
            ok = err <= bound * (1 + 1e-6) + 1e-6 * max(1.0, abs(hi), abs(lo))  # float32 storage rounds a mean
            broken += 0 if ok else 1
            img = os.path.join(tmp, f"t_{frac}.png")
            ms = min(render_ms([f"{a.bin}/bt-render", path, "-o", img, "--scene", scene, "--preload"]) for _ in range(max(1, a.reps)))
            e = subprocess.run([sys.executable, os.path.join(HERE, "../charts/image_error.py"), gold, img], check=True, capture_output=True,
                               text=True).stdout.strip().splitlines()[-1]
            rmse, psnr, flip = (float(v) for v in e.split(","))
            size = forest_bytes(path)
            rows.append({"rev": rev, "dataset": name, "N": a.N, "size": a.size, "threshold_frac": frac, "threshold": f"{bound:.6g}",
                         "build_s": f"{build_s:.4f}", "tree_bytes": size, "tree_over_raw": f"{size / raw_bytes:.4f}",
                         "frame_ms": f"{ms:.1f}", "fps": f"{1000.0 / ms:.3f}", "max_voxel_error": f"{err:.6g}", "bound_holds": int(ok),
                         "rmse": f"{rmse:.6g}", "psnr": f"{psnr:.3f}", "flip": f"{flip:.5f}"})
            print(f"t {frac:<6} build {build_s:6.3f} s  tree/raw {size / raw_bytes:6.3f}  frame {ms:7.1f} ms  "
                  f"max voxel error {err:.4g} (bound {bound:.4g}{'' if ok else ' BROKEN'})  PSNR {psnr:6.2f} dB  FLIP {flip:.4f}")
    benchlib.write_csv(a.csv, rows)
    if broken:
        print(f"collapse_sweep.py: {broken} thresholds broke the per-voxel error bound")
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("collapse_sweep.py: matplotlib missing: no chart (scripts/chart-deps.sh installs it)")
        return 1 if broken else 0
    xs = [max(float(r["threshold_frac"]), 1e-4) for r in rows]  # lossless drawn at 1e-4 on the log axis
    fig, ax = plt.subplots(2, 2, figsize=(9, 6.5), sharex=True)
    panels = [(ax[0][0], "build_s", "build time (s)"), (ax[0][1], "tree_over_raw", "tree size / raw size"),
              (ax[1][0], "fps", "frames per second (every brick loaded)")]
    for axis, key, label in panels:
        axis.plot(xs, [float(r[key]) for r in rows], "o-")
        axis.set_ylabel(label)
        axis.grid(True, which="both", alpha=0.3)
    e = ax[1][1]
    e.plot(xs, [float(r["psnr"]) for r in rows], "o-", label="PSNR vs gold")
    e.axhline(VISIBLE_PSNR, color="grey", linestyle=":", linewidth=1)
    e.set_ylabel("PSNR against gold (dB)")
    e.grid(True, which="both", alpha=0.3)
    f = e.twinx()
    f.plot(xs, [float(r["flip"]) for r in rows], "s--", color="tab:red", label="mean FLIP")
    f.set_ylabel("mean FLIP", color="tab:red")
    visible = [x for x, r in zip(xs, rows) if float(r["psnr"]) < VISIBLE_PSNR]
    if visible:
        e.axvline(visible[0], color="tab:orange", linewidth=1)
        e.annotate(f"PSNR < {VISIBLE_PSNR:.0f} dB from {visible[0]:g}", (visible[0], VISIBLE_PSNR), fontsize=7, xytext=(4, 4),
                   textcoords="offset points")
    for axis in ax[1]:
        axis.set_xscale("log")
        axis.set_xlabel("threshold / value range (0 drawn at 1e-4)")
    fig.suptitle(f"Figure 7: collapse threshold, {name}, N {a.N}, {a.size}x{a.size}, rev {rev}")
    fig.tight_layout()
    fig.savefig(chart + ".partial.png", dpi=110)
    os.replace(chart + ".partial.png", chart)
    print(f"chart: {chart}")
    return 1 if broken else 0


if __name__ == "__main__":
    sys.exit(main())
