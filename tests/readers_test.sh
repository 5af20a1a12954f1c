#!/usr/bin/env bash
# SPDX-License-Identifier: Apache-2.0
# Every input format against files written by independent libraries (tests/data/
# make_reader_inputs.py: pynrrd, SimpleITK, nibabel, tifffile, h5py): each builds a forest
# byte-identical to the one built from the same volume as raw + sidecar; malformed headers give
# one-line errors; a real NRRD/NIfTI from ../shared/data is read when present.
# Skipped (77) only when those Python libraries are missing (scripts/chart-deps.sh installs them).
set -u
bin=$1 gen=$2 venv_py=$3
py=python3
[ -x "$venv_py" ] && py=$venv_py
if ! "$py" -c "import nrrd, SimpleITK, nibabel, tifffile, h5py, numpy" 2>/dev/null; then
  echo "SKIP: pynrrd, SimpleITK, nibabel, tifffile or h5py missing (scripts/chart-deps.sh)"; exit 77
fi
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
fails=0; passes=0
ok() { passes=$((passes+1)); }
bad() { echo "FAIL: $*"; fails=$((fails+1)); }
"$py" "$gen" "$tmp" >/dev/null || { echo "FAIL: generating the inputs"; exit 1; }
build() { "$bin/bt-build" "$@" -N 4 --no-fsync 2>"$tmp/err"; }

build "$tmp/ref.raw" -o "$tmp/ref.btf" -q || bad "reference build"
# same INPUT SAID [extra bt-build options]: builds, says SAID, and equals the reference forest.
same() {
  local in=$1 said=$2 ref=${REF:-ref}; shift 2
  local out="$tmp/out_$((passes+fails)).btf"
  if ! build "$tmp/$in" -o "$out" "$@" >"$tmp/said"; then bad "$in: build failed: $(cat "$tmp/err")"; return; fi
  grep -q -- "$said" "$tmp/said" || { bad "$in: expected '$said' in: $(head -1 "$tmp/said")"; return; }
  if diff -r "$tmp/$ref.btf" "$out" >/dev/null; then ok; else bad "$in: forest differs from $ref.raw's"; fi
}
same raw.nrrd "23 x 17 x 11 int16, NRRD, raw; spacing 0.5 0.75 2, origin 1.5 -2 3"
same gzip.nrrd "NRRD, gzip"
same nrrd_detached.nhdr "NRRD, detached, raw"        # big-endian data file
same int8.nrrd "int8 -> int16"
same mhd_detached.mhd "MetaImage, detached"
same zlib.mha "MetaImage, one file, zlib"
same plain.nii "NIfTI-1;"
same gzip.nii.gz "NIfTI-1, gzip"
same int8.nii "NIfTI-1, int8 -> int16"
same big_endian.nii "NIfTI-1;"                      # header and data big-endian
same pages.tif "TIFF, 11 pages" --spacing 0.5 0.75 2 --origin 1.5 -2 3
same stack "TIFF stack of 11 files" --spacing 0.5 0.75 2 --origin 1.5 -2 3
same vol.h5:/scan/volume "HDF5 dataset /scan/volume; spacing 0.5 0.75 2, origin 1.5 -2 3"
# Scaled NIfTI equals nibabel's own reading of it; int32 widens to float64 exactly.
build "$tmp/scaled_ref.raw" -o "$tmp/scaled_ref.btf" -q || bad "scaled reference build"
REF=scaled_ref same scaled.nii "NIfTI-1, scaled, int16 -> float64"
build "$tmp/int32_ref.raw" -o "$tmp/int32_ref.btf" -q || bad "int32 reference build"
REF=int32_ref same int32.nii "int32 -> float64"
# The dense path of bt-render reads the formats too (and renders what the forest renders).
"$bin/bt-render" "$tmp/gzip.nii.gz" -o "$tmp/dense.png" --size 32 >/dev/null 2>"$tmp/err" && [ -s "$tmp/dense.png" ] && ok ||
  bad "bt-render of a .nii.gz: $(cat "$tmp/err")"

# Malformed inputs: exit 1, one line naming the file and the problem, no forest left behind.
expect() {
  local pat=$1 in=$2; shift 2
  "$bin/bt-build" "$in" -o "$tmp/bad.btf" -q "$@" >/dev/null 2>"$tmp/err"
  local rc=$? lines
  lines=$(grep -c . "$tmp/err")
  if [ $rc -ne 1 ] || [ "$lines" -ne 1 ] || ! grep -q -- "$pat" "$tmp/err" || [ -e "$tmp/bad.btf" ]; then
    bad "$in -> rc=$rc, want 1 and one line with '$pat': $(cat "$tmp/err")"
  else ok; fi
}
m=$tmp/m; mkdir -p "$m"
head -c 200 "$tmp/raw.nrrd" > "$m/cut_header.nrrd"
expect "cut_header.nrrd: NRRD header" "$m/cut_header.nrrd"
head -c 1000 "$tmp/raw.nrrd" > "$m/cut_data.nrrd"
expect "cut_data.nrrd: size 1000 bytes does not match dims 23x17x11 int16" "$m/cut_data.nrrd"
sed 's/^type: int16/type: complex/' "$tmp/raw.nrrd" > "$m/type.nrrd"
expect "NRRD type 'complex' is not supported" "$m/type.nrrd"
sed 's/^sizes: 23 17 11/sizes: 23 17/' "$tmp/raw.nrrd" > "$m/sizes.nrrd"
expect "'sizes' has 2 numbers, expected 3" "$m/sizes.nrrd"
sed 's/^encoding: raw/encoding: ascii/' "$tmp/raw.nrrd" > "$m/enc.nrrd"
expect "NRRD encoding 'ascii' is not supported" "$m/enc.nrrd"
head -c 900 "$tmp/gzip.nrrd" > "$m/cut.nrrd"
expect "cut.nrrd: compressed data ends after" "$m/cut.nrrd"
printf 'NOTNRRD\n' > "$m/fake.nrrd"
expect "not a NRRD file" "$m/fake.nrrd"
sed 's/^DimSize = 23 17 11/DimSize = 23 17 12/' "$tmp/mhd_detached.mhd" > "$tmp/wrong.mhd"
expect "does not match dims 23x17x12 int16" "$tmp/wrong.mhd"
sed 's/^ElementType = MET_SHORT/ElementType = MET_FLOAT4/' "$tmp/mhd_detached.mhd" > "$tmp/etype.mhd"
expect "ElementType 'MET_FLOAT4' is not supported" "$tmp/etype.mhd"
grep -v ElementDataFile "$tmp/mhd_detached.mhd" > "$m/nodata.mhd"
expect "no ElementDataFile" "$m/nodata.mhd"
head -c 100 "$tmp/plain.nii" > "$m/short.nii"
expect "shorter than its 348-byte header" "$m/short.nii"
{ printf '\x01\x02\x03\x04'; tail -c +5 "$tmp/plain.nii"; } > "$m/hdr.nii"
expect "not a NIfTI-1 file (sizeof_hdr" "$m/hdr.nii"
head -c 1000 "$tmp/gzip.nii.gz" > "$m/cut.nii.gz"
expect "cut.nii.gz" "$m/cut.nii.gz"
expect "vol.h5:/scan/nothing: no such dataset" "$tmp/vol.h5:/scan/nothing"
expect "dataset has 2 dimensions, not 3" "$tmp/vol.h5:/flat"
expect "name the dataset" "$tmp/vol.h5"
printf 'not hdf5' > "$m/fake.h5"
expect "fake.h5: not an HDF5 file" "$m/fake.h5"
head -c 3000 "$tmp/pages.tif" > "$m/cut.tif"
expect "cut.tif" "$m/cut.tif"
mkdir -p "$m/mixed" && cp "$tmp/stack/slice_000.tif" "$m/mixed/a.tif" && cp "$tmp/pages.tif" "$m/mixed/b.tif"
expect "one page each" "$m/mixed"
expect "spacing -1.000000 must be a finite number in \[1e-20, 1e20\]" "$tmp/raw.nrrd" --spacing -1 1 1

# A real CT from ../shared/data, when there, written as .nii.gz by nibabel and .nrrd by pynrrd:
# both build the forest its raw + sidecar builds.
ct=$(dirname "$0")/../../shared/data/ct_head_invesalius/ct_head_invesalius.raw
if [ -e "$ct" ]; then
  "$py" - "$ct" "$tmp" <<'PY' || bad "converting the real CT"
import json, sys
import numpy as np, nibabel as nib, nrrd
raw, out = sys.argv[1], sys.argv[2]
meta = json.load(open(raw[:-4] + ".json"))
X, Y, Z = meta["dims"]
v = np.fromfile(raw, dtype="<i2").reshape(Z, Y, X)
sp = meta.get("spacing", [1, 1, 1])
aff = np.diag([*sp, 1.0])
nib.save(nib.Nifti1Image(np.ascontiguousarray(v.transpose(2, 1, 0)), aff), out + "/ct.nii.gz")
nrrd.write(out + "/ct.nrrd", v, {"encoding": "gzip", "spacings": sp}, index_order="C")
PY
  build "$ct" -o "$tmp/ct.btf" -q || bad "real CT raw build"
  # NIfTI keeps spacing as float32 (0.9570312 -> 0.95703125): give the sidecar's, as a user would.
  sp=$("$py" -c "import json,sys; print(*json.load(open(sys.argv[1]))['spacing'])" "${ct%.raw}.json")
  REF=ct same ct.nii.gz "256 x 256 x 108 int16, NIfTI-1, gzip" --spacing $sp
  REF=ct same ct.nrrd "256 x 256 x 108 int16, NRRD, gzip"
else
  echo "note: ../shared/data/ct_head_invesalius absent; the real-CT part is skipped"
fi
echo "$passes passed, $fails failed"
[ $fails -eq 0 ]
