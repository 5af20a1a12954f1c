#!/usr/bin/env bash
# The main job on the bundled sample: install what is missing, build, build the forest, validate
# it, reconstruct it and compare with the input, and print the timings.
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
"$bin/bt-extract" "$out/sample.btf" -o "$out/sample_reconstructed.raw"
t2=$(date +%s.%N)
cmp "$raw" "$out/sample_reconstructed.raw" && echo "round trip: reconstruction equals the input byte for byte"
python3 -c "print(f'timings: build {float($t1)-float($t0):.3f} s, validate + extract {float($t2)-float($t1):.3f} s')"
echo "outputs in $out/"
