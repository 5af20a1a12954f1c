#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Build and render time under MPI on this machine (issue 8). Build: the same raw volume built by
one process with all cores, one process with one core, and `mpirun -n K` (one core per rank,
mpirun's default binding), alternated, median of --reps; every output checked byte-identical.
Render: the built forest streamed from its roots to convergence at --size, one process against
`mpirun -n K` sort-last, alternated; the images compared. On one 2-core machine this shows the
overhead of the ranks, not a cluster's scaling (docs/MPI.md has the model). CSV: one row per run
(--csv for the build, --render-csv for rendering)."""
import argparse
import filecmp
import os
import shutil
import statistics
import subprocess
import sys
import time

from benchlib import git_rev, write_csv


def same_tree(a, b):
    d = filecmp.dircmp(a, b)
    if d.left_only or d.right_only or d.funny_files:
        return False
    _, mismatch, errors = filecmp.cmpfiles(a, b, d.common_files, shallow=False)
    return not mismatch and not errors


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--bin", default="build/bin")
    ap.add_argument("--data", default="out/bench-data")
    ap.add_argument("--dim", type=int, default=384, help="edge of the synthetic float32 turbulence volume")
    ap.add_argument("--ranks", default="1,2")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--csv", default="out/bench/mpi_build.csv")
    ap.add_argument("--render-csv", default="out/bench/mpi_render.csv")
    ap.add_argument("--size", type=int, default=256, help="rendered image width and height")
    a = ap.parse_args()
    if not shutil.which("mpirun"):
        print("mpi_build: no mpirun (scripts/deps.sh installs OpenMPI); skipped")
        return 0
    env = dict(os.environ)
    if os.getuid() == 0:
        env.update(OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    os.makedirs(a.data, exist_ok=True)
    raw = os.path.join(a.data, f"turb{a.dim}_float32.raw")
    if not os.path.exists(raw):
        subprocess.run([f"{a.bin}/bt-synth", "-o", raw, "--dims", str(a.dim), str(a.dim), str(a.dim), "--type", "float32"], check=True)
    out = os.path.join(a.data, "mpi-build")
    common = [raw, "--no-fsync", "-q", "--force", "-N", "4"]
    configs = {f"1 process, {os.cpu_count()} workers": [f"{a.bin}/bt-build"] + common,
               "1 process, 1 worker": [f"{a.bin}/bt-build", "-j", "1"] + common}
    for k in [int(x) for x in a.ranks.split(",")]:
        configs[f"mpirun -n {k}"] = ["mpirun", "-n", str(k), "--oversubscribe", f"{a.bin}/bt-build"] + common
    times = {c: [] for c in configs}
    rows = []
    rev, machine = git_rev(), f"{os.uname().nodename} {os.cpu_count()} cores"
    reference = None
    for rep in range(a.reps):
        for name, cmd in configs.items():
            dst = f"{out}-{len(times[name]) % 2}.btf"
            t = time.perf_counter()
            subprocess.run(cmd + ["-o", dst], check=True, env=env, stdout=subprocess.DEVNULL)
            s = time.perf_counter() - t
            if reference is None:
                reference = f"{out}-ref.btf"
                shutil.rmtree(reference, ignore_errors=True)
                shutil.copytree(dst, reference)
            elif not same_tree(reference, dst):
                print(f"mpi_build: {name} built a different forest", file=sys.stderr)
                return 1
            times[name].append(s)
            rows.append({"git_rev": rev, "machine": machine, "volume": os.path.basename(raw), "raw_bytes": os.path.getsize(raw),
                         "config": name, "rep": rep, "seconds": round(s, 4)})
    base = statistics.median(times["1 process, 1 worker"])
    print(f"build of {os.path.basename(raw)} ({os.path.getsize(raw) / 2**20:.0f} MiB), median of {a.reps}, rev {rev}:")
    for name, v in times.items():
        m = statistics.median(v)
        print(f"  {name:28s} {m:7.2f} s   {base / m:4.2f}x the one-worker process")
    write_csv(a.csv, rows)

    # Rendering the forest just built: one process against K ranks, to convergence.
    img = os.path.join(a.data, "mpi-render")
    rconfigs = {"bt-render, 1 process": [f"{a.bin}/bt-render", reference, "--size", str(a.size)]}
    for k in [int(x) for x in a.ranks.split(",") if int(x) > 1]:
        rconfigs[f"mpirun -n {k} bt-render"] = ["mpirun", "-n", str(k), "--oversubscribe", f"{a.bin}/bt-render", reference, "--size", str(a.size)]
    rtimes = {c: [] for c in rconfigs}
    rrows = []
    for rep in range(a.reps):
        for i, (name, cmd) in enumerate(rconfigs.items()):
            t = time.perf_counter()
            subprocess.run(cmd + ["-o", f"{img}-{i}.exr"], check=True, env=env, stdout=subprocess.DEVNULL)
            s = time.perf_counter() - t
            rtimes[name].append(s)
            rrows.append({"git_rev": rev, "machine": machine, "volume": os.path.basename(raw), "image": f"{a.size}x{a.size}",
                          "config": name, "rep": rep, "seconds": round(s, 4)})
    for i in range(1, len(rconfigs)):
        r = subprocess.run([f"{a.bin}/bt-compare", f"{img}-0.exr", f"{img}-{i}.exr", "--tolerance", "0.011"], capture_output=True, text=True)
        if r.returncode != 0:
            print(f"mpi_bench: sort-last image {i} differs by more than early termination allows: {r.stdout.strip()}", file=sys.stderr)
            return 1
    print(f"render of the forest to convergence at {a.size}x{a.size}, process start to image written, median of {a.reps}:")
    one = statistics.median(rtimes["bt-render, 1 process"])
    for name, v in rtimes.items():
        print(f"  {name:28s} {statistics.median(v):7.2f} s   {one / statistics.median(v):4.2f}x one process")
    write_csv(a.render_csv, rrows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
