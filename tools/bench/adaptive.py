#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""The adaptive step (docs/SEMANTICS.md "Options that trade accuracy for speed") against the
fixed step on a matrix of scenes: the real volumes of ../shared/data where present and a sparse
and a dense synthetic volume (EDGE^3 float32), each forest fully resident, DVR, at
WIDTHxHEIGHT, unshaded and shaded. Per scene the bricktree shader's frame time at the fixed step
0.5 (the baseline), at each --tolerances value, and at the fixed steps 1 and 2 (the uniform
alternative at a like cost), as medians of --reps alternated rounds of `bt-render --repeat`,
each with its ratio to the baseline in the same rounds, and each image's PSNR against the gold
(the CPU reference on the dense volume, step / 4; bt-compare). Prints every row, for each
tolerance the worst ratio, and the CPU model; writes CSV."""
import argparse
import os
import statistics
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import benchlib  # noqa: E402
from fast_path import median_ms  # noqa: E402
from gradients import psnr  # noqa: E402
from integrity_cost import cpu_model  # noqa: E402


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    benchlib.add_matrix_args(ap)
    ap.add_argument("--tolerances", default="0.01,0.03,0.1,0.3")
    ap.add_argument("--no-gold", action="store_true", help="times only")
    ap.add_argument("--csv", default="out/bench/adaptive.csv")
    a = ap.parse_args()
    model = cpu_model()
    rev = benchlib.git_rev()
    configs = {"step 0.5": []}
    for t in a.tolerances.split(","):
        configs[f"adaptive {t}"] = ["--adaptive", t]
    configs["step 1"] = ["--step", "1"]
    configs["step 2"] = ["--step", "2"]
    rows, worst = [], {}
    with tempfile.TemporaryDirectory() as tmp:
        raws = benchlib.matrix_raws(a.bin, a.data, tmp, [a.edge], a.only)
        size = ["--size", str(a.width), "--height", str(a.height)]
        print(f"CPU: {model}; {a.width}x{a.height}, bricktree shader, fully resident, DVR; medians of {a.reps} alternated rounds")
        print(f"{'volume':<30} {'shading':<9} {'sampling':<15} {'ms':>8} {'/step 0.5':>10} {'PSNR dB':>8}")
        for name, raw in raws.items():
            forest = os.path.join(tmp, name + ".btf")
            subprocess.run([f"{a.bin}/bt-build", raw, "-o", forest, "-q", "--no-fsync"], check=True)
            for shading, sh in (("unshaded", ["--no-shading"]), ("shaded", [])):
                gold = os.path.join(tmp, "gold.png")
                if not a.no_gold:
                    subprocess.run([f"{a.bin}/bt-render", forest, "-o", gold, "--gold", "--cpu"] + size + sh, check=True,
                                   capture_output=True)
                times = {k: [] for k in configs}
                for _ in range(a.reps):
                    for k, extra in configs.items():
                        out = os.path.join(tmp, f"{k.replace(' ', '_')}.png")
                        cmd = [f"{a.bin}/bt-render", forest, "--preload", "-o", out, "--repeat", str(a.repeat)] + size + sh + extra
                        times[k].append(median_ms(cmd))
                for k in configs:
                    ms = statistics.median(times[k])
                    ratio = statistics.median([t / b for t, b in zip(times[k], times["step 0.5"])])
                    img = os.path.join(tmp, f"{k.replace(' ', '_')}.png")
                    q = float("nan") if a.no_gold else psnr(a.bin, gold, img)
                    rows.append({"rev": rev, "cpu": model, "volume": name, "shading": shading, "sampling": k, "width": a.width,
                                 "height": a.height, "ms": f"{ms:.1f}", "ratio_to_fixed": f"{ratio:.3f}", "psnr_vs_gold": f"{q:.2f}"})
                    print(f"{name:<30} {shading:<9} {k:<15} {ms:8.1f} {ratio:10.3f} {q:8.2f}")
                    if k != "step 0.5" and (k not in worst or ratio > worst[k][0]):
                        worst[k] = (ratio, f"{name} {shading}")
    for k, (ratio, where) in worst.items():
        print(f"worst {k}: {ratio:.3f}x the fixed step 0.5 on {where}")
    benchlib.write_csv(a.csv, rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
