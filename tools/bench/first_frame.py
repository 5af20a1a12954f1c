#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Time to first frame: process start to first image written, bt-render streaming a forest from
its roots (--frames 1) against the dense baseline, which must read the whole volume first.
Runs are alternated within one run (BENCH.md), after one untimed run of each that puts the pipelines
into the cache; --cold drops the page cache before every timed run. Warm, every timed run follows
an untimed run of the same command: on this 24 GiB machine the 8 GiB volume's other runs (its
raw file, the dense baseline's 8 GiB of buffers) push the files of the one before out of the page
cache, so that alternating alone left no run warm.

The dense baseline is the Vulkan dense shader where the volume fits its 8 texel-buffer segments
(integer volumes as stored, 2 GiB a segment on lavapipe; float32 as float, 512 MiB a segment), and
the CPU reference's dense renderer where it fits in memory as float; beyond that only its floor is
measured: the time to read the raw file once (no renderer can show the volume sooner). The floor
is reported beside the baseline in every row.

The bricktree renders with its defaults, the level step among them (docs/SEMANTICS.md: samples in
the roots' stand-in cells at the cells' spacing). With --fixed-step, a second bricktree
configuration renders the same first frame at the fixed step everywhere (bt-render --fixed-step),
and the table gives both, each against the dense baseline."""
import argparse
import csv
import os
import statistics
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from integrity_cost import cpu_model  # noqa: E402

SIZES = {"quick": [("256c_float32", 256, "float32"), ("512c_uint8", 512, "uint8"), ("512c_float32", 512, "float32"),
                   ("1024c_uint8", 1024, "uint8")],
         "big": [("1024c_float32", 1024, "float32"), ("2048c_uint8", 2048, "uint8")]}
TYPE_BYTES = {"uint8": 1, "uint16": 2, "int16": 2, "float32": 4}


def drop_caches(cold):
    if cold:
        subprocess.run(["sync"], check=True)
        with open("/proc/sys/vm/drop_caches", "w") as f:
            f.write("3\n")


def run(cmd, cold):
    drop_caches(cold)
    t = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t


def read_floor(path, cold):
    drop_caches(cold)
    t = time.perf_counter()
    with open(path, "rb", buffering=0) as f:
        while f.read(64 << 20):
            pass
    return time.perf_counter() - t


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default="build/bin")
    ap.add_argument("--data", default="out/bench-data")
    ap.add_argument("--big", action="store_true", help="add the 4 GiB float32 and 8 GiB uint8 volumes")
    ap.add_argument("--cold", action="store_true", help="drop the page cache before every run (needs root)")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--size", type=int, default=256, help="image width (and height, unless --height)")
    ap.add_argument("--height", type=int, default=0, help="image height (default: --size)")
    ap.add_argument("--fixed-step", action="store_true", help="also the bricktree's first frame with --fixed-step")
    ap.add_argument("--floor-only", action="store_true",
                    help="leave the dense renderer out, keep its floor (minutes a run for the big volumes; the floor bounds it below)")
    ap.add_argument("--only", nargs="+", metavar="VOLUME", help="only these volumes (e.g. 2048c_uint8)")
    ap.add_argument("--csv", default="out/bench/first_frame.csv")
    a = ap.parse_args()
    os.makedirs(a.data, exist_ok=True)
    os.makedirs(os.path.dirname(a.csv), exist_ok=True)
    rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip() or "unknown"
    machine = f"{cpu_model()}, {os.cpu_count()} cores"
    height = a.height or a.size
    mem = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    sizes = SIZES["quick"] + (SIZES["big"] if a.big or a.only else [])
    if a.only:
        unknown = set(a.only) - {name for name, _, _ in sizes}
        if unknown:
            sys.exit(f"first_frame.py: --only: no volume {', '.join(sorted(unknown))} (choose from {', '.join(n for n, _, _ in sizes)})")
        sizes = [s for s in sizes if s[0] in a.only]
    rows, table = [], []
    img = os.path.join(os.path.dirname(a.csv), "first_frame.png")
    for name, n, dtype in sizes:
        raw = os.path.join(a.data, f"turb{name}.raw")
        forest = os.path.join(a.data, f"turb{name}.btf")
        if not os.path.exists(raw):
            print(f"generating {raw}", file=sys.stderr)
            subprocess.run([f"{a.bin}/bt-synth", "-o", raw, "--dims", str(n), str(n), str(n), "--type", dtype], check=True)
        if not os.path.exists(forest):
            print(f"building {forest}", file=sys.stderr)
            subprocess.run([f"{a.bin}/bt-build", raw, "-o", forest, "-q"], check=True)
        raw_bytes = n ** 3 * TYPE_BYTES[dtype]
        common = ["-o", img, "--size", str(a.size), "--height", str(height)]
        configs = {"bricktree, first frame": [f"{a.bin}/bt-render", forest, "--frames", "1"] + common}
        if a.fixed_step:
            configs["bricktree, first frame, fixed step"] = [f"{a.bin}/bt-render", forest, "--frames", "1", "--fixed-step"] + common
        # Eight texel-buffer segments on lavapipe: of 512 MiB of floats (the volume held twice as
        # float, host and device), or of 2 GiB of integer voxels as stored (held once).
        if a.floor_only:
            pass
        elif dtype != "float32" and n ** 3 * TYPE_BYTES[dtype] <= min(8 * (2 << 30), mem // 2):
            configs["dense baseline (vulkan)"] = [f"{a.bin}/bt-render", raw] + common
        elif n ** 3 * 4 <= 8 * (512 << 20) and 2 * n ** 3 * 4 <= mem // 2:
            configs["dense baseline (vulkan)"] = [f"{a.bin}/bt-render", raw] + common
        elif n ** 3 * 4 <= mem // 3:
            configs["dense baseline (cpu reference)"] = [f"{a.bin}/bt-render", raw, "--cpu"] + common
        # Pipelines into the cache first (untimed): the first start after a shader change pays
        # LLVM's compile, a user's every later start does not (tools/bench/pipeline_cache.py
        # measures that difference). The dense baseline on the CPU has no pipeline.
        for k, cmd in configs.items():
            if a.cold and "cpu reference" not in k:  # warm, every timed run has its own untimed one
                subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)
        times = {k: [] for k in configs}
        times["dense floor: read the raw file"] = []
        for r in range(a.reps):
            for k, cmd in configs.items():
                if not a.cold:
                    run(cmd, False)
                times[k].append(run(cmd, a.cold))
            if not a.cold:
                read_floor(raw, False)
            times["dense floor: read the raw file"].append(read_floor(raw, a.cold))
            for k in times:
                rows.append({"git_rev": rev, "machine": machine, "volume": name, "raw_bytes": raw_bytes, "cold": int(a.cold),
                             "image": f"{a.size}x{height}", "config": k, "rep": r, "seconds": f"{times[k][-1]:.4f}"})
        med = {k: statistics.median(v) for k, v in times.items()}
        bt = med["bricktree, first frame"]
        dense_k = next((k for k in med if k.startswith("dense baseline")), "dense floor: read the raw file")
        ls = med.get("bricktree, first frame, fixed step")
        table.append((name, raw_bytes, bt, ls, dense_k, med[dense_k], med["dense floor: read the raw file"]))
    print(f"time to first frame ({'cold' if a.cold else 'warm'} page cache, {a.size}x{height}, median of {a.reps}, rev {rev}, {machine})")
    print(f"{'volume':16s} {'raw GiB':>8s} {'bricktree s':>12s} {'fixed step s':>13s} {'dense s':>9s} {'ratio':>7s} {'ratio fs':>9s} {'read-floor s':>13s} {'ratio':>7s}  dense is")
    for name, b, bt, ls, dk, d, fl in table:
        lss, lsr = (f"{ls:13.3f}", f"{d / ls:8.1f}x") if ls else (f"{'-':>13s}", f"{'-':>9s}")
        print(f"{name:16s} {b / 2**30:8.3f} {bt:12.3f} {lss} {d:9.3f} {d / bt:6.1f}x {lsr} {fl:13.3f} {fl / bt:6.1f}x  {dk}")
    with open(a.csv, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    print(f"CSV: {a.csv}")


if __name__ == "__main__":
    main()
