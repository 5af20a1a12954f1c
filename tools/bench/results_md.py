#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Writes docs/RESULTS.md from the CSVs of one tools/bench/run folder (issue 6): the machine, the
git revisions measured, the targets and whether they are met, a table per benchmark, and the
charts (copied beside the Markdown). A CSV that is missing leaves its section saying so; nothing
is typed in by hand. `tools/bench/run --full` ends with it; `--quick` writes its own RESULTS.md
into the bench folder, so that CI keeps this script working.
Usage: results_md.py BENCH_DIR [--out docs/RESULTS.md]"""
import argparse
import csv
import datetime
import os
import platform
import shutil
import statistics
import subprocess
import sys
from collections import defaultdict

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "charts"))
import benchlib  # noqa: E402
import paper_figures  # noqa: E402


def rows(bench, name):
    path = os.path.join(bench, name)
    if not os.path.exists(path):
        return []
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def revs(rs):
    found = sorted({r.get("git_rev") or r.get("rev") or "not recorded" for r in rs})
    return ", ".join(found) if found else "-"


def med(values):
    values = [v for v in values if v == v]
    return statistics.median(values) if values else float("nan")


def table(header, body):
    out = ["| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    out += ["| " + " | ".join(str(c) for c in row) + " |" for row in body]
    return "\n".join(out) + "\n"


def machine():
    cpu, mem = "unknown CPU", ""
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
        for line in open("/proc/meminfo"):
            if line.startswith("MemTotal"):
                mem = f"{int(line.split()[1]) / 2**20:.0f} GiB RAM"
                break
    except OSError:
        pass
    osname = platform.platform()
    try:
        for line in open("/etc/os-release"):
            if line.startswith("PRETTY_NAME="):
                osname = line.split("=", 1)[1].strip().strip('"')
    except OSError:
        pass
    device = "unknown"
    try:
        out = subprocess.run(["vulkaninfo", "--summary"], capture_output=True, text=True, timeout=30).stdout
        names = [ln.split("=", 1)[1].strip() for ln in out.splitlines() if "deviceName" in ln]
        drivers = [ln.split("=", 1)[1].strip() for ln in out.splitlines() if "driverInfo" in ln]
        if names:
            device = names[0] + (f" ({drivers[0]})" if drivers else "")
    except (OSError, subprocess.SubprocessError):
        pass
    return f"{cpu}, {os.cpu_count()} cores, {mem}; {osname}; Vulkan device {device}"


def section_render(bench, targets):
    rs = rows(bench, "render.csv")
    if not rs:
        return "No render.csv in this run.\n"
    by = defaultdict(list)
    for r in rs:
        by[(r["size"], r["renderer"])].append(float(r["render_ms"]))
    sizes = sorted({s for s, _ in by}, key=lambda s: int(s.split("x")[0]) * int(s.split("x")[1]))
    body = []
    for s in sizes:
        bt, dense = med(by.get((s, "bricktree shader"), [])), med(by.get((s, "dense shader"), []))
        ref = med(by.get((s, "cpu reference (bricktree)"), []))
        body.append([s, f"{bt:.0f}", f"{dense:.0f}", f"{ref:.0f}", f"{dense / bt:.3f}", f"{ref / bt:.2f}"])
        targets.append((f"bricktree shader >= 0.8x the dense shader's frame rate, fully resident, {s}", f"{dense / bt:.3f}x",
                        dense / bt >= 0.8))
    vol = os.path.basename(rs[0]["volume"])
    out = (f"Every brick loaded, {vol}, TF {os.path.basename(rs[0]['tf'])}; shaders: the median of the frames rendered again "
           f"after the first (bt-render --repeat), the reference: its render time; median of the repetitions, the configurations "
           f"alternated in one run (rev {revs(rs)}).\n\n" +
           table(["image", "bricktree shader ms", "dense shader ms", "CPU reference (bricktree) ms", "bricktree fps / dense fps",
                  "shader fps / reference fps"], body))
    # The absolute target: 256^3 float32 at 1024x768, semi-transparent TF, in <= 0.3 s
    # (3x VTK's CPU ray caster); tools/bench/render_compare.py --raw turb256_float32.raw --tf ''.
    r2 = rows(bench, "render256.csv")
    if r2:
        by2 = defaultdict(list)
        for r in r2:
            by2[(r["size"], r["renderer"])].append(float(r["render_ms"]))
        body2 = []
        for (size, renderer), v in sorted(by2.items()):
            body2.append([size, renderer, f"{med(v):.0f}", str(len(v))])
            if renderer == "bricktree shader":
                targets.append((f"bricktree shader frame <= 0.3 s, {os.path.basename(r2[0]['volume'])}, {size}, fully resident",
                                f"{med(v) / 1000:.2f} s", med(v) <= 300))
        out += (f"\n{os.path.basename(r2[0]['volume'])}, bt-render's default camera and TF (semi-transparent), shaded, "
                f"step 0.5, every brick loaded (rev {revs(r2)}):\n\n" + table(["image", "renderer", "ms (median)", "reps"], body2))
    # The same target's yardstick on this machine: tools/bench/vtk_compare.py (VTK's CPU ray caster).
    rv = rows(bench, "vtk_compare.csv")
    if rv:
        body3 = [[r["size"], r["renderer"], r["ms"], r["vtk_over_this"]] for r in rv]
        for r in rv:
            if r["renderer"] == "bricktree shader":
                targets.append((f"bricktree shader frame <= 0.3 s and 3x VTK's CPU ray caster, {os.path.basename(r['volume'])}, {r['size']}",
                                f"{float(r['ms']) / 1000:.2f} s, {float(r['vtk_over_this']):.2f}x VTK",
                                float(r["ms"]) <= 300 and float(r["vtk_over_this"]) >= 3))
        out += (f"\nVTK's vtkFixedPointVolumeRayCastMapper on bt-render's scene ({rv[0]['vtk_threads']} threads), against both "
                f"shaders, alternated; medians of frames after the first (tools/bench/vtk_compare.py, rev {revs(rv)}):\n\n" +
                table(["image", "renderer", "ms (median)", "VTK ms / this ms"], body3))
    return out


def section_mpi_build(bench, targets):
    rs = rows(bench, "mpi_build.csv")
    if not rs:
        return "No mpi_build.csv in this run.\n"
    by = defaultdict(list)
    for r in rs:
        by[r["config"]].append(float(r["seconds"]))
    base = med(by.get("1 process, 1 worker", [])) or 0
    body = [[c, f"{med(v):.2f}", f"{base / med(v):.2f}" if base else "-", str(len(v))] for c, v in by.items()]
    mib = int(rs[0]["raw_bytes"]) / 2**20
    out = (f"tools/bench/mpi_bench.py (rev {revs(rs)}): {rs[0]['volume']} ({mib:.0f} MiB), N 4, alternated, every output "
           f"byte-identical to the first; mpirun binds each rank to one core.\n\n" +
           table(["configuration", "s (median)", "speed-up over one worker", "reps"], body))
    rr = rows(bench, "mpi_render.csv")
    if rr:
        byr = defaultdict(list)
        for r in rr:
            byr[r["config"]].append(float(r["seconds"]))
        one = med(byr.get("bt-render, 1 process", [])) or 0
        body = [[c, f"{med(v):.2f}", f"{one / med(v):.2f}" if one else "-", str(len(v))] for c, v in byr.items()]
        out += (f"\nThat forest streamed from its roots to convergence at {rr[0]['image']}, process start to image written, "
                f"one process against sort-last ranks (each with lavapipe's threads on the same two cores), alternated "
                f"(rev {revs(rr)}):\n\n" + table(["configuration", "s (median)", "speed-up over one process", "reps"], body))
    return out


def section_first_frame(bench, targets):
    out = []
    for name, label in (("first_frame.csv", "warm page cache"), ("first_frame_cold.csv", "page cache dropped first")):
        rs = rows(bench, name)
        if not rs:
            out.append(f"No {name} in this run ({label}).\n")
            continue
        by = defaultdict(list)
        for r in rs:
            by[(r["volume"], int(r["raw_bytes"]), r["image"], r["config"])].append(float(r["seconds"]))
        vols = sorted({(v, b, i) for v, b, i, _ in by}, key=lambda k: k[1])
        body = []
        for v, b, i in vols:
            bt = med(next((t for (vv, bb, ii, c), t in by.items() if (vv, bb, ii) == (v, b, i) and c.startswith("bricktree")), []))
            dense = med(next((t for (vv, bb, ii, c), t in by.items() if (vv, bb, ii) == (v, b, i) and c.startswith("dense")), []))
            body.append([v, f"{b / 2**30:.2f}", i, f"{bt:.2f}", f"{dense:.2f}", f"{dense / bt:.1f}"])
            targets.append((f"first frame < 1 s, {v} ({b / 2**30:.2f} GiB), {label}", f"{bt:.2f} s", bt < 1.0))
            if b >= 8 * 2**30 - 2**20:
                targets.append((f"first frame >= 30x faster than the dense baseline at 8 GiB, {label}", f"{dense / bt:.1f}x",
                                dense / bt >= 30))
        out.append(f"Process start to first image written, {label} (rev {revs(rs)}):\n\n" +
                   table(["volume", "GiB", "image", "bricktree s", "dense baseline s", "dense / bricktree"], body))
    return "\n".join(out)


def section_stream(bench, targets):
    rs = [r for r in rows(bench, "stream.csv")]
    if not rs:
        return "No stream.csv in this run.\n"
    by = defaultdict(list)
    for r in rs:
        by[(os.path.basename(r["volume"]), r["N"], r["strategy"], r["cold"])].append(r)
    body = []
    for (v, n, s, cold), rr in sorted(by.items()):
        load, read = med([float(r["load_MBps"]) for r in rr]), med([float(r["read_MBps"]) for r in rr])
        body.append([v, n, s, "cold" if cold == "1" else "warm", f"{med([float(r['s_per_1000_bricks']) for r in rr]):.4f}",
                     f"{load:.0f}", f"{read:.0f}", f"{read / load:.2f}"])
        targets.append((f"streaming within 2x of the raw read bandwidth, {v} N {n} {s} {'cold' if cold == '1' else 'warm'}",
                        f"load {load:.0f} MB/s, read {read:.0f} MB/s (ratio {read / load:.2f})", read / load <= 2.0))
    return (f"bt-bench-stream (rev {revs(rs)}): bricks loaded into the pool against a plain read of the same files.\n\n" +
            table(["volume", "N", "strategy", "cache", "s per 1000 Valuebricks", "load MB/s", "raw read MB/s", "read / load"], body))


def section_viewer(bench, targets):
    rs = rows(bench, "viewer.csv")
    if not rs:
        return "No viewer.csv in this run.\n"
    body = []
    for r in rs:
        fps = float(r["motion_fps"])
        conv = f"{float(r['converge_after_motion_s']):.2f}" if r["converge_after_motion_s"] else "-"
        body.append([r["volume"], f"{r['width']}x{r['height']}", f"{float(r['motion_frame_ms']):.0f}", f"{fps:.1f}",
                     r["motion_scale"], conv, "yes" if r["converged"] == "1" else "no"])
        targets.append((f"viewer >= 10 frames/s while moving, {r['volume']}, {r['width']}x{r['height']} window",
                        f"{fps:.1f} fps at resolution scale {r['motion_scale']}", fps >= 10.0))
    return (f"tools/bench/viewer_bench.py under Xvfb (rev {revs(rs)}): a scripted orbit, then still.\n\n" +
            table(["volume", "window", "motion frame render ms", "motion frames/s on screen", "resolution scale", "converge after stop s",
                   "converged"], body))


def section_pool_rss(bench, targets):
    rs = rows(bench, "pool_rss.csv")
    if not rs:
        return "No pool_rss.csv in this run (tools/bench/pool_rss.py needs the 8 GiB forest).\n"
    body = []
    for r in rs:
        body.append([r["forest"], r["budget_MiB"], f"{r['size']}x{r['size']}", r["resident_bricks"], r["resident_values_MiB"],
                     r["rss_constant_MiB"], r["metadata_MiB"], r["rss_opened_MiB"], r["rss_converged_MiB"], r["bound_MiB"],
                     r["other_bytes_per_resident_brick"]])
        targets.append((f"peak RSS with a {float(r['budget_MiB']):.0f} MiB pool, {r['forest']}: pool + metadata + constant",
                        f"{float(r['rss_converged_MiB']):.0f} MiB against {float(r['bound_MiB']):.0f} MiB", r["within_bound"] == "1"))
    return (f"tools/bench/pool_rss.py (rev {revs(rs)}): bt-render streamed to convergence with a budget, peak RSS of the "
            "process; the constant is the same binary on a one-tree forest for one frame. The budget counts the device tables "
            "and the host's records of a full pool (STREAMING.md).\n\n" +
            table(["forest", "budget MiB", "image", "resident bricks", "their values MiB", "constant MiB", "metadata MiB",
                   "opened MiB", "converged MiB", "budget + metadata + constant MiB", "other bytes per resident brick"], body))


def section_grouped(bench, name, key, header, fmt, note):
    """One row per key(row), the median of the repetitions' 'seconds' (fmt(first row, median))."""
    rs = rows(bench, name)
    if not rs:
        return f"No {name} in this run.\n"
    by = defaultdict(list)
    for r in rs:
        by[key(r)].append(r)
    body = [fmt(g[0], med([float(r["seconds"]) for r in g]), len(g)) for g in by.values()]
    return f"{note} (rev {revs(rs)}).\n\n" + table(header, body)


def section_simple(bench, name, header, fmt, note):
    rs = rows(bench, name)
    if not rs:
        return f"No {name} in this run.\n"
    return f"{note} (rev {revs(rs)}).\n\n" + table(header, [fmt(r) for r in rs])


def copy_chart(src, charts, md_dir):
    if not src or not os.path.exists(src):
        return None
    os.makedirs(charts, exist_ok=True)
    dst = os.path.join(charts, os.path.basename(src))
    if os.path.abspath(src) != os.path.abspath(dst):
        shutil.copyfile(src, dst)
    return os.path.relpath(dst, md_dir)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("bench", help="folder of a tools/bench/run")
    ap.add_argument("--out", default="docs/RESULTS.md")
    ap.add_argument("--charts", default="", help="where the charts go (default: charts/ beside --out)")
    a = ap.parse_args()
    md_dir = os.path.dirname(os.path.abspath(a.out))
    charts = a.charts or os.path.join(md_dir, "charts")
    targets, parts = [], []
    parts.append("## Build\n\n" + section_grouped(
        a.bench, "build.csv", lambda r: (r["volume"], r["brick_size"], r["workers"]),
        ["volume", "dims", "type", "N", "depth", "workers", "s (median)", "input MB/s", "tree / raw", "peak RSS MiB", "reps"],
        lambda r, sec, n: [r["volume"], r["dims"], r["dtype"], r["brick_size"], r["depth"], r["workers"], f"{sec:.2f}",
                           f"{int(r['raw_bytes']) / sec / 1e6:.0f}", f"{float(r['tree_over_raw']):.3f}", f"{float(r['maxrss_MiB']):.0f}", n],
        "bt-bench-build: the parallel builder from a raw file"))
    parts.append("## Table 1 (the paper's, on this machine)\n\n" + paper_figures.table1(a.bench))
    parts.append("## Vulkan renderer against the dense baseline and the CPU reference\n\n" + section_render(a.bench, targets))
    parts.append("## Build under MPI\n\n" + section_mpi_build(a.bench, targets))
    parts.append("## CPU reference renderer\n\n" + section_grouped(
        a.bench, "reference.csv", lambda r: (r["volume"], r["renderer"], r["width"], r["height"], r["threads"]),
        ["volume", "renderer", "image", "threads", "s (median)", "samples", "skipped", "reps"],
        lambda r, sec, n: [r["volume"], r["renderer"], f"{r['width']}x{r['height']}", r["threads"], f"{sec:.3f}", r["samples"],
                           r["skipped"], n], "bt-bench-reference"))
    parts.append("## Time to first frame (Figure 6)\n\n" + section_first_frame(a.bench, targets))
    parts.append("## Streaming cost\n\n" + section_stream(a.bench, targets))
    parts.append("## Viewer\n\n" + section_viewer(a.bench, targets))
    parts.append("## Memory while streaming\n\n" + section_pool_rss(a.bench, targets))
    parts.append("## Second start with the pipeline cache\n\n" + section_simple(
        a.bench, "pipeline_cache.csv", ["shader", "empty cache s", "warm cache s", "ratio", "reps"],
        lambda r: [r["shader"], r["no_cache_s"], r["cache_s"], r["ratio"], r["reps"]],
        "tools/bench/pipeline_cache.py: process start to image, alternated"))
    parts.append("## What a view needs\n\n" + section_simple(
        a.bench, "scene_needs.csv", list(rows(a.bench, "scene_needs.csv")[0].keys()) if rows(a.bench, "scene_needs.csv") else [],
        lambda r: list(r.values()), "tools/bench/scene_needs.py: bricks resident at convergence against the whole forest"))
    parts.append("## Gradients\n\n" + section_simple(
        a.bench, "gradients.csv", ["volume", "renderer", "gradient", "ms", "/ central", "PSNR vs gold dB"],
        lambda r: [r["volume"], r["renderer"], r["gradient"], r["ms"], r["ratio_to_central"], r["psnr_vs_gold"]],
        "tools/bench/gradients.py: frame time of each gradient (SEMANTICS.md) against central differences, alternated, "
        "and its error against the gold"))
    parts.append("## Adaptive step\n\n" + section_simple(
        a.bench, "adaptive.csv", ["volume", "shading", "sampling", "ms", "/ step 0.5", "PSNR vs gold dB"],
        lambda r: [r["volume"], r["shading"], r["sampling"], r["ms"], r["ratio_to_fixed"], r["psnr_vs_gold"]],
        "tools/bench/adaptive.py: frame time of the adaptive step (SEMANTICS.md) and of longer fixed steps against the "
        "fixed step 0.5, alternated, and their error against the gold"))
    parts.append("## Level step by default\n\n" + section_simple(
        a.bench, "refine.csv", ["volume", "config", "first frame s", "first dB", "converged s", "mean dB", "frames"],
        lambda r: [r["volume"], r["config"], r["first_s"], r["first_db"], r["converged_s"], r["mean_db"], r["frames"]],
        "tools/bench/refine.py: streamed from the roots, the fixed step against the level step (the default), alternated; "
        "PSNR against the gold per frame, its mean over the stream (each frame held until the next)"))
    accuracy = []
    for f in sorted(os.listdir(a.bench)):
        if f.startswith("speed_accuracy") and f.endswith(".csv"):
            rs = rows(a.bench, f)
            body = [[r["knob"], r["value"], r["seconds"], r["psnr"], r["flip"], "yes" if r["default"] == "1" else ""] for r in rs]
            png = copy_chart(os.path.join(a.bench, f[:-4] + ".png"), charts, md_dir)
            accuracy.append(f"### {rs[0]['dataset'] if rs else f} (rev {revs(rs)}, {rs[0]['size'] if rs else '?'} px)\n\n" +
                            (f"![speed against accuracy]({png})\n\n" if png else "") +
                            table(["knob", "value", "s", "PSNR dB", "mean FLIP", "default"], body))
    parts.append("## Speed against accuracy\n\nEach knob from the defaults, time against error versus gold "
                 "(tools/bench/speed_accuracy.py).\n\n" + ("\n".join(accuracy) if accuracy else "No speed_accuracy CSV in this run.\n"))
    fig7 = []
    for f in sorted(os.listdir(a.bench)):
        if f.startswith("collapse") and f.endswith(".csv"):
            rs = rows(a.bench, f)
            body = [[r["threshold_frac"], r["build_s"], r["tree_over_raw"], r["fps"], r["max_voxel_error"], r["threshold"],
                     "yes" if r["bound_holds"] == "1" else "NO", r["psnr"], r["flip"]] for r in rs]
            for r in rs:
                if r["bound_holds"] != "1":
                    targets.append((f"lossy collapse keeps every voxel within the threshold, {r['dataset']} t {r['threshold_frac']}",
                                    r["max_voxel_error"], False))
            png = copy_chart(os.path.join(a.bench, f[:-4] + ".png"), charts, md_dir)
            fig7.append(f"### {rs[0]['dataset'] if rs else f}, N {rs[0]['N'] if rs else '?'} (rev {revs(rs)})\n\n" +
                        (f"![Figure 7]({png})\n\n" if png else "") +
                        table(["threshold / range", "build s", "tree / raw", "fps", "max voxel error", "threshold", "bound holds",
                               "PSNR dB", "mean FLIP"], body))
    parts.append("## Collapse threshold (Figure 7)\n\ntools/bench/collapse_sweep.py.\n\n" +
                 ("\n".join(fig7) if fig7 else "No collapse CSV in this run.\n"))
    try:
        import matplotlib
        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
        figs = []
        os.makedirs(charts, exist_ok=True)
        for fn, title in ((paper_figures.figure6_frame_rate, "Figure 6: frame rate, every brick loaded"),
                          (paper_figures.figure6, "Figure 6: time to first frame"), (paper_figures.figure9, "Figure 9: build time against workers")):
            p = fn(a.bench, charts, plt)
            if p:
                figs.append(f"![{title}]({os.path.relpath(p, md_dir)})\n")
        parts.append("## Figures 6 and 9\n\n" + ("\n".join(figs) if figs else "No data for them in this run.\n"))
    except ImportError:
        # Charts committed from another run stay where they are, but are not this run's figures.
        older = sorted(f for f in os.listdir(charts) if f.startswith(("fig6_", "fig9_"))) if os.path.isdir(charts) else []
        parts.append("## Figures 6 and 9\n\nmatplotlib missing (scripts/chart-deps.sh): not drawn from this run's CSVs." +
                     (f" The charts in docs/charts ({', '.join(older)}) are from an earlier run (RESULTS_HISTORY.md).\n" if older else "\n"))

    met = sum(1 for _, _, ok in targets if ok)
    head = [
        "# Results",
        "",
        f"Generated by `tools/bench/results_md.py {a.bench}` on {datetime.date.today().isoformat()} from the CSVs of one "
        "`tools/bench/run` folder; regenerate it (`tools/bench/run --full`) rather than editing it. Earlier measurements "
        "and their analysis, written by hand as the work went on: [RESULTS_HISTORY.md](RESULTS_HISTORY.md).",
        "",
        f"- Machine: {machine()}",
        f"- Source tree at rev {benchlib.git_rev()}; each table names the revisions its rows were measured at.",
        "",
        f"## Targets ({met} of {len(targets)} met)",
        "",
        table(["target", "measured", "met"], [[t, m, "yes" if ok else "**no**"] for t, m, ok in targets]) if targets
        else "No target could be evaluated from this run.\n",
    ]
    text = "\n".join(head) + "\n" + "\n".join(parts)
    os.makedirs(md_dir, exist_ok=True)
    tmp = a.out + ".partial"
    with open(tmp, "w") as f:
        f.write(text)
    os.replace(tmp, a.out)
    print(f"results_md.py: {a.out} ({met} of {len(targets)} targets met)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
