#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
""""Model no more than a scene needs", measured (issue 6): bricks and bytes resident once streaming
has converged, for four views of one forest, against the whole forest. The views: the default
full view; a zoomed-in corner; a transfer function that hides all but the top 10% of the value
range; a zoomed-out view with level of detail (2 pixels). What streams in is exactly what the
rays' walks reach (tests/streaming_test.cpp LoadsExactlyTheBricksTheRaysReach checks that set),
so the fractions below are what each view costs. Prints a table, writes CSV."""
import argparse
import json
import os
import re
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import benchlib  # noqa: E402


def converged_stats(cmd):
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    last = [l for l in out.splitlines() if l.startswith("frame ")][-1]
    m = re.search(r"resident (\d+) \(([0-9.]+) MiB", last)
    frames = len([l for l in out.splitlines() if l.startswith("frame ")])
    return int(m.group(1)), float(m.group(2)), frames, "converged" in last


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--bin", default="build/bin")
    shared = os.path.join(os.path.dirname(__file__), "../../../shared/data/ct_head_invesalius/ct_head_invesalius.raw")
    ap.add_argument("--raw", default=shared if os.path.exists(shared) else "assets/volumes/md_water_density_nachr.raw")
    ap.add_argument("--size", type=int, default=128, help="image width and height")
    ap.add_argument("-N", type=int, default=4)
    ap.add_argument("--csv", default="out/bench/scene_needs.csv")
    a = ap.parse_args()
    rev = benchlib.git_rev()
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        forest = os.path.join(tmp, "f.btf")
        subprocess.run([f"{a.bin}/bt-build", a.raw, "-o", forest, "-q", "--no-fsync", "-N", str(a.N)], check=True)
        meta = json.load(open(os.path.join(forest, "forest.json")))
        total_bricks, total_mib = meta["num_value_bricks"], meta["tree_bytes"] / 2**20
        base = os.path.join(tmp, "base.json")
        out = os.path.join(tmp, "x.png")
        subprocess.run([f"{a.bin}/bt-render", forest, "-o", out, "--size", str(a.size), "--frames", "1", "--save-scene", base],
                       check=True, capture_output=True)
        s0 = json.load(open(base))
        cam = s0["camera"]
        eye, center = cam["eye"], cam["center"]
        dims = meta["dims"]
        scenes = {}
        scenes["full view"] = s0
        corner = json.loads(json.dumps(s0))
        c2 = [0.2 * d for d in dims]
        corner["camera"]["center"] = c2
        corner["camera"]["eye"] = [c2[i] + 0.3 * (eye[i] - center[i]) for i in range(3)]
        corner["camera"]["fov_y"] = 20.0
        scenes["zoomed-in corner"] = corner
        hide = json.loads(json.dumps(s0))
        lo, hi = meta["value_range"]
        hide["transfer_function"] = {"window": [lo + 0.9 * (hi - lo), hi], "rgba": [[1, 1, 1, 0], [1, 0.8, 0.3, 0.5]]}
        scenes["TF shows the top 10%"] = hide
        far = json.loads(json.dumps(s0))
        far["camera"]["eye"] = [center[i] + 4.0 * (eye[i] - center[i]) for i in range(3)]
        far["params"]["lod_pixels"] = 2.0
        scenes["zoomed out, LOD 2 px"] = far
        print(f"forest: {a.raw}, {dims[0]}x{dims[1]}x{dims[2]} N={a.N}: {total_bricks} value bricks, {total_mib:.1f} MiB")
        print(f"{'view':<22} {'bricks':>8} {'of all':>7} {'MiB':>8} {'of all':>7} {'frames':>6}")
        for name, sc in scenes.items():
            path = os.path.join(tmp, "scene.json")
            json.dump(sc, open(path, "w"))
            bricks, mib, frames, conv = converged_stats(
                [f"{a.bin}/bt-render", forest, "-o", out, "--scene", path, "--stats", "--until-converged"])
            print(f"{name:<22} {bricks:8d} {bricks / total_bricks:7.1%} {mib:8.2f} {mib / total_mib:7.1%} {frames:6d}"
                  + ("" if conv else "  (not converged)"))
            rows.append({"rev": rev, "volume": os.path.basename(a.raw), "N": a.N, "view": name, "resident_bricks": bricks,
                         "forest_bricks": total_bricks, "resident_mib": f"{mib:.3f}", "forest_mib": f"{total_mib:.3f}",
                         "frames": frames, "converged": int(conv)})
    benchlib.write_csv(a.csv, rows)
    return 0


if __name__ == "__main__":
    sys.exit(main())
