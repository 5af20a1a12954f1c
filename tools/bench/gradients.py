#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""The gradient choices (docs/SEMANTICS.md "Options that trade accuracy for speed") on a matrix
of scenes: the real volumes of ../shared/data where present and a sparse and a dense synthetic
volume (EDGE^3 float32), fully resident, DVR, at WIDTHxHEIGHT. Per volume and renderer (the
bricktree shader on its forest, the dense shader on the raw volume) the frame time of each
gradient - central (the default), forward, analytic - and unshaded, as medians of --reps
alternated rounds of `bt-render --repeat`, with each one's ratio to central differences in the
same rounds; and each image's PSNR against the gold (the CPU reference on the dense volume, step
/ 4, central differences; bt-compare). Prints every row, the worst ratio per kind, and the CPU
model; writes CSV."""
import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import benchlib  # noqa: E402
from fast_path import median_ms  # noqa: E402
from integrity_cost import cpu_model  # noqa: E402

KINDS = {"unshaded": ["--no-shading"], "central": [], "forward": ["--gradient", "forward"], "analytic": ["--gradient", "analytic"]}


def psnr(bin_dir, gold, img):
    out = subprocess.run([f"{bin_dir}/bt-compare", gold, img], capture_output=True, text=True).stdout
    m = re.search(r"psnr ([0-9.inf]+) dB", out)
    return float(m.group(1)) if m else float("nan")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    benchlib.add_matrix_args(ap)
    ap.add_argument("--no-gold", action="store_true", help="times only")
    ap.add_argument("--csv", default="out/bench/gradients.csv")
    a = ap.parse_args()
    model = cpu_model()
    rev = benchlib.git_rev()
    rows = []
    worst = {}
    with tempfile.TemporaryDirectory() as tmp:
        raws = benchlib.matrix_raws(a.bin, a.data, tmp, [a.edge], a.only)
        size = ["--size", str(a.width), "--height", str(a.height)]
        print(f"CPU: {model}; {a.width}x{a.height}, step 0.5, fully resident, DVR; medians of {a.reps} alternated rounds")
        print(f"{'volume':<30} {'renderer':<9} {'gradient':<9} {'ms':>8} {'/central':>9} {'PSNR dB':>8}")
        for name, raw in raws.items():
            forest = os.path.join(tmp, name + ".btf")
            subprocess.run([f"{a.bin}/bt-build", raw, "-o", forest, "-q", "--no-fsync"], check=True)
            gold = os.path.join(tmp, "gold.png")
            if not a.no_gold:
                subprocess.run([f"{a.bin}/bt-render", forest, "-o", gold, "--gold", "--cpu"] + size, check=True, capture_output=True)
            for renderer, inp in (("bricktree", [forest, "--preload"]), ("dense", [raw])):
                times = {k: [] for k in KINDS}
                for _ in range(a.reps):
                    for k, extra in KINDS.items():
                        out = os.path.join(tmp, f"{k}.png")
                        times[k].append(median_ms([f"{a.bin}/bt-render"] + inp + ["-o", out, "--repeat", str(a.repeat)] + size + extra))
                for k in KINDS:
                    ms = statistics.median(times[k])
                    ratio = statistics.median([t / c for t, c in zip(times[k], times["central"])])
                    q = float("nan") if a.no_gold else psnr(a.bin, gold, os.path.join(tmp, f"{k}.png"))
                    rows.append({"rev": rev, "cpu": model, "volume": name, "renderer": renderer, "gradient": k,
                                 "width": a.width, "height": a.height, "ms": f"{ms:.1f}", "ratio_to_central": f"{ratio:.3f}",
                                 "psnr_vs_gold": f"{q:.2f}"})
                    print(f"{name:<30} {renderer:<9} {k:<9} {ms:8.1f} {ratio:9.3f} {q:8.2f}")
                    if k != "central":
                        key = (renderer, k)
                        if key not in worst or ratio > worst[key][0]:
                            worst[key] = (ratio, name)
    for (renderer, k), (ratio, name) in sorted(worst.items()):
        print(f"worst {renderer} {k}: {ratio:.3f}x central on {name}")
    benchlib.write_csv(a.csv, rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
