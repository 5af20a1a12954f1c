#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The main job on the bundled sample: install what is missing, build, build the forest, validate
# it, render it through Vulkan (lavapipe) to PNG and EXR, streaming bricks from the roots (one
# line of statistics per frame), check that against the CPU reference
# and the reference against the dense volume, and print the timings.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/deps.sh
scripts/build.sh release
bin=build/bin
raw=assets/volumes/md_water_density_nachr.raw
out=${OUT:-out}
mkdir -p "$out"
t0=$(date +%s.%N)
"$bin/bt-build" "$raw" -o "$out/sample.btf" --force
t1=$(date +%s.%N)
"$bin/bt-info" "$out/sample.btf" --validate --no-histogram
t2=$(date +%s.%N)
"$bin/bt-render" "$out/sample.btf" -o "$out/sample.png" --tf assets/tf/water_density.json --size 512 --save-scene "$out/sample_scene.json"
# Streams from the roots (metadata and one root brick), frame by frame, until converged.
"$bin/bt-render" "$out/sample.btf" -o "$out/sample.exr" --scene "$out/sample_scene.json" --stats
t3=$(date +%s.%N)
"$bin/bt-render" "$out/sample.btf" -o "$out/sample_cpu.exr" --scene "$out/sample_scene.json" --cpu
t4=$(date +%s.%N)
"$bin/bt-render" "$raw" -o "$out/sample_dense.exr" --scene "$out/sample_scene.json" --cpu
# Tolerance: tests/tolerance.h (fused multiply-adds and GLSL transcendental approximations).
"$bin/bt-compare" "$out/sample.exr" "$out/sample_cpu.exr" -t 2e-3 | tail -1
"$bin/bt-compare" "$out/sample.exr" "$out/sample_cpu.exr" -t 2e-3 >/dev/null \
  && echo "check: the Vulkan render matches the CPU reference within 2e-3 on every pixel"
"$bin/bt-compare" "$out/sample_cpu.exr" "$out/sample_dense.exr" >/dev/null \
  && echo "check: the lossless bricktree render equals the dense render, every pixel"
python3 -c "print(f'timings: build {float($t1)-float($t0):.3f} s, validate {float($t2)-float($t1):.3f} s, Vulkan PNG + EXR {float($t3)-float($t2):.3f} s, CPU reference EXR {float($t4)-float($t3):.3f} s')"
echo "image: $out/sample.png (scene to re-render it: $out/sample_scene.json)"
