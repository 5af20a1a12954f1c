#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""The bricktree shader against the dense shader on a matrix of scenes (docs/RESULTS.md "One fast
path"): the real volumes of ../shared/data where present, a sparse and a dense synthetic volume
(EDGE^3 float32), with --big a 1024^3 float32 one; each unshaded and shaded, fully resident; plus
streaming frames (the frames of a streamed render before it converges, pools partly resident)
and LOD frames (--lod-pixels 1, resident); streaming and LOD frames also with --fixed-step
(the level step is the default since session 27; pass --states to choose). Per row the frame time of the bricktree shader over
the dense shader's on the same raw volume and scene: medians of --reps alternated rounds of
`bt-render --repeat` (streaming: the median render_ms of the frames before convergence, from
--stats, less the pipeline creation a frame holds where the build reports it). With --base-bin, the same rows for an older build too, side by side. Prints every
row, the worst, and the CPU model; writes CSV."""
import argparse
import csv
import os
import statistics
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import benchlib  # noqa: E402
from integrity_cost import cpu_model  # noqa: E402


def median_ms(cmd):
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    for line in out.splitlines():
        if "repeated" in line and "median" in line:
            return float(line.split("median")[1].split()[0])
    raise RuntimeError("no median in the output of " + " ".join(cmd))


def streaming_ms(cmd, stats):
    subprocess.run(cmd + ["--stats", stats], check=True, capture_output=True)
    rows = list(csv.DictReader(open(stats)))
    # Less the pipeline creation a frame holds (a module's first use in the process, which a
    # longer session pays once), where the build reports it (pipeline_ms, session 25 on).
    def frame(r):
        return float(r["render_ms"]) - float(r.get("pipeline_ms") or 0)
    partial = [frame(r) for r in rows[1:-1]]  # after the roots-only frame, before convergence
    return statistics.median(partial) if partial else frame(rows[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    benchlib.add_matrix_args(ap)
    ap.add_argument("--base-bin", help="bin folder of an older build, measured beside --bin")
    ap.add_argument("--big", action="store_true", help="also a 1024^3 float32 volume (4 GiB raw)")
    ap.add_argument("--states", default="resident,streaming,lod 1 px", help="comma-separated pool states to measure")
    ap.add_argument("--csv", default="out/bench/fast_path.csv")
    a = ap.parse_args()
    model = cpu_model()
    bins = {"new": a.bin}
    if a.base_bin:
        bins["base"] = a.base_bin
    # Builds before session 27 lack --fixed-step (their default was the fixed step): those rows are left out.
    level_step = {b: "--fixed-step" in subprocess.run([f"{d}/bt-render", "--help"], capture_output=True, text=True).stdout for b, d in bins.items()}
    rows, worst = [], None
    with tempfile.TemporaryDirectory() as tmp:
        raws = benchlib.matrix_raws(a.bin, a.data, tmp, [a.edge] + ([1024] if a.big else []), a.only)
        size = ["--size", str(a.width), "--height", str(a.height)]
        out = os.path.join(tmp, "x.png")
        for name, raw in raws.items():
            forest = os.path.join(tmp, name + ".btf")
            subprocess.run([f"{a.bin}/bt-build", raw, "-o", forest, "-q", "--no-fsync"], check=True)
            for shading in (False, True):
                shade = [] if shading else ["--no-shading"]
                scenes = {
                    "resident": ([forest, "--preload"], "repeat"),
                    "streaming": ([forest], "stream"),
                    "lod 1 px": ([forest, "--preload", "--lod-pixels", "1"], "repeat"),
                    "streaming, fixed step": ([forest, "--fixed-step"], "stream"),
                    "lod 1 px, fixed step": ([forest, "--preload", "--lod-pixels", "1", "--fixed-step"], "repeat"),
                }
                dense_cmd = {b: [f"{d}/bt-render", raw, "-o", out, "--repeat", str(a.repeat)] + size + shade for b, d in bins.items()}
                for state, (args, how) in scenes.items():
                    if state not in a.states.split(","):
                        continue
                    state_bins = {b: d for b, d in bins.items() if b == "new" or "fixed step" not in state or level_step[b]}
                    t = {b: {"tree": [], "dense": []} for b in state_bins}
                    for r in range(a.reps):
                        for b, d in state_bins.items():
                            tree_cmd = [f"{d}/bt-render"] + args + ["-o", out] + size + shade
                            if how == "repeat":
                                t[b]["tree"].append(median_ms(tree_cmd + ["--repeat", str(a.repeat)]))
                            else:
                                t[b]["tree"].append(streaming_ms(tree_cmd, os.path.join(tmp, "stats.csv")))
                            t[b]["dense"].append(median_ms(dense_cmd[b]))
                    row = {"rev": benchlib.git_rev(), "cpu": model, "volume": name, "pool": state, "shaded": int(shading),
                           "width": a.width, "height": a.height, "reps": a.reps}
                    line = f"{name:30s} {state:10s} {'shaded  ' if shading else 'unshaded'}"
                    for b in state_bins:
                        tree, dense = statistics.median(t[b]["tree"]), statistics.median(t[b]["dense"])
                        row[f"{b}_bricktree_ms"] = round(tree, 1)
                        row[f"{b}_dense_ms"] = round(dense, 1)
                        row[f"{b}_ratio"] = round(tree / dense, 3)
                        line += f"  {b}: bricktree {tree:8.1f} ms dense {dense:8.1f} ms ratio {tree / dense:6.3f}"
                    print(line, flush=True)
                    rows.append(row)
                    if worst is None or row["new_ratio"] > worst[0]:
                        worst = (row["new_ratio"], line.split("  ")[0])
    print(f"CPU: {model}; worst row: {worst[1].strip()}: bricktree/dense {worst[0]:.3f} (targets: <= 1.0 with empty or"
          " constant space, <= 1.25 on every row)")
    benchlib.write_csv(a.csv, rows)


if __name__ == "__main__":
    main()
