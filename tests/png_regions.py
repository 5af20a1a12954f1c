#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Counts the pixels where two 8-bit RGB(A) PNGs (as bt::write_png8 writes them) differ, inside and
outside a box: png_regions.py A.png B.png X0 Y0 X1 Y1 -> prints "inside outside". Standard
library only (the tests' python3 may have no numpy or PIL)."""
import struct
import sys
import zlib


def load(path):
    d = open(path, "rb").read()
    w, h = struct.unpack(">II", d[16:24])
    depth, kind = d[24], d[25]
    if depth != 8 or kind not in (2, 6):
        sys.exit(f"{path}: only 8-bit RGB or RGBA PNGs")
    bpp = 3 if kind == 2 else 4
    i, raw = 8, b""
    while i < len(d):
        n = struct.unpack(">I", d[i:i + 4])[0]
        if d[i + 4:i + 8] == b"IDAT":
            raw += d[i + 8:i + 8 + n]
        i += 12 + n
    raw = zlib.decompress(raw)
    stride, rows, prev = w * bpp, [], bytearray(w * bpp)
    for y in range(h):
        f = raw[y * (stride + 1)]
        line = bytearray(raw[y * (stride + 1) + 1:(y + 1) * (stride + 1)])
        for x in range(stride):
            a = line[x - bpp] if x >= bpp else 0
            b = prev[x]
            c = prev[x - bpp] if x >= bpp else 0
            if f == 1:
                line[x] = (line[x] + a) & 255
            elif f == 2:
                line[x] = (line[x] + b) & 255
            elif f == 3:
                line[x] = (line[x] + (a + b) // 2) & 255
            elif f == 4:
                p = a + b - c
                pa, pb, pc = abs(p - a), abs(p - b), abs(p - c)
                line[x] = (line[x] + (a if pa <= pb and pa <= pc else b if pb <= pc else c)) & 255
        rows.append(line)
        prev = line
    return w, h, [bytes(r) for r in rows], bpp


(w, h, a, pa), (w2, h2, b, pb) = load(sys.argv[1]), load(sys.argv[2])
if (w, h) != (w2, h2):
    sys.exit(f"sizes differ: {w}x{h} and {w2}x{h2}")
x0, y0, x1, y1 = (int(v) for v in sys.argv[3:7])
inside = outside = 0
for y in range(h):
    for x in range(w):
        if a[y][pa * x:pa * x + 3] != b[y][pb * x:pb * x + 3]:
            if x0 <= x < x1 and y0 <= y < y1:
                inside += 1
            else:
                outside += 1
print(inside, outside)
