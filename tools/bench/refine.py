#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""How a streamed image refines, with and without the level step (SEMANTICS.md "Options that
trade accuracy for speed"), on the benchmark matrix (BENCH.md): per volume, bt-render streams
the default view from the roots to convergence with --save-frames, once at the fixed step and
once with --level-step, alternated over --reps rounds. Every frame is compared with the gold
(`bt-render --gold`: dense, step / 4) by bt-compare, so each run gives PSNR against seconds since
process start. Per row (median over the rounds): the first frame's time and PSNR, the time to
reach a PSNR within 1 dB of the converged frame's, the time to convergence, and the PSNR over
the first --window seconds (the mean of the curve, frame by frame held until the next). Both
configurations converge to the same image (the level step changes stand-in samples only), so
their last frames must be equal: the script checks it. Prints every row and the worst, writes
CSV and, with matplotlib, one chart per volume."""
import argparse
import csv
import math
import os
import re
import statistics
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import benchlib  # noqa: E402
from integrity_cost import cpu_model  # noqa: E402

CONFIGS = {"fixed step": ["--fixed-step"], "level step": ["--level-step"]}


def psnr(bin_dir, gold, image):
    out = subprocess.run([f"{bin_dir}/bt-compare", gold, image, "-t", "1"], capture_output=True, text=True).stdout
    m = re.search(r"rmse ([0-9.eE+-]+)", out)
    if not m:
        sys.exit(f"refine.py: bt-compare gave no rmse for {image}")
    e = float(m.group(1))
    return 99.0 if e == 0 else -20 * math.log10(e)


def stream(a, forest, scene, args, frames_dir):
    cmd = [f"{a.bin}/bt-render", forest, "-o", frames_dir + ".png", "--scene", scene, "--save-frames", frames_dir] + args
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    total = time.perf_counter() - t0
    with open(os.path.join(frames_dir, "frames.csv")) as f:
        frames = [(float(r["seconds"]), os.path.join(frames_dir, r["image"])) for r in csv.DictReader(f)]
    return frames, total


def curve_metrics(curve, window):
    """curve: [(seconds, psnr)] in frame order. The first frame, the time to within 1 dB of the
    last frame's PSNR, the last frame's time, and the mean PSNR over [first frame, window] with
    each frame held until the next (the converged one to the window's end)."""
    final = curve[-1][1]
    near = next(t for t, p in curve if p >= final - 1.0)
    area, t_prev, p_prev = 0.0, curve[0][0], curve[0][1]
    for t, p in curve[1:] + [(max(window, curve[-1][0]), curve[-1][1])]:
        t = min(t, window)
        if t > t_prev:
            area += (t - t_prev) * p_prev
            t_prev = t
        p_prev = p
    span = window - curve[0][0]
    return {"first_s": curve[0][0], "first_db": curve[0][1], "within_1db_s": near, "converged_s": curve[-1][0],
            "final_db": final, "mean_db": area / span if span > 0 else curve[0][1]}


def plot(out_dir, name, curves, size):
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("refine.py: no matplotlib, charts skipped (scripts/chart-deps.sh)", file=sys.stderr)
        return
    fig, ax = plt.subplots(figsize=(6, 4))
    for label, curve in curves.items():
        ax.step([t for t, _ in curve], [p for _, p in curve], where="post", marker="o", ms=3, label=label)
    ax.set_xlabel("seconds since process start")
    ax.set_ylabel("PSNR against the gold (dB, linear RGB)")
    ax.set_title(f"Streaming refinement, {name}, {size}x{size} ({cpu_model()})", fontsize=9)
    ax.legend()
    fig.tight_layout()
    png = os.path.join(out_dir, f"refine_{name}.png")
    fig.savefig(png, dpi=110)
    plt.close(fig)
    print(f"chart: {png}")


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    benchlib.add_matrix_args(ap)
    ap.set_defaults(reps=2, width=512, height=512)
    ap.add_argument("--window", type=float, default=0.0, help="seconds the mean PSNR covers (default: the slower convergence)")
    ap.add_argument("--charts", default="out/bench/refine", help="folder for the charts")
    ap.add_argument("--csv", default="out/bench/refine.csv")
    a = ap.parse_args()
    model, rev = cpu_model(), benchlib.git_rev()
    rows, rows_curve, summary = [], [], []
    os.makedirs(a.charts, exist_ok=True)
    with tempfile.TemporaryDirectory() as tmp:
        raws = benchlib.matrix_raws(a.bin, a.data, tmp, [a.edge], a.only)
        for name, raw in raws.items():
            forest = os.path.join(tmp, name + ".btf")
            subprocess.run([f"{a.bin}/bt-build", raw, "-o", forest, "-q", "--no-fsync"], check=True)
            scene, gold = os.path.join(tmp, name + "_scene.json"), os.path.join(tmp, name + "_gold.exr")
            subprocess.run([f"{a.bin}/bt-render", forest, "-o", os.path.join(tmp, "first.png"), "--frames", "1", "--size",
                            str(a.width), "--height", str(a.height), "--save-scene", scene], check=True, stdout=subprocess.DEVNULL)
            subprocess.run([f"{a.bin}/bt-render", forest, "-o", gold, "--scene", scene, "--gold"], check=True,
                           stdout=subprocess.DEVNULL)
            runs = {c: [] for c in CONFIGS}
            for r in range(a.reps):
                for c, args in CONFIGS.items():
                    frames, total = stream(a, forest, scene, args, os.path.join(tmp, f"{name}_{r}_{c.replace(' ', '_')}"))
                    curve = [(t, psnr(a.bin, gold, img)) for t, img in frames]
                    runs[c].append((curve, total, frames[-1][1]))
            for r in range(a.reps):  # the same converged image, whatever the step's rule for stand-ins
                last = [runs[c][r][2] for c in CONFIGS]
                same = subprocess.run([f"{a.bin}/bt-compare", last[0], last[1], "-t", "0"], capture_output=True)
                if same.returncode != 0:
                    sys.exit(f"refine.py: {name}: the converged frames differ between {' and '.join(CONFIGS)}")
            window = a.window or max(cu[-1][0] for c in CONFIGS for cu, _, _ in runs[c])
            med = {}
            for c in CONFIGS:
                ms = [curve_metrics(cu, window) for cu, _, _ in runs[c]]
                med[c] = {k: statistics.median(m[k] for m in ms) for k in ms[0]}
                med[c]["process_s"] = statistics.median(t for _, t, _ in runs[c])
                med[c]["frames"] = statistics.median(len(cu) for cu, _, _ in runs[c])
                row = {"rev": rev, "cpu": model, "volume": name, "config": c, "size": f"{a.width}x{a.height}",
                       "reps": a.reps, "window_s": round(window, 3)}
                row.update({k: round(v, 3) for k, v in med[c].items()})
                rows.append(row)
                for ri, (cu, _, _) in enumerate(runs[c]):
                    for fi, (t, p) in enumerate(cu):
                        rows_curve.append({"volume": name, "config": c, "rep": ri, "frame": fi, "seconds": round(t, 4),
                                           "psnr_db": round(p, 3)})
            f, l = med["fixed step"], med["level step"]
            summary.append((name, f, l))
            print(f"{name:30s} first frame {f['first_s']:6.2f} -> {l['first_s']:6.2f} s ({f['first_db']:5.1f} -> "
                  f"{l['first_db']:5.1f} dB)  within 1 dB {f['within_1db_s']:6.2f} -> {l['within_1db_s']:6.2f} s  "
                  f"converged {f['converged_s']:6.2f} -> {l['converged_s']:6.2f} s  mean over {window:5.1f} s "
                  f"{f['mean_db']:5.1f} -> {l['mean_db']:5.1f} dB", flush=True)
            plot(a.charts, name, {c: runs[c][0][0] for c in CONFIGS}, a.width)
    worst = max(summary, key=lambda s: s[2]["within_1db_s"] / s[1]["within_1db_s"])
    print(f"CPU: {model}; {a.width}x{a.height}, fixed step -> level step, medians of {a.reps} alternated rounds, rev {rev}")
    print(f"worst row by time to within 1 dB of the converged image: {worst[0]}, level step / fixed step "
          f"{worst[2]['within_1db_s'] / worst[1]['within_1db_s']:.2f}")
    benchlib.write_csv(a.csv, rows)
    benchlib.write_csv(os.path.splitext(a.csv)[0] + "_frames.csv", rows_curve)


if __name__ == "__main__":
    main()
