#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# The tools end to end on the bundled sample: build, validate, extract, byte-compare with the input.
set -eu
bin=$1 raw=$2
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for n in 2 4 8 16; do
  "$bin/bt-build" "$raw" -o "$tmp/f$n.btf" -N "$n" -q
  "$bin/bt-info" "$tmp/f$n.btf" --validate | grep -q "validate   OK"
  "$bin/bt-extract" "$tmp/f$n.btf" -o "$tmp/x$n.raw" >/dev/null
  cmp "$raw" "$tmp/x$n.raw"
done
# Coarser levels have the expected dims: 46x46x78 with N=4, D=3: level 0 cells are 16 voxels,
# level 1 cells 4 voxels.
"$bin/bt-build" "$raw" -o "$tmp/c.btf" -N 4 -D 3 -q
for spec in "0 3,3,5" "1 12,12,20"; do
  set -- $spec
  "$bin/bt-extract" "$tmp/c.btf" -o "$tmp/c$1.raw" --level "$1" >/dev/null
  python3 -c "import json,sys; d=json.load(open('$tmp/c$1.json'))['dims']; sys.exit(0 if d==[$2] else 1)"
done
# The NAME_XxYxZ_TYPE.raw convention: no sidecar needed, the same forest as with it; a name
# whose dims disagree with the file's size is refused with the file named.
cp "$raw" "$tmp/water_46x46x78_float32.raw"
"$bin/bt-build" "$tmp/water_46x46x78_float32.raw" -o "$tmp/named.btf" -N 4 | grep -q "46 x 46 x 78 float32, raw from the file name"
"$bin/bt-extract" "$tmp/named.btf" -o "$tmp/named_x.raw" >/dev/null
cmp "$raw" "$tmp/named_x.raw"
"$bin/bt-render" "$tmp/water_46x46x78_float32.raw" -o "$tmp/named_dense.exr" --size 16 >/dev/null
cp "$raw" "$tmp/water_46x46x77_float32.raw"
if "$bin/bt-build" "$tmp/water_46x46x77_float32.raw" -o "$tmp/bad.btf" -q 2>"$tmp/err"; then echo "FAIL: wrong dims in the name accepted"; exit 1; fi
grep -q "water_46x46x77_float32.raw" "$tmp/err"
cp "$raw" "$tmp/plain.raw"
if "$bin/bt-build" "$tmp/plain.raw" -o "$tmp/bad2.btf" -q 2>"$tmp/err2"; then echo "FAIL: no dims accepted"; exit 1; fi
grep -q "NAME_XxYxZ_TYPE.raw" "$tmp/err2"
echo "2 passed, 0 failed"
