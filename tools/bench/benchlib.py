# SPDX-License-Identifier: Apache-2.0
"""What the Python benchmarks share: the git revision they measured and their CSV output."""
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
