#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""bt-view under a virtual X display (started here): a scripted orbit (every frame moves the
camera, so the viewer renders at reduced resolution), then the camera stops and the view refines
to full resolution. Reports per volume, in one run: motion frames/s on screen and render time, the
resolution scale it settled on, one full-resolution still frame's time, their ratio, and the time
from the end of the motion to the first converged full-resolution frame (or 'not converged' at
--limit seconds). Writes CSV (BENCH.md)."""
import argparse
import csv
import os
import statistics
import subprocess
import sys
import tempfile

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from integrity_cost import cpu_model  # noqa: E402


def start_xvfb():
    # Xvfb picks a free display and writes its number to the pipe once it accepts connections.
    r, w = os.pipe()
    # -noreset: a bt-view that connects while the server resets after the last client left fails.
    p = subprocess.Popen(["Xvfb", "-displayfd", str(w), "-screen", "0", "1920x1200x24", "-nolisten", "tcp", "-noreset"], pass_fds=(w,),
                         stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    os.close(w)
    with os.fdopen(r) as f:
        n = f.readline().strip()
    if not n:
        p.kill()
        sys.exit("viewer_bench: Xvfb did not start")
    return p, f":{n}"


def run_view(a, display, forest, tf, tmp, label):
    script = os.path.join(tmp, "orbit.txt")
    with open(script, "w") as f:
        for _ in range(a.motion_frames):
            f.write(f"orbit {360.0 / a.motion_frames / 4:.3f} 0\n")
    bench = os.path.join(tmp, f"{label}.csv")
    cmd = [f"{a.bin}/bt-view", forest, "--size", str(a.width), "--height", str(a.height), "--script", script,
           "--accumulate", "0", "--screenshot", os.path.join(tmp, f"{label}.png"),
           "--screenshot-after", "1", "--quit", "--exit-after", str(a.limit), "--bench", bench]
    if tf:
        cmd += ["--tf", tf]
    if a.motion_ms:
        cmd += ["--motion-ms", str(a.motion_ms)]
    if a.budget:
        cmd += ["--budget", a.budget]
    env = dict(os.environ, DISPLAY=display)
    subprocess.run(cmd, check=True, env=env, stdout=subprocess.DEVNULL)
    rows = list(csv.DictReader(open(bench)))
    motion = [r for r in rows if r["moving"] == "1"]
    # The first motion frames size the resolution; measure the rest.
    steady = motion[len(motion) // 3:] or motion
    ms = [float(r["frame_ms"]) for r in steady]
    # What the user sees: frames on screen per second (intervals between shown motion frames,
    # presenting and the window thread included), besides the render time alone.
    t = [float(r["seconds"]) for r in steady]
    gaps = [b - a for a, b in zip(t, t[1:])]
    wall_fps = 1.0 / statistics.median(gaps) if gaps else float("nan")
    scale = statistics.median(float(r["scale"]) for r in steady)
    end_motion = float(motion[-1]["seconds"]) if motion else 0.0
    still = [r for r in rows if r["moving"] == "0" and float(r["scale"]) == 1.0]
    full_ms = statistics.median(float(r["frame_ms"]) for r in still) if still else float("nan")
    conv = [r for r in still if r["converged"] == "1"]
    converge_s = float(conv[0]["seconds"]) - end_motion if conv else None
    return {"volume": label, "width": a.width, "height": a.height, "motion_frames": len(motion),
            "motion_frame_ms": statistics.median(ms), "motion_fps": wall_fps, "motion_render_fps": 1000.0 / statistics.median(ms),
            "motion_scale": scale,
            "still_full_frame_ms": full_ms, "still_over_motion": full_ms / statistics.median(ms),
            "converge_after_motion_s": converge_s if converge_s is not None else "",
            "converged": int(converge_s is not None), "limit_s": a.limit}


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--bin", default="build/bin")
    ap.add_argument("--raw", default="assets/volumes/md_water_density_nachr.raw")
    ap.add_argument("--tf", default="assets/tf/water_density.json")
    ap.add_argument("--big", default="out/bench-data/turb2048c_uint8.btf", help="the 8 GiB forest ('' to leave it out)")
    ap.add_argument("--width", type=int, default=1024)
    ap.add_argument("--height", type=int, default=768)
    ap.add_argument("--motion-frames", type=int, default=30)
    ap.add_argument("--motion-ms", type=float, default=None, help="bt-view --motion-ms (default: bt-view's)")
    ap.add_argument("--limit", type=float, default=120, help="seconds per volume before giving up on convergence")
    ap.add_argument("--budget", default="", help="pool budget for both (default: bt-view's)")
    ap.add_argument("--csv", default="out/bench/viewer.csv")
    a = ap.parse_args()
    os.makedirs(os.path.dirname(a.csv) or ".", exist_ok=True)
    xvfb, display = start_xvfb()
    rows = []
    try:
        with tempfile.TemporaryDirectory() as tmp:
            forest = os.path.join(tmp, "sample.btf")
            subprocess.run([f"{a.bin}/bt-build", a.raw, "-o", forest, "-q"], check=True)
            rows.append(run_view(a, display, forest, a.tf, tmp, "sample"))
            if a.big:
                if os.path.isdir(a.big):
                    rows.append(run_view(a, display, a.big, "", tmp, os.path.basename(a.big).replace(".btf", "")))
                else:
                    print(f"viewer_bench: {a.big} not found (tools/bench/first_frame.py --big makes it); left out")
    finally:
        xvfb.kill()
    rev = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip() or "unknown"
    for r in rows:
        r["rev"] = rev
        r["machine"] = f"{cpu_model()}, {os.cpu_count()} cores"
    with open(a.csv + ".partial", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    os.replace(a.csv + ".partial", a.csv)
    for r in rows:
        conv = f"{r['converge_after_motion_s']:.1f} s" if r["converged"] else f"not converged in {a.limit:.0f} s"
        print(f"{r['volume']}: motion {r['motion_fps']:.1f} frames/s on screen ({r['motion_frame_ms']:.0f} ms to render one, "
              f"{r['motion_render_fps']:.1f} fps) at scale {r['motion_scale']:.2f}; "
              f"full-resolution frame {r['still_full_frame_ms']:.0f} ms ({r['still_over_motion']:.1f}x a motion frame); "
              f"converged {conv} after the motion stopped")
    print(f"CPU: {cpu_model()}, {os.cpu_count()} cores; rev {rev}; csv: {a.csv}")


if __name__ == "__main__":
    main()
