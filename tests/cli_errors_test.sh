#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Bad input to the tools: a non-zero exit, one line on stderr that names the problem, no crash,
# and nothing left behind that looks like a forest.
set -u
bin=$1
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fails=0; passes=0
# expect CODE PATTERN CMD...: exit code CODE and a single stderr line matching PATTERN
expect() {
  local code=$1 pat=$2; shift 2
  "$@" >"$tmp/out" 2>"$tmp/err"
  local rc=$? lines
  lines=$(grep -c . "$tmp/err")
  if [ "$rc" -ne "$code" ] || [ "$lines" -ne 1 ] || ! grep -q -- "$pat" "$tmp/err"; then
    echo "FAIL: $* -> rc=$rc (want $code), stderr ($lines lines):"; cat "$tmp/err"; fails=$((fails+1))
  else
    passes=$((passes+1))
  fi
}
"$bin/bt-synth" -o "$tmp/v.raw" --dims 40 30 20 --type float32 >/dev/null
expect 2 "not expected" "$bin/bt-build" "$tmp/v.raw" -o "$tmp/f.btf" --frobnicate
expect 1 "does not match dims 40x30x21" "$bin/bt-build" "$tmp/v.raw" -o "$tmp/f.btf" --dims 40 30 21 --type float32 -q
expect 1 "unknown type 'float17'" "$bin/bt-build" "$tmp/v.raw" -o "$tmp/f.btf" --dims 40 30 20 --type float17 -q
expect 1 "brick size 5 is not one of" "$bin/bt-build" "$tmp/v.raw" -o "$tmp/f.btf" -N 5 -q
expect 1 "no such file" "$bin/bt-build" "$tmp/nothing.raw" -o "$tmp/f.btf" -q
cp "$tmp/v.raw" "$tmp/bare.raw"
expect 1 "dims and type unknown" "$bin/bt-build" "$tmp/bare.raw" -o "$tmp/f.btf" -q
expect 1 "memory bound" "$bin/bt-build" "$tmp/v.raw" -o "$tmp/f.btf" --memory 100K -q
expect 1 "unknown unit" "$bin/bt-build" "$tmp/v.raw" -o "$tmp/f.btf" --memory 3X -q
# A write failure (file size limit, like a full disk) must not leave a forest behind.
( ulimit -f 50; "$bin/bt-build" "$tmp/v.raw" -o "$tmp/f.btf" -q ) >"$tmp/out" 2>"$tmp/err"
if [ $? -eq 0 ] || ! grep -q "write failed" "$tmp/err" || [ -e "$tmp/f.btf" ] || ls "$tmp" | grep -q partial; then
  echo "FAIL: write failure handling"; cat "$tmp/err"; fails=$((fails+1)); else passes=$((passes+1)); fi
expect 1 "forest.json: cannot open" "$bin/bt-info" "$tmp/nothing.btf"
"$bin/bt-build" "$tmp/v.raw" -o "$tmp/f.btf" -q || { echo "FAIL: build"; fails=$((fails+1)); }
expect 1 "already exists" "$bin/bt-build" "$tmp/v.raw" -o "$tmp/f.btf" -q
expect 1 "--level 9" "$bin/bt-extract" "$tmp/f.btf" -o "$tmp/x.raw" --level 9
expect 1 "region" "$bin/bt-extract" "$tmp/f.btf" -o "$tmp/x.raw" --region 0 0 0 50 10 10
expect 1 "unknown kind" "$bin/bt-synth" -o "$tmp/y.raw" --dims 4 4 4 --kind weird
# OpenImageIO and HDF5 live in the formats module (core/module.h), loaded only for EXR, TIFF and
# HDF5: no tool may need them at start (their ~250 libraries cost 0.2-0.4 s before main()).
for t in bt-render bt-build bt-info bt-compare bt-extract bt-synth bt-view; do
  [ -x "$bin/$t" ] || continue
  if readelf -d "$bin/$t" | grep NEEDED | grep -q -i -E "OpenImageIO|hdf5"; then
    echo "FAIL: $t links OpenImageIO or HDF5 directly"; fails=$((fails+1)); else passes=$((passes+1)); fi
done
# Without the module, an EXR is a clear error and nothing is left behind; PNG needs no module.
mkdir -p "$tmp/nomodule"
expect 1 "needs the formats module" env BT_MODULE_DIR="$tmp/nomodule" "$bin/bt-render" "$tmp/f.btf" -o "$tmp/m.exr" --size 8
if ls -A "$tmp" | grep -q -E "^m\.exr|partial|tmp-"; then echo "FAIL: an EXR without the module left a file"; fails=$((fails+1)); else passes=$((passes+1)); fi
if BT_MODULE_DIR="$tmp/nomodule" "$bin/bt-render" "$tmp/f.btf" -o "$tmp/m.png" --size 8 >/dev/null 2>"$tmp/err" && [ -s "$tmp/m.png" ]; then
  passes=$((passes+1)); else echo "FAIL: PNG without the module"; cat "$tmp/err"; fails=$((fails+1)); fi
# Corrupt a level block: --validate must say so and exit 1.
python3 - "$tmp/f.btf/tree_000000.bin" <<'PY'
import sys; p=sys.argv[1]; b=bytearray(open(p,'rb').read()); b[len(b)//2]^=0xff; open(p,'wb').write(b)
PY
"$bin/bt-info" "$tmp/f.btf" --validate >"$tmp/out" 2>&1
if [ $? -ne 1 ] || ! grep -q "checksum mismatch" "$tmp/out"; then echo "FAIL: validate"; cat "$tmp/out"; fails=$((fails+1)); else passes=$((passes+1)); fi
echo "$passes passed, $fails failed"
[ "$fails" -eq 0 ]
