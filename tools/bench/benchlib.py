# SPDX-License-Identifier: Apache-2.0
"""What the Python benchmarks share: the git revision they measured, their CSV output, and the
matrix of volumes (BENCH.md) that the fast-path, gradient and adaptive-step benchmarks run on."""
import csv
import os
import subprocess


def git_rev():
    out = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    return out or "unknown"


def write_csv(path, rows):
    os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    print(f"CSV: {path}")


# The real volumes of ../shared/data the matrix takes where they are present.
REAL = ["ct_head_invesalius", "md_water_density_nachr", "nuclei_fluorescence_cells3d", "nucleon_sim_voreen", "walnut_ct_voreen"]


def matrix_raws(bin_dir, data, tmp, edges, only=""):
    """The matrix's raw volumes by name: the real ones under DATA that exist, then per edge a
    sparse and a dense (turbulence) synthetic EDGE^3 float32 volume made in TMP; ONLY, a
    comma-separated list of names, keeps those alone."""
    raws = {name: os.path.join(data, name, name + ".raw") for name in REAL}
    raws = {k: v for k, v in raws.items() if os.path.exists(v)}
    for edge in edges:
        for kind in ("sparse", "turbulence"):
            name = f"{kind}{edge}_float32"
            raws[name] = os.path.join(tmp, name + ".raw")
            if only and name not in only.split(","):
                continue
            e = str(edge)
            subprocess.run([f"{bin_dir}/bt-synth", "-o", raws[name], "--dims", e, e, e, "--kind", kind, "--type", "float32"],
                           check=True, capture_output=True)
    if only:
        raws = {k: v for k, v in raws.items() if k in set(only.split(","))}
    return raws


def add_matrix_args(ap):
    """The options every matrix benchmark takes: binaries, data, rounds, frame size, the
    synthetic volumes' edge and a filter by name."""
    ap.add_argument("--bin", default="build/bin")
    ap.add_argument("--data", default="../shared/data")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--repeat", type=int, default=2, help="frames per process (bt-render --repeat)")
    ap.add_argument("--width", type=int, default=1024)
    ap.add_argument("--height", type=int, default=768)
    ap.add_argument("--edge", type=int, default=256)
    ap.add_argument("--only", default="", help="comma-separated volume names to keep")
