#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# bt-render's options end to end (camera, background, stats, modes, crop, step, LOD) and its
# one-line errors for bad input; each option checked against the image it must change or keep.
. "$(dirname "$0")/cli_common.sh"
check "unknown option" 'one_line_error 2 "not expected" "$bin/bt-render" "$tmp/f.btf" -o "$tmp/x.png" --wat'
echo '{"camera": {"fov_y": 500}}' > "$tmp/bad.json"
check "bad scene" 'one_line_error 1 "fov_y" "$bin/bt-render" "$tmp/f.btf" -o "$tmp/x.png" --scene "$tmp/bad.json"'
check "bad image type" 'one_line_error 1 "unknown image type" "$bin/bt-render" "$tmp/f.btf" -o "$tmp/x.tga" --size 8'
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/rep.exr" --scene "$tmp/s.json" --preload --repeat 2 >"$tmp/rep.log"
check "--repeat times the frame again, same image" 'grep -q "repeated 2 frames: median [0-9.]* ms" "$tmp/rep.log" && "$bin/bt-compare" "$tmp/pre.exr" "$tmp/rep.exr" -t 0 >/dev/null'
check "--repeat needs a finished frame" 'one_line_error 1 "use --preload" "$bin/bt-render" "$tmp/f.btf" -o "$tmp/x.png" --scene "$tmp/s.json" --repeat 2'
check "no partial image left" '! ls "$tmp" | grep -q "x\."'
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/small.png" --size 8 >/dev/null
check "compare size mismatch" 'one_line_error 1 "differ in size" "$bin/bt-compare" "$tmp/a.exr" "$tmp/small.png"'
check "missing forest" 'one_line_error 1 "no such file" "$bin/bt-render" "$tmp/none.btf/" -o "$tmp/x.png"'
check "impossible budget" 'one_line_error 1 "cannot hold the" "$bin/bt-render" "$tmp/f.btf" -o "$tmp/x.png" --budget 100'
check "bad budget" 'one_line_error 1 "not a size" "$bin/bt-render" "$tmp/f.btf" -o "$tmp/x.png" --budget lots'
check "unknown strategy" 'one_line_error 2 "strategy" "$bin/bt-render" "$tmp/f.btf" -o "$tmp/x.png" --strategy random'
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/uc.exr" --scene "$tmp/s.json" --until-converged >"$tmp/uc.log"
check "--until-converged converges to the preloaded image" 'grep -q "; converged" "$tmp/uc.log" && "$bin/bt-compare" "$tmp/pre.exr" "$tmp/uc.exr" -t 0 >/dev/null'
check "--until-converged with --frames is a usage error" 'one_line_error 2 "excludes" "$bin/bt-render" "$tmp/f.btf" -o "$tmp/x.png" --until-converged --frames 2'
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/preset.png" --tf perceptual --size 24 >/dev/null
check "a bundled preset by name" '[ -s "$tmp/preset.png" ]'
check "unknown preset lists the presets" 'one_line_error 1 "presets: ct-bone-skin" "$bin/bt-render" "$tmp/f.btf" -o "$tmp/x.png" --tf nosuch'
check "bad orbit count" 'one_line_error 2 "orbit" "$bin/bt-render" "$tmp/f.btf" -o "$tmp/x.png" --orbit 0'
# Camera and background as options: --eye/--center/--up/--fov over a scene equal a scene file with
# that camera; a background everywhere the rays miss, as the CPU reference draws it.
python3 - "$tmp/s.json" "$tmp/cam.json" <<'EOF'
import json, sys
s = json.load(open(sys.argv[1]))
c = s["camera"]
c["eye"] = [c["center"][0] + 60.0, c["center"][1] - 70.0, c["center"][2] + 40.0]
c["up"] = [0.0, 0.0, 1.0]
c["fov_y"] = 33.0
json.dump(s, open(sys.argv[2], "w"))
print(" ".join(str(v) for v in c["eye"] + c["center"]), file=open(sys.argv[2] + ".args", "w"))
EOF
read -r ex ey ez cx cy cz <"$tmp/cam.json.args"
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/cam.exr" --scene "$tmp/cam.json" --preload >/dev/null
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/camopt.exr" --scene "$tmp/s.json" --eye "$ex" "$ey" "$ez" --center "$cx" "$cy" "$cz" --up 0 0 1 --fov 33 --preload >/dev/null
check "camera options equal a scene file with that camera" '"$bin/bt-compare" "$tmp/cam.exr" "$tmp/camopt.exr" -t 0 >/dev/null && ! "$bin/bt-compare" "$tmp/cam.exr" "$tmp/pre.exr" -t 2e-3 >/dev/null'
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/away.png" --size 16 --eye 1000 1000 1000 --center 2000 2000 2000 --up 0 0 1 --preload >/dev/null
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/bg.png" --size 16 --eye 1000 1000 1000 --center 2000 2000 2000 --up 0 0 1 --background 0.25 0.5 0.75 --preload >/dev/null
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/bgcpu.png" --size 16 --eye 1000 1000 1000 --center 2000 2000 2000 --up 0 0 1 --background 0.25 0.5 0.75 --cpu >/dev/null
check "--background fills every pixel a ray misses, as the reference does" '[ "$(python3 "$(dirname "$0")/png_regions.py" "$tmp/away.png" "$tmp/bg.png" 0 0 0 0)" = "0 256" ] && "$bin/bt-compare" "$tmp/bg.png" "$tmp/bgcpu.png" -t 0 >/dev/null'
check "--background out of range" 'one_line_error 1 "background: components must lie in" "$bin/bt-render" "$tmp/f.btf" -o "$tmp/x.png" --background 0 2 0'
check "--eye equal to --center" 'one_line_error 1 "must differ" "$bin/bt-render" "$tmp/f.btf" -o "$tmp/x.png" --eye 1 2 3 --center 1 2 3'
check "--up along the view" 'one_line_error 1 "parallel" "$bin/bt-render" "$tmp/f.btf" -o "$tmp/x.png" --eye 0 0 0 --center 0 0 5 --up 0 0 1'
# --stats FILE.csv: one row per streamed frame, the last one converged.
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/sc.exr" --scene "$tmp/s.json" --stats "$tmp/stats.csv" >"$tmp/sc.log"
check "--stats FILE writes a row per frame" '[ "$(head -1 "$tmp/stats.csv" | cut -d, -f1-5)" = "view,frame,seconds,render_ms,resident" ] && [ $(($(wc -l <"$tmp/stats.csv") - 1)) -eq "$(grep -c "^frame " "$tmp/sc.log")" ] && [ "$(tail -1 "$tmp/stats.csv" | cut -d, -f16)" = 1 ]'
# The first frame creates its pipeline, and says how long that took of its render_ms.
check "--stats FILE: pipeline_ms of the first frame, within its render_ms" 'awk -F, "NR == 1 { ok = \$17 == \"pipeline_ms\" } NR == 2 { ok = ok && \$17 > 0 && \$17 <= \$4 } END { exit !ok }" "$tmp/stats.csv"'
check "--stats FILE must be .csv" 'one_line_error 1 "writes a .csv file" "$bin/bt-render" "$tmp/f.btf" -o "$tmp/x.png" --stats "$tmp/st.txt"'
check "--stats FILE with the CPU reference" 'one_line_error 1 "needs a streamed forest" "$bin/bt-render" "$tmp/f.btf" -o "$tmp/x.png" --cpu --stats "$tmp/s2.csv" && [ ! -e "$tmp/s2.csv" ] && [ ! -e "$tmp/x.png" ]'
# Render modes and cropping: options reach the renderer, a saved scene keeps them, bad values fail.
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/mip.exr" --scene "$tmp/s.json" --mode mip --preload --save-scene "$tmp/mip.json" >/dev/null
check "MIP differs from DVR" '! "$bin/bt-compare" "$tmp/pre.exr" "$tmp/mip.exr" -t 2e-3 >/dev/null'
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/mip2.exr" --scene "$tmp/mip.json" --preload >/dev/null
check "a saved MIP scene re-renders the same image" 'grep -q "\"mode\": \"mip\"" "$tmp/mip.json" && "$bin/bt-compare" "$tmp/mip.exr" "$tmp/mip2.exr" -t 0 >/dev/null'
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/iso.exr" --scene "$tmp/s.json" --mode iso --iso 1.2 --preload >/dev/null
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/isocpu.exr" --scene "$tmp/s.json" --mode iso --iso 1.2 --cpu >/dev/null
check "isosurface: shader equals the CPU reference" '"$bin/bt-compare" "$tmp/iso.exr" "$tmp/isocpu.exr" -t 2e-3 >/dev/null'
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/crop.exr" --scene "$tmp/s.json" --crop 0 0 0 45 45 38 --preload --save-scene "$tmp/crop.json" >/dev/null
# World coordinates on a forest with anisotropic spacing and an origin: voxel (x,y,z) is at
# (10 + 0.5x, -5 + y, 3 + 2z).
"$bin/bt-build" "$raw" -o "$tmp/g.btf" -q --spacing 0.5 1 2 --origin 10 -5 3
"$bin/bt-render" "$tmp/g.btf" -o "$tmp/cropv.exr" --size 40 --crop 4 6 8 30 40 60 --preload >/dev/null
"$bin/bt-render" "$tmp/g.btf" -o "$tmp/cropw.exr" --size 40 --crop-world 12 1 19 25 35 123 --preload >/dev/null
"$bin/bt-render" "$tmp/g.btf" -o "$tmp/cropn.exr" --size 40 --preload >/dev/null
check "crop differs from the whole" '! "$bin/bt-compare" "$tmp/pre.exr" "$tmp/crop.exr" -t 2e-3 >/dev/null'
check "--crop-world equals the same box in voxels" '"$bin/bt-compare" "$tmp/cropv.exr" "$tmp/cropw.exr" -t 2e-3 >/dev/null && ! "$bin/bt-compare" "$tmp/cropv.exr" "$tmp/cropn.exr" -t 2e-3 >/dev/null'
check "a saved scene keeps the crop box" 'grep -q "\"crop\"" "$tmp/crop.json"'
check "unknown mode" 'one_line_error 2 "mode" "$bin/bt-render" "$tmp/f.btf" -o "$tmp/x.png" --mode xray'
check "crop needs 6 numbers" 'one_line_error 2 "crop" "$bin/bt-render" "$tmp/f.btf" -o "$tmp/x.png" --crop 1 2 3'
check "--crop-invert without a box" 'one_line_error 1 "needs --crop" "$bin/bt-render" "$tmp/f.btf" -o "$tmp/x.png" --crop-invert'
check "zero step is a usage error" 'one_line_error 2 "step must be a positive number" "$bin/bt-render" "$tmp/f.btf" -o "$tmp/x.png" --step 0'
check "NaN step is a usage error" 'one_line_error 2 "step must be a positive number" "$bin/bt-render" "$tmp/f.btf" -o "$tmp/x.png" --step nan'
check "negative LOD is a usage error" 'one_line_error 2 "lod-pixels" "$bin/bt-render" "$tmp/f.btf" -o "$tmp/x.png" --lod-pixels -3'
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/huge_step.exr" --size 16 --step 1000 --preload >/dev/null
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/huge_step_cpu.exr" --size 16 --step 1000 --cpu >/dev/null
check "a step longer than the volume renders and matches the reference" '"$bin/bt-compare" "$tmp/huge_step.exr" "$tmp/huge_step_cpu.exr" -t 2e-3 >/dev/null'
# --gradient reaches both renderers and a saved scene; the kinds give different images.
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/ga.exr" --size 40 --gradient analytic --preload --save-scene "$tmp/ga.json" >/dev/null
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/gac.exr" --size 40 --gradient analytic --cpu >/dev/null
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/gc.exr" --size 40 --preload >/dev/null
check "--gradient analytic: shader equals the CPU reference" '"$bin/bt-compare" "$tmp/ga.exr" "$tmp/gac.exr" -t 2e-3 >/dev/null'
check "--gradient analytic differs from central differences" '! "$bin/bt-compare" "$tmp/ga.exr" "$tmp/gc.exr" -t 2e-3 >/dev/null'
check "a saved scene keeps the gradient" 'grep -q "\"gradient\": \"analytic\"" "$tmp/ga.json"'
check "unknown gradient" 'one_line_error 2 "gradient" "$bin/bt-render" "$tmp/f.btf" -o "$tmp/x.png" --gradient sobel'
sed 's/"analytic"/"sobel"/' "$tmp/ga.json" >"$tmp/gbad.json"
check "a scene with an unknown gradient names the file" 'one_line_error 1 "gbad.json.*gradient .sobel. is not central" "$bin/bt-render" "$tmp/f.btf" -o "$tmp/x.png" --scene "$tmp/gbad.json"'
# --adaptive reaches both renderers and a saved scene, and changes the image.
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/ad.exr" --size 40 --adaptive 0.3 --preload --save-scene "$tmp/ad.json" >/dev/null
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/adc.exr" --size 40 --adaptive 0.3 --cpu >/dev/null
check "--adaptive: shader equals the CPU reference" '"$bin/bt-compare" "$tmp/ad.exr" "$tmp/adc.exr" -t 2e-3 >/dev/null'
check "--adaptive 0.3 differs from the fixed step" '! "$bin/bt-compare" "$tmp/ad.exr" "$tmp/gc.exr" -t 2e-3 >/dev/null'
check "a saved scene keeps the tolerance" 'grep -q "\"adaptive\": 0.3" "$tmp/ad.json"'
for bad in -0.1 1 nan abc; do
  check "--adaptive $bad is a usage error" 'one_line_error 2 "adaptive" "$bin/bt-render" "$tmp/f.btf" -o "$tmp/x.png" --adaptive '"$bad"
done
sed 's/"adaptive": 0.3[0-9]*/"adaptive": 2.5/' "$tmp/ad.json" >"$tmp/adbad.json"
check "a scene with a tolerance out of range names the file" 'one_line_error 1 "adbad.json.*adaptive must be a tolerance" "$bin/bt-render" "$tmp/f.btf" -o "$tmp/x.png" --scene "$tmp/adbad.json"'
# The level step is on by default: the roots-only first frame differs from --fixed-step's, and a
# stream converges to the same image either way (a complete pool has no stand-ins).
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/ls1.exr" --size 40 --frames 1 >/dev/null
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/fs1.exr" --size 40 --frames 1 --fixed-step --save-scene "$tmp/fs.json" >/dev/null
check "the first frame steps its stand-ins at their own size by default" '! "$bin/bt-compare" "$tmp/ls1.exr" "$tmp/fs1.exr" -t 2e-3 >/dev/null'
check "a saved scene keeps --fixed-step" 'grep -q "\"level_step\": false" "$tmp/fs.json"'
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/lsc.exr" --size 40 --until-converged >/dev/null
"$bin/bt-render" "$tmp/f.btf" -o "$tmp/fsc.exr" --size 40 --until-converged --fixed-step >/dev/null
check "with and without the level step a stream converges to the same image" '"$bin/bt-compare" "$tmp/lsc.exr" "$tmp/fsc.exr" -t 0 >/dev/null'
check "--fixed-step and --level-step together are a usage error" 'one_line_error 2 "fixed-step" "$bin/bt-render" "$tmp/f.btf" -o "$tmp/x.png" --fixed-step --level-step'
finish
