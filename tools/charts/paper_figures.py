#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""The paper's evaluations from the benchmark CSVs of one tools/bench/run folder (issue 6):
Table 1 (per brick size: build time, tree size, first frame, seconds per 1000 Valuebricks streamed,
frame rate), Figure 6
(time to first frame against volume size, bricktree against the dense baseline), Figure 9 (build
time against worker count). Prints the table as Markdown and writes the figures as PNG; a CSV that
is missing only leaves its part out. Usage: paper_figures.py BENCH_DIR [--charts DIR]"""
import argparse
import csv
import os
import statistics
import sys
from collections import defaultdict


def rows(path):
    if not os.path.exists(path):
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def table1(bench):
    """From brick_sizes.csv (tools/bench/brick_sizes.py) when the run has it, else from the builder's
    and the streaming benchmark's CSVs (build time, size and streaming cost only)."""
    per_n = rows(os.path.join(bench, "brick_sizes.csv"))
    if per_n:
        out = [f"Rev {', '.join(sorted({r['rev'] for r in per_n}))}; {per_n[0]['image']} images; streaming cost with the level "
               "strategy, warm page cache.", "",
               "| volume | N | build s | tree / raw | first frame s | s per 1000 Valuebricks | frames/s, all bricks loaded |",
               "|---|---|---|---|---|---|---|"]
        for r in per_n:
            out.append(f"| {r['volume']} | {r['N']} | {r['build_s']} | {r['tree_over_raw']} | {r['first_frame_s']} | "
                       f"{r['s_per_1000_bricks']} | {r['fps']} |")
        return "\n".join(out) + "\n"
    build, stream = rows(os.path.join(bench, "build.csv")), rows(os.path.join(bench, "stream.csv"))
    if not build:
        return "(no build.csv)\n"
    b = defaultdict(list)
    for r in build:
        if int(r["workers"]) == max(int(x["workers"]) for x in build):
            b[(r["volume"], int(r["brick_size"]))].append(r)
    s = defaultdict(list)
    for r in stream:
        if r.get("cold", "0") == "0" and r["strategy"] == "level":
            s[int(r["N"])].append(float(r["s_per_1000_bricks"]))
    vols = sorted({os.path.basename(r["volume"]) for r in stream})
    out = [f"| volume | N | depth | build s | tree / raw | s per 1000 Valuebricks streamed ({', '.join(vols) or '-'}; level, warm) |",
           "|---|---|---|---|---|---|"]
    for (vol, n), rs in sorted(b.items()):
        secs = statistics.median(float(r["seconds"]) for r in rs)
        ratio = float(rs[0]["tree_over_raw"])
        per = f"{statistics.median(s[n]):.4f}" if s.get(n) else "-"
        out.append(f"| {vol} | {n} | {rs[0]['depth']} | {secs:.2f} | {ratio:.3f} | {per} |")
    return "\n".join(out) + "\n"


def figure6(bench, charts, plt):
    pts = defaultdict(list)
    for name in ("first_frame.csv", "first_frame_runs.csv", "first_frame_big.csv", "first_frame_cold.csv"):
        for r in rows(os.path.join(bench, name)):
            kind = "bricktree" if r["config"].startswith("bricktree") else "dense baseline"
            pts[(kind, r["cold"] == "1", f"{name[:-4]}, rev {r['git_rev']}")].append((int(r["raw_bytes"]) / 2**30, float(r["seconds"])))
    if not pts:
        return None
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for (kind, cold, name), p in sorted(pts.items()):
        by = defaultdict(list)
        for x, y in p:
            by[x].append(y)
        xs = sorted(by)
        ax.plot(xs, [statistics.median(by[x]) for x in xs], "o-" if kind == "bricktree" else "s--",
                label=f"{kind}, {'cold' if cold else 'warm'} ({name})")
    ax.axhline(1.0, color="grey", linewidth=0.8, linestyle=":")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("volume size (GiB)")
    ax.set_ylabel("process start to first image (s)")
    ax.set_title("Figure 6: time to first frame")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    path = os.path.join(charts, "fig6_first_frame.png")
    fig.savefig(path, dpi=110)
    return path


def figure6_frame_rate(bench, charts, plt):
    """Figure 6's other half: frames per second with every brick loaded, per image size, for the
    bricktree and dense shaders and the CPU reference on the same scene (render.csv)."""
    rs = rows(os.path.join(bench, "render.csv"))
    if not rs:
        return None
    by = defaultdict(list)
    for r in rs:
        by[(r["size"], r["renderer"])].append(float(r["render_ms"]))
    sizes = sorted({s for s, _ in by}, key=lambda s: int(s.split("x")[0]) * int(s.split("x")[1]))
    renderers = ["bricktree shader", "dense shader", "cpu reference (bricktree)", "cpu reference (dense)"]
    fig, ax = plt.subplots(figsize=(6.5, 3.8))
    width = 0.8 / len(renderers)
    for k, name in enumerate(renderers):
        fps = [1000.0 / statistics.median(by[(s, name)]) if by.get((s, name)) else 0.0 for s in sizes]
        ax.bar([i + k * width for i in range(len(sizes))], fps, width, label=name)
    ax.set_xticks([i + 0.4 - width / 2 for i in range(len(sizes))])
    ax.set_xticklabels(sizes)
    ax.set_ylabel("frames per second")
    ax.set_yscale("log")
    ax.set_title(f"Figure 6: frame rate, all bricks loaded\n{os.path.basename(rs[0]['volume'])}, rev {rs[0]['git_rev']}", fontsize=9)
    ax.grid(True, axis="y", alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    path = os.path.join(charts, "fig6_frame_rate.png")
    fig.savefig(path, dpi=110)
    return path


def figure9(bench, charts, plt):
    build = rows(os.path.join(bench, "build.csv"))
    by = defaultdict(lambda: defaultdict(list))
    for r in build:
        by[(r["volume"], int(r["brick_size"]))][int(r["workers"])].append(float(r["seconds"]))
    series = {k: v for k, v in by.items() if len(v) > 1}
    if not series:
        return None
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    for (vol, n), w in sorted(series.items()):
        xs = sorted(w)
        ax.plot(xs, [statistics.median(w[x]) for x in xs], "o-", label=f"{vol}, N {n}")
    ax.set_xlabel("worker threads")
    ax.set_ylabel("build time (s)")
    ax.set_title("Figure 9: build time against workers")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    path = os.path.join(charts, "fig9_build_workers.png")
    fig.savefig(path, dpi=110)
    return path


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("bench", help="folder of a tools/bench/run (e.g. out/bench/full)")
    ap.add_argument("--charts", default="", help="where the PNGs go (default: BENCH/charts)")
    a = ap.parse_args()
    charts = a.charts or os.path.join(a.bench, "charts")
    os.makedirs(charts, exist_ok=True)
    print("Table 1 (this machine):\n")
    print(table1(a.bench))
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        print("paper_figures.py: matplotlib missing: no figures (scripts/chart-deps.sh)")
        return 0
    for f in (figure6_frame_rate, figure6, figure9):
        p = f(a.bench, charts, plt)
        print(f"{f.__name__}: {p or 'no data'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
