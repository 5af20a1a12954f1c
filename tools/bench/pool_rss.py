#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Peak resident memory while streaming into a pool of a fixed budget (the target: pool +
metadata + a small constant). Each run is its own process of the same bt-render, measured by
wait4's ru_maxrss:
  constant   the sample forest (one tree), one frame: Vulkan, LLVM, the pipeline, the tools
  opened     the big forest, one frame: + its metadata and one root per tree
  converged  the big forest streamed until nothing is pending, with --budget
Reports the pool's budget and allocation, the bytes of bricks resident at the end, and the host
memory per resident brick beyond the constant and the metadata. Writes CSV (BENCH.md)."""
import argparse
import csv
import os
import re
import subprocess
import sys
import tempfile


def run(cmd):
    p = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    out = p.stdout.read()
    _, status, ru = os.wait4(p.pid, 0)
    if os.waitstatus_to_exitcode(status) != 0:
        sys.exit(f"pool_rss: {' '.join(cmd)} failed:\n{out}")
    return out, ru.ru_maxrss / 1024.0  # KiB -> MiB


def last_stats(out):
    rows = re.findall(r"resident (\d+) \(([\d.]+) MiB of a ([\d.]+) MiB pool\)", out)
    if not rows:
        sys.exit("pool_rss: no --stats lines in bt-render's output")
    r, res_mib, pool_mib = rows[-1]
    return int(r), float(res_mib), float(pool_mib), len(rows)


def dir_bytes(d, suffix):
    return sum(os.path.getsize(os.path.join(d, f)) for f in os.listdir(d) if f.endswith(suffix))


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--bin", default="build/bin")
    ap.add_argument("--big", default="out/bench-data/turb2048c_uint8.btf")
    ap.add_argument("--raw", default="assets/volumes/md_water_density_nachr.raw", help="for the one-tree forest")
    ap.add_argument("--budget", default="1G")
    ap.add_argument("--size", type=int, default=64)
    ap.add_argument("--csv", default="out/bench/pool_rss.csv")
    a = ap.parse_args()
    if not os.path.isdir(a.big):
        sys.exit(f"pool_rss: {a.big} not found (tools/bench/first_frame.py --big makes it)")
    os.makedirs(os.path.dirname(a.csv) or ".", exist_ok=True)
    render = [f"{a.bin}/bt-render", "--size", str(a.size), "--stats", "--budget", a.budget]
    with tempfile.TemporaryDirectory() as tmp:
        small = os.path.join(tmp, "one_tree.btf")
        subprocess.run([f"{a.bin}/bt-build", a.raw, "-o", small, "-q"], check=True)
        _, rss_const = run(render + [small, "-o", os.path.join(tmp, "c.png"), "--frames", "1"])
        _, rss_open = run(render + [a.big, "-o", os.path.join(tmp, "o.png"), "--frames", "1"])
        out, rss_conv = run(render + [a.big, "-o", os.path.join(tmp, "v.png"), "--until-converged"])
    resident, res_mib, pool_mib, frames = last_stats(out)
    converged = "converged" in out.splitlines()[-1]
    meta_mib = dir_bytes(a.big, ".json") / 2**20
    budget_mib = float(re.match(r"([\d.]+)", a.budget).group(1)) * {"K": 2**-10, "M": 1, "G": 1024}.get(a.budget[-1].upper(), 2**-20)
    host_per_brick = (rss_conv - rss_open - res_mib) * 2**20 / max(resident, 1)
    row = {"forest": os.path.basename(a.big), "budget_MiB": round(budget_mib, 1), "pool_MiB": pool_mib, "size": a.size,
           "frames": frames, "converged": int(converged), "resident_bricks": resident, "resident_values_MiB": res_mib,
           "metadata_MiB": round(meta_mib, 1), "rss_constant_MiB": round(rss_const, 1), "rss_opened_MiB": round(rss_open, 1),
           "rss_converged_MiB": round(rss_conv, 1),
           "bound_MiB": round(budget_mib + meta_mib + rss_const, 1), "within_bound": int(rss_conv <= budget_mib + meta_mib + rss_const),
           "other_bytes_per_resident_brick": round(host_per_brick, 1)}
    rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip() or "unknown"
    row["rev"] = rev
    row["machine"] = f"{os.uname().nodename} {os.cpu_count()} cores"
    with open(a.csv + ".partial", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(row.keys()))
        w.writeheader()
        w.writerow(row)
    os.replace(a.csv + ".partial", a.csv)
    print(f"{row['forest']}, budget {a.budget} (pool {pool_mib:.0f} MiB allocated), {a.size}x{a.size}: "
          f"{'converged' if converged else 'not converged'} after {frames} frames with {resident} bricks resident ({res_mib:.1f} MiB of values)")
    print(f"peak RSS: constant {rss_const:.0f} MiB, opened {rss_open:.0f} MiB, converged {rss_conv:.0f} MiB; "
          f"bound budget + metadata ({meta_mib:.1f} MiB) + constant = {row['bound_MiB']:.0f} MiB: {'within' if row['within_bound'] else 'over'}")
    print(f"beyond values, per resident brick: {host_per_brick:.0f} bytes (child-table pages of inner nodes and host bookkeeping)")
    print(f"csv: {a.csv}")


if __name__ == "__main__":
    main()
