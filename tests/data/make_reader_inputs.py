#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Writes one small volume in every input format bt-build reads, each by an independent library
(pynrrd, SimpleITK, nibabel, tifffile, h5py), plus the same volume as raw + JSON sidecar, written
with numpy alone. tests/readers_test.sh builds a forest from each and requires them identical.

The volume is non-cubic (so a swapped axis shows), int16 with negative values that also fit in
int8 (so the int8 files must widen to the same forest), with a non-trivial spacing and origin.
Usage: make_reader_inputs.py OUT_DIR
"""
import json
import os
import struct
import sys

import numpy as np

out = sys.argv[1]
os.makedirs(out, exist_ok=True)
X, Y, Z = 23, 17, 11
SPACING = (0.5, 0.75, 2.0)
ORIGIN = (1.5, -2.0, 3.0)
z, y, x = np.meshgrid(np.arange(Z), np.arange(Y), np.arange(X), indexing="ij")
vol = ((x * 7 + y * 13 + z * 29) % 221 - 100).astype(np.int16)  # [z][y][x], values -100..120
vol[2:6, 3:9, 4:15] = 42  # a uniform block, so the forest collapses something


def raw(name, arr, dtype_name):
    arr.tofile(os.path.join(out, name + ".raw"))
    with open(os.path.join(out, name + ".json"), "w") as f:
        json.dump({"dims": [X, Y, Z], "dtype": dtype_name, "spacing": SPACING, "origin": ORIGIN}, f)


raw("ref", vol.astype("<i2"), "int16")

# NRRD (pynrrd): C index order means data[z][y][x] is written x fastest.
import nrrd  # noqa: E402

hdr_spacings = {"spacings": list(SPACING)}
hdr_space = {"space": "left-posterior-superior", "space directions": np.diag(SPACING),
             "space origin": np.array(ORIGIN)}
nrrd.write(os.path.join(out, "raw.nrrd"), vol, {**hdr_space, "encoding": "raw"}, index_order="C")
nrrd.write(os.path.join(out, "gzip.nrrd"), vol, {**hdr_space, "encoding": "gzip"}, index_order="C")
nrrd.write(os.path.join(out, "nrrd_detached.nhdr"), vol.astype(">i2"), {**hdr_space, "encoding": "raw"},
           index_order="C", detached_header=True)
nrrd.write(os.path.join(out, "int8.nrrd"), vol.astype(np.int8), {**hdr_space, "encoding": "gzip"}, index_order="C")

# MetaImage (SimpleITK): arrays are [z][y][x].
import SimpleITK as sitk  # noqa: E402

img = sitk.GetImageFromArray(vol)
img.SetSpacing(SPACING)
img.SetOrigin(ORIGIN)
sitk.WriteImage(img, os.path.join(out, "mhd_detached.mhd"))
sitk.WriteImage(img, os.path.join(out, "zlib.mha"), useCompression=True)

# NIfTI-1 (nibabel): arrays are [x][y][z]; the affine carries spacing and origin.
import nibabel as nib  # noqa: E402

aff = np.diag([*SPACING, 1.0])
aff[:3, 3] = ORIGIN
xyz = np.ascontiguousarray(vol.transpose(2, 1, 0))
nib.save(nib.Nifti1Image(xyz, aff), os.path.join(out, "plain.nii"))
nib.save(nib.Nifti1Image(xyz, aff), os.path.join(out, "gzip.nii.gz"))
nib.save(nib.Nifti1Image(xyz.astype(np.int8), aff), os.path.join(out, "int8.nii"))
big = nib.Nifti1Image(xyz.astype(">i2"), aff, header=nib.Nifti1Header(endianness=">"))
big.set_data_dtype(">i2")
nib.save(big, os.path.join(out, "big_endian.nii"))
# Scaled: nibabel writes the stored values; scl_slope = 2, scl_inter = 10 are then set in the
# header, and nibabel's own reading of the result is the reference (as float64 raw).
p = os.path.join(out, "scaled.nii")
nib.save(nib.Nifti1Image(xyz, aff), p)
with open(p, "r+b") as f:
    f.seek(112)
    f.write(struct.pack("<ff", 2.0, 10.0))
real = nib.load(p).get_fdata(dtype=np.float64)  # [x][y][z]
assert real.min() == 2 * vol.min() + 10
raw("scaled_ref", np.ascontiguousarray(real.transpose(2, 1, 0)).astype("<f8"), "float64")
# int32 input widens to float64 exactly.
nib.save(nib.Nifti1Image(xyz.astype(np.int32), aff), os.path.join(out, "int32.nii"))
raw("int32_ref", vol.astype("<f8"), "float64")

# TIFF (tifffile): a 3-D array is one page per z; and a folder of single pages.
import tifffile  # noqa: E402

tifffile.imwrite(os.path.join(out, "pages.tif"), vol)
os.makedirs(os.path.join(out, "stack"), exist_ok=True)
for k in range(Z):
    tifffile.imwrite(os.path.join(out, "stack", "slice_%03d.tif" % k), vol[k])

# HDF5 (h5py): chunked and gzip-compressed, geometry in attributes (x y z).
import h5py  # noqa: E402

with h5py.File(os.path.join(out, "vol.h5"), "w") as f:
    d = f.create_dataset("/scan/volume", data=vol, chunks=(4, 8, 8), compression="gzip")
    d.attrs["spacing"] = SPACING
    d.attrs["origin"] = ORIGIN
    f.create_dataset("/flat", data=vol[0])
print("wrote reader inputs to", out)
