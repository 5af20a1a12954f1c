#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""What checking every block before use costs (docs/SAFETY.md "Integrity end to end"): two builds
of bt-render side by side, --bin (checks each level block the first time it is read) against
--base-bin (a build before the check), on the same forests, runs alternated within one run
(BENCH.md: this machine is shared and noisy). Two measures, both process start to PNG written:
the first frame (--frames 1: metadata and the roots) and a full streamed render to convergence
(every brick the view needs read, each block checked once). Medians of --reps; prints each
ratio and the worst, writes CSV with the CPU model."""
import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import benchlib  # noqa: E402


def cpu_model():
    try:
        for line in open("/proc/cpuinfo"):
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or "unknown"


def timed(cmd):
    t = time.perf_counter()
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return time.perf_counter() - t


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default="build/bin")
    ap.add_argument("--base-bin", required=True, help="bin folder of a build without the block check")
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--size", type=int, default=256)
    ap.add_argument("--edge", type=int, default=256, help="synthetic volumes of EDGE^3 float32")
    ap.add_argument("--csv", default="out/bench/integrity_cost.csv")
    a = ap.parse_args()
    rows, ratios = [], []
    model = cpu_model()
    with tempfile.TemporaryDirectory() as tmp:
        forests = {}
        for kind, n in (("turbulence", 16), ("sparse", 4)):
            raw = os.path.join(tmp, f"{kind}.raw")
            e = str(a.edge)
            subprocess.run([f"{a.bin}/bt-synth", "-o", raw, "--dims", e, e, e, "--kind", kind, "--type", "float32"],
                           check=True, capture_output=True)
            forests[f"{kind}{a.edge}_float32 N{n}"] = os.path.join(tmp, f"{kind}.btf")
            subprocess.run([f"{a.bin}/bt-build", raw, "-o", forests[f"{kind}{a.edge}_float32 N{n}"], "-N", str(n), "-q",
                            "--no-fsync"], check=True)
        out = os.path.join(tmp, "x.png")
        for name, forest in forests.items():
            for what, extra in (("first frame", ["--frames", "1"]), ("streamed to convergence", [])):
                cmds = {b: [f"{d}/bt-render", forest, "-o", out, "--size", str(a.size)] + extra
                        for b, d in (("checked", a.bin), ("base", a.base_bin))}
                for c in cmds.values():
                    timed(c)  # pipelines into the cache, files into the page cache
                t = {"checked": [], "base": []}
                for _ in range(a.reps):
                    for b in ("base", "checked"):
                        t[b].append(timed(cmds[b]))
                base, checked = statistics.median(t["base"]), statistics.median(t["checked"])
                ratio = checked / base
                ratios.append((ratio, name, what))
                print(f"{name:28s} {what:24s} base {base * 1000:8.1f} ms  checked {checked * 1000:8.1f} ms  "
                      f"checked/base {ratio:.3f}")
                rows.append({"rev": benchlib.git_rev(), "cpu": model, "forest": name, "measure": what,
                             "size": a.size, "reps": a.reps, "base_ms": round(base * 1000, 1),
                             "checked_ms": round(checked * 1000, 1), "ratio": round(ratio, 4)})
    worst = max(ratios)
    print(f"CPU: {model}; worst row: {worst[1]}, {worst[2]}: {worst[0]:.3f} (target <= 1.05)")
    benchlib.write_csv(a.csv, rows)


if __name__ == "__main__":
    main()
