#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""The paper's Table 1 on this machine (issue 6): per brick size N = 2, 4, 8, 16, on a dense and a
sparse volume, the build time, the tree size against the raw size, the time to the first frame,
the streaming cost in seconds per 1000 Valuebricks, and the frame rate with every brick loaded.

Volumes are bt-synth's turbulence (dense) and sparse kinds, float32, EDGE^3. Build time is the
fastest of --reps runs of bt-build (wall clock); the first frame is process start to the first
image written (`bt-render --frames 1`, pipelines already in the cache), fastest of --reps; the
streaming cost is bt-bench-stream's (level strategy, warm page cache); the frame rate is from
bt-render's own render time of a preloaded frame, fastest of --reps. Writes CSV (brick_sizes.csv)
and prints the table as Markdown."""
import argparse
import csv
import os
import re
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import benchlib  # noqa: E402


def wall(cmd):
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True)
    return time.perf_counter() - t0


def render_ms(cmd):
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return float(re.search(r"render ([0-9.]+) ms", out).group(1))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default="build/bin")
    ap.add_argument("--edge", type=int, default=256, help="volume edge in voxels")
    ap.add_argument("--size", type=int, default=256, help="image width and height")
    ap.add_argument("--sizes", default="2,4,8,16", help="brick sizes")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--data", default="out/bench-data", help="where the volumes are kept between runs")
    ap.add_argument("--csv", default="out/bench/brick_sizes.csv")
    a = ap.parse_args()
    rev = benchlib.git_rev()
    sizes = [int(v) for v in a.sizes.split(",")]
    os.makedirs(a.data, exist_ok=True)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for kind in ("turbulence", "sparse"):
            raw = os.path.join(a.data, f"{kind}{a.edge}_float32.raw")
            if not os.path.exists(raw):
                subprocess.run([f"{a.bin}/bt-synth", "-o", raw, "--dims", str(a.edge), str(a.edge), str(a.edge), "--kind", kind,
                                "--type", "float32"], check=True, capture_output=True)
            raw_bytes = os.path.getsize(raw)
            stream_csv = os.path.join(tmp, f"stream_{kind}.csv")
            subprocess.run([f"{a.bin}/bt-bench-stream", "--raw", raw, "--size", str(a.size), "--reps", "1", "--data", tmp, "--csv",
                            stream_csv, "-N"] + [str(n) for n in sizes], check=True, capture_output=True)
            with open(stream_csv, newline="") as f:
                per_n = {int(r["N"]): float(r["s_per_1000_bricks"]) for r in csv.DictReader(f) if r["strategy"] == "level"}
            for n in sizes:
                forest = os.path.join(tmp, f"{kind}-N{n}.btf")
                build = [f"{a.bin}/bt-build", raw, "-o", forest, "-q", "--force", "--no-fsync", "-N", str(n)]
                build_s = min(wall(build) for _ in range(max(1, a.reps)))
                tree = sum(os.path.getsize(os.path.join(forest, p)) for p in os.listdir(forest))
                render = [f"{a.bin}/bt-render", forest, "-o", os.path.join(tmp, "img.png"), "--size", str(a.size)]
                subprocess.run(render + ["--frames", "1"], check=True, capture_output=True)  # pipelines into the cache
                first_s = min(wall(render + ["--frames", "1"]) for _ in range(max(1, a.reps)))
                ms = min(render_ms(render + ["--preload"]) for _ in range(max(1, a.reps)))
                rows.append({"rev": rev, "volume": f"{kind}{a.edge}_float32", "raw_bytes": raw_bytes, "N": n, "image": f"{a.size}x{a.size}",
                             "build_s": f"{build_s:.3f}", "tree_bytes": tree, "tree_over_raw": f"{tree / raw_bytes:.4f}",
                             "first_frame_s": f"{first_s:.3f}", "s_per_1000_bricks": f"{per_n.get(n, float('nan')):.5f}",
                             "frame_ms": f"{ms:.1f}", "fps": f"{1000.0 / ms:.3f}"})
                r = rows[-1]
                print(f"{r['volume']:<22} N {n:<2}  build {r['build_s']:>7} s  tree/raw {r['tree_over_raw']}  first frame "
                      f"{r['first_frame_s']} s  {r['s_per_1000_bricks']} s/1000 bricks  {r['fps']} fps")
    benchlib.write_csv(a.csv, rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
