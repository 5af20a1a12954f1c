#!/usr/bin/python3
# SPDX-License-Identifier: Apache-2.0
"""Issue 9's yardstick on this machine: VTK's CPU ray caster (vtkFixedPointVolumeRayCastMapper) on the
scene bt-render renders, and bt-render's dense and bricktree shaders on it, alternated within one run
(BENCH.md). The scene (camera, transfer function, step, shading) is bt-render's, saved with
--save-scene; VTK gets the same camera, the TF's control points as its colour and opacity functions
(opacity per voxel of distance, as SEMANTICS.md's correction), the same sample distance and Phong
terms, and its default threads (--threads K: K VTK threads and LP_NUM_THREADS=K for lavapipe, to
see how each scales with cores). A frame is the median of --repeat renders after the first (VTK's
first pays for its setup, the shaders' for their compile). Prints ratios and writes CSV.
--knob 'NAME=ARGS' (repeatable) adds a bricktree row rendered with those bt-render options
(e.g. 'analytic, step 1=--gradient analytic --step 1'). With --errors, each row also gets its
error as issue 31 defines it: VTK's image at the scene's step against VTK's own at step / 4,
ours against our gold (bt-render --gold: CPU reference, step / 4, central differences); PSNR of
the 8-bit PNGs (tools/charts/image_error.py), the same measure on both sides.

Needs the Debian packages python3-vtk9 and xvfb (benchmark only: nothing in the render path uses
VTK); run with the system Python: xvfb-run -a /usr/bin/python3 tools/bench/vtk_compare.py."""
import argparse
import csv
import json
import os
import re
import statistics
import subprocess
import sys
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import benchlib  # noqa: E402


def vtk_frames(raw, meta, scene, repeat, png=None, threads=0):
    import vtk  # python3-vtk9

    dims = meta["dims"]
    types = {"uint8": vtk.VTK_UNSIGNED_CHAR, "uint16": vtk.VTK_UNSIGNED_SHORT, "int16": vtk.VTK_SHORT, "float32": vtk.VTK_FLOAT}
    reader = vtk.vtkImageReader2()
    reader.SetFileName(raw)
    reader.SetDataScalarType(types[meta["dtype"]])
    reader.SetDataByteOrderToLittleEndian()
    reader.FileLowerLeftOn()  # x fastest, then y, then z, as stored: no row flip
    reader.SetFileDimensionality(3)
    reader.SetDataExtent(0, dims[0] - 1, 0, dims[1] - 1, 0, dims[2] - 1)
    reader.SetDataSpacing(*meta.get("spacing", [1, 1, 1]))
    reader.SetNumberOfScalarComponents(1)
    reader.Update()

    tf = scene["transfer_function"]
    lo, hi = tf["window"]
    rgba = tf["rgba"]
    color, opacity = vtk.vtkColorTransferFunction(), vtk.vtkPiecewiseFunction()
    for i, (r, g, b, a) in enumerate(rgba):
        x = lo + (hi - lo) * i / (len(rgba) - 1)
        color.AddRGBPoint(x, r, g, b)
        opacity.AddPoint(x, a)
    color.SetClamping(1)
    opacity.SetClamping(1)
    prop = vtk.vtkVolumeProperty()
    prop.SetColor(color)
    prop.SetScalarOpacity(opacity)
    prop.SetScalarOpacityUnitDistance(1.0)
    prop.SetInterpolationTypeToLinear()
    sh = scene["params"]["shading"]
    if sh["enabled"]:
        prop.ShadeOn()
        prop.SetAmbient(sh["ambient"])
        prop.SetDiffuse(sh["diffuse"])
        prop.SetSpecular(sh["specular"])
        prop.SetSpecularPower(sh["shininess"])

    mapper = vtk.vtkFixedPointVolumeRayCastMapper()
    if threads:
        mapper.SetNumberOfThreads(threads)
    mapper.SetInputConnection(reader.GetOutputPort())
    mapper.SetAutoAdjustSampleDistances(0)
    mapper.SetLockSampleDistanceToInputSpacing(0)
    mapper.SetSampleDistance(scene["params"]["step"])
    mapper.SetInteractiveSampleDistance(scene["params"]["step"])
    volume = vtk.vtkVolume()
    volume.SetMapper(mapper)
    volume.SetProperty(prop)

    cam = scene["camera"]
    ren = vtk.vtkRenderer()
    ren.AddVolume(volume)
    ren.SetBackground(*scene["params"]["background"])
    c = ren.GetActiveCamera()
    c.SetPosition(*cam["eye"])
    c.SetFocalPoint(*cam["center"])
    c.SetViewUp(*cam["up"])
    c.SetViewAngle(cam["fov_y"])
    ren.ResetCameraClippingRange()
    win = vtk.vtkRenderWindow()
    win.SetOffScreenRendering(1)
    win.AddRenderer(ren)
    win.SetSize(cam["width"], cam["height"])
    win.Render()  # setup: the first frame
    times = []
    for _ in range(repeat):
        volume.Modified()
        t0 = time.perf_counter()
        win.Render()
        times.append(time.perf_counter() - t0)
    if png:  # to compare by eye with bt-render's
        grab = vtk.vtkWindowToImageFilter()
        grab.SetInput(win)
        grab.Update()
        wr = vtk.vtkPNGWriter()
        wr.SetFileName(png)
        wr.SetInputConnection(grab.GetOutputPort())
        wr.Write()
    return 1000 * statistics.median(times), mapper.GetNumberOfThreads()


def bt_frame(cmd, env=None):
    p = subprocess.run(cmd, check=True, capture_output=True, text=True, env=env)
    m = re.search(r"repeated \d+ frames: median ([0-9.]+) ms", p.stdout + p.stderr)
    if not m:
        sys.exit("vtk_compare: no frame time in the output of " + " ".join(cmd))
    return float(m.group(1))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--bin", default="build/bin")
    ap.add_argument("--raw", default="out/bench-data/turb256c_float32.raw", help="raw volume with its .json sidecar")
    ap.add_argument("--forest", help="its forest (default: RAW with .btf where it exists, else built into --out)")
    ap.add_argument("--size", default="1024x768")
    ap.add_argument("--tf", default="", help="transfer function for bt-render ('': its default for the volume)")
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--out", default="out/bench")
    ap.add_argument("--csv", default="out/bench/vtk_compare.csv")
    ap.add_argument("--threads", type=int, default=0, help="threads for VTK and for lavapipe (LP_NUM_THREADS); 0: their defaults")
    ap.add_argument("--knob", action="append", default=[], help="NAME=ARGS: a bricktree row with these bt-render options")
    ap.add_argument("--errors", action="store_true", help="PSNR of every row against its own reference (VTK: step / 4; ours: --gold)")
    a = ap.parse_args()
    if a.threads < 0:
        sys.exit(f"vtk_compare: --threads {a.threads}: must be 0 (defaults) or more")
    env = dict(os.environ, LP_NUM_THREADS=str(a.threads)) if a.threads else None
    os.makedirs(a.out, exist_ok=True)
    meta = json.load(open(os.path.splitext(a.raw)[0] + ".json"))
    # The forest beside the raw volume where there is one (out/bench-data), else built into --out.
    forest = a.forest or os.path.splitext(a.raw)[0] + ".btf"
    if not a.forest and not os.path.isdir(forest):
        forest = os.path.join(a.out, "vtk-compare.btf")
        subprocess.run([f"{a.bin}/bt-build", a.raw, "-o", forest, "-q", "--force"], check=True)
    w, h = a.size.split("x")
    scene_path = os.path.join(a.out, "vtk-compare-scene.json")
    tf = ["--tf", a.tf] if a.tf else []
    img = os.path.join(a.out, "vtk-compare.png")
    subprocess.run([f"{a.bin}/bt-render", a.raw, "-o", img, "--size", w, "--height", h, "--save-scene", scene_path, "--cpu"] + tf,
                   check=True, capture_output=True)
    scene = json.load(open(scene_path))
    configs = {
        "bricktree shader": [f"{a.bin}/bt-render", forest, "-o", img, "--scene", scene_path, "--preload", "--repeat", str(a.repeat)],
        "dense shader": [f"{a.bin}/bt-render", a.raw, "-o", img, "--scene", scene_path, "--repeat", str(a.repeat)],
    }
    images = {"bricktree shader": img, "dense shader": img}
    for knob in a.knob:
        name, _, args = knob.partition("=")
        if not name or not args:
            sys.exit(f"vtk_compare: --knob '{knob}': want NAME=ARGS")
        out = os.path.join(a.out, "vtk-compare-" + re.sub(r"[^A-Za-z0-9]+", "_", name) + ".png")
        configs["bricktree, " + name] = [f"{a.bin}/bt-render", forest, "-o", out, "--scene", scene_path, "--preload", "--repeat",
                                         str(a.repeat)] + args.split()
        images["bricktree, " + name] = out
    runs = {k: [] for k in ["vtk fixed-point ray cast"] + list(configs)}
    threads = 0
    for _ in range(a.reps):
        ms, threads = vtk_frames(a.raw, meta, scene, a.repeat, os.path.join(a.out, "vtk-compare-vtk.png"), a.threads)
        runs["vtk fixed-point ray cast"].append(ms)
        for k, cmd in configs.items():
            runs[k].append(bt_frame(cmd, env))
    med = {k: statistics.median(v) for k, v in runs.items()}
    psnr = {}
    if a.errors:
        charts_py = ".venv-charts/bin/python" if os.path.exists(".venv-charts/bin/python") else sys.executable
        err = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "charts", "image_error.py")

        def psnr_of(ref, got):
            out = subprocess.run([charts_py, err, ref, got], check=True, capture_output=True, text=True).stdout.strip().splitlines()[-1]
            return float(out.split(",")[1])

        fine = dict(scene, params=dict(scene["params"], step=scene["params"]["step"] / 4))
        vtk_fine = os.path.join(a.out, "vtk-compare-vtk-fine.png")
        vtk_frames(a.raw, meta, fine, 1, vtk_fine, a.threads)
        psnr["vtk fixed-point ray cast"] = psnr_of(vtk_fine, os.path.join(a.out, "vtk-compare-vtk.png"))
        gold = os.path.join(a.out, "vtk-compare-gold.png")
        subprocess.run([f"{a.bin}/bt-render", forest, "-o", gold, "--scene", scene_path, "--gold", "--cpu"], check=True, capture_output=True)
        for k, cmd in configs.items():
            if k == "dense shader":
                continue
            subprocess.run(cmd[:cmd.index("--repeat")] + cmd[cmd.index("--repeat") + 2:], check=True, capture_output=True, env=env)
            psnr[k] = psnr_of(gold, images[k])
    vtk_ms = med["vtk fixed-point ray cast"]
    rows = []
    for k, v in med.items():
        q = f"   PSNR {psnr[k]:6.2f} dB" if k in psnr else ""
        print(f"{a.size}  {k:34s} {v:8.1f} ms   vtk / this: {vtk_ms / v:5.2f}{q}")
        rows.append({"psnr_vs_own_reference": f"{psnr[k]:.2f}" if k in psnr else "", "git_rev": benchlib.git_rev(), "volume": a.raw, "size": a.size, "renderer": k, "ms": round(v, 1), "vtk_over_this": round(vtk_ms / v, 3),
                     "runs_ms": " ".join(f"{x:.1f}" for x in runs[k]), "vtk_threads": threads,
                     "lavapipe_threads": a.threads or os.environ.get("LP_NUM_THREADS", "default")})
    print(f"target: a frame <= 0.3 s and 3x faster than VTK's CPU ray caster; bricktree {med['bricktree shader'] / 1000:.3f} s, "
          f"{vtk_ms / med['bricktree shader']:.2f}x VTK ({threads} VTK threads)")
    with open(a.csv, "w", newline="") as f:
        wr = csv.DictWriter(f, fieldnames=list(rows[0]))
        wr.writeheader()
        wr.writerows(rows)
    print("CSV:", a.csv)


if __name__ == "__main__":
    main()
