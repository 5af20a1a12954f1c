#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Frame time of the bricktree shader (every brick preloaded), the dense shader and the CPU reference on one scene,
alternated within one run (BENCH.md). A shader's frame time is the median of the frames bt-render
renders again after its first (--repeat: the first pays for compiling the shader on lavapipe); the
CPU reference's is bt-render's 'render' figure. Median of --reps runs. Writes CSV and prints the
ratios."""
import argparse
import csv
import os
import re
import statistics
import subprocess
import sys


def render_ms(cmd):
    """The frame time, and the reference's count of samples taken (None for the shaders)."""
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    rep = re.search(r"repeated [0-9]+ frames: median ([0-9.]+) ms", out)
    ms = float(rep.group(1)) if rep else float(re.search(r"render ([0-9.]+) ms", out).group(1))
    samples = re.search(r"; ([0-9]+) samples", out)
    return ms, int(samples.group(1)) if samples else None


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--bin", default="build/bin")
    ap.add_argument("--raw", default="assets/volumes/md_water_density_nachr.raw")
    ap.add_argument("--tf", default="assets/tf/water_density.json", help="transfer function ('': bt-render's default for the volume)")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--csv", default="out/bench/render.csv")
    ap.add_argument("--out", default="out/bench")
    ap.add_argument("--sizes", default="512x512,1024x768", help="image sizes, WxH comma-separated")
    ap.add_argument("--repeat", type=int, default=5, help="frames rendered again after the first per shader run (their median counts)")
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    stem = os.path.splitext(os.path.basename(a.raw))[0]
    forest = os.path.join(a.out, "render-bench.btf" if stem == "md_water_density_nachr" else f"render-bench-{stem}.btf")
    subprocess.run([f"{a.bin}/bt-build", a.raw, "-o", forest, "--force", "-q"], check=True)
    rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip() or "unknown"
    machine = f"{os.uname().nodename} {os.cpu_count()} cores"
    rows = []
    for w, h in [tuple(int(v) for v in sz.split("x")) for sz in a.sizes.split(",")]:
        scene = os.path.join(a.out, f"render-bench-{w}x{h}.json" if stem == "md_water_density_nachr" else f"render-bench-{stem}-{w}x{h}.json")
        tf = ["--tf", a.tf] if a.tf else []
        subprocess.run([f"{a.bin}/bt-render", forest, "-o", os.path.join(a.out, "rb.exr"), "--size", str(w),
                        "--height", str(h), "--save-scene", scene, "--cpu"] + tf, check=True, capture_output=True)
        configs = {
            "bricktree shader": [f"{a.bin}/bt-render", forest, "-o", os.path.join(a.out, "rb.exr"), "--scene", scene, "--preload",
                                 "--repeat", str(a.repeat)],
            "dense shader": [f"{a.bin}/bt-render", a.raw, "-o", os.path.join(a.out, "rb.exr"), "--scene", scene, "--repeat", str(a.repeat)],
            "cpu reference (bricktree)": [f"{a.bin}/bt-render", forest, "-o", os.path.join(a.out, "rb.exr"), "--scene", scene, "--cpu"],
            "cpu reference (dense)": [f"{a.bin}/bt-render", a.raw, "-o", os.path.join(a.out, "rb.exr"), "--scene", scene, "--cpu"],
        }
        times = {k: [] for k in configs}
        samples = {}
        for r in range(a.reps):
            for name, cmd in configs.items():
                ms, n = render_ms(cmd)
                if n is not None:
                    samples[name] = n
                times[name].append(ms)
                rows.append({"git_rev": rev, "machine": machine, "volume": a.raw, "tf": a.tf or "default", "size": f"{w}x{h}",
                             "renderer": name, "rep": r, "repeat": a.repeat if "shader" in name else 0, "render_ms": ms})
        med = {k: statistics.median(v) for k, v in times.items()}
        # Every renderer takes the same samples (SEMANTICS.md): the reference counts them.
        n = samples.get("cpu reference (bricktree)")
        for k, v in med.items():
            rate = f"  {n / (v / 1000) / 1e6:7.1f} M samples/s" if n else ""
            print(f"{w}x{h}  {k:28s} {v:9.1f} ms{rate}")
        print(f"{w}x{h}  bricktree shader fps / dense shader fps: {med['dense shader'] / med['bricktree shader']:.2f} (target >= 0.8); "
              f"bricktree shader fps / cpu reference fps: {med['cpu reference (bricktree)'] / med['bricktree shader']:.2f}"
              + (f"; {n} samples taken (cpu reference)" if n else ""))
    with open(a.csv, "w", newline="") as f:
        wr = csv.DictWriter(f, fieldnames=["git_rev", "machine", "volume", "tf", "size", "renderer", "rep", "repeat", "render_ms"])
        wr.writeheader()
        wr.writerows(rows)
    print(f"CSV: {a.csv}")


if __name__ == "__main__":
    sys.exit(main())
