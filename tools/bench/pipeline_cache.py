#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Second start with the pipeline cache versus without (issue 9): process start to image written by
`bt-render --size 8 --frames 1`, for the bricktree and the dense shader, each start alternating
between an empty cache folder (lavapipe compiles the shader with LLVM) and a warm one (the
VkPipelineCache file is read back). Median of --reps; prints the ratio, writes CSV."""
import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import benchlib  # noqa: E402


def run_once(cmd, cache_home):
    env = dict(os.environ, XDG_CACHE_HOME=cache_home)
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, capture_output=True, env=env)
    return time.perf_counter() - t0


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--bin", default="build/bin")
    ap.add_argument("--raw", default="assets/volumes/md_water_density_nachr.raw")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--csv", default="out/bench/pipeline_cache.csv")
    a = ap.parse_args()
    rev = benchlib.git_rev()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        forest = os.path.join(tmp, "f.btf")
        subprocess.run([f"{a.bin}/bt-build", a.raw, "-o", forest, "-q", "--no-fsync"], check=True)
        out = os.path.join(tmp, "x.png")
        configs = {"bricktree": [f"{a.bin}/bt-render", forest, "-o", out, "--size", "8", "--frames", "1"],
                   "dense": [f"{a.bin}/bt-render", a.raw, "-o", out, "--size", "8"]}
        warm = os.path.join(tmp, "warm")
        for cmd in configs.values():
            run_once(cmd, warm)  # fills the warm cache
        times = {(k, c): [] for k in configs for c in ("cold", "warm")}
        for r in range(a.reps):
            for k, cmd in configs.items():
                cold = os.path.join(tmp, f"cold-{k}-{r}")  # a new, empty cache each time
                times[(k, "cold")].append(run_once(cmd, cold))
                times[(k, "warm")].append(run_once(cmd, warm))
        print(f"{'shader':<10} {'no cache s':>11} {'cache s':>9} {'ratio':>7}")
        for k in configs:
            c, w = statistics.median(times[(k, "cold")]), statistics.median(times[(k, "warm")])
            print(f"{k:<10} {c:11.3f} {w:9.3f} {c / w:7.2f}")
            rows.append({"rev": rev, "shader": k, "no_cache_s": f"{c:.4f}", "cache_s": f"{w:.4f}", "ratio": f"{c / w:.3f}",
                         "reps": a.reps})
    benchlib.write_csv(a.csv, rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
