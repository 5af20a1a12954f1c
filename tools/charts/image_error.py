#!/usr/bin/env python3
# SPDX-License-Identifier: Apache-2.0
"""Error of a test image against a reference image, for the accuracy charts.

Prints RMSE and PSNR in linear RGB and the mean FLIP error (perceptual; NVIDIA's FLIP from PyPI's
flip-evaluator), as one CSV row or as JSON. Inputs are PNG files as bt-render writes them (sRGB,
8-bit). FLIP lives here, in the chart tooling, not in the C++ core.
"""
import argparse
import json
import sys

import numpy as np


def load_srgb(path):
    import flip_evaluator as flip  # imported late: --help works without it
    img = np.asarray(flip.load(path), dtype=np.float32)
    if img.ndim != 3 or img.shape[2] < 3:
        sys.exit(f"image_error.py: {path}: expected an RGB image")
    return img[:, :, :3]


def srgb_to_linear(c):
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


def main():
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("reference")
    ap.add_argument("test")
    ap.add_argument("--json", action="store_true", help="print JSON instead of a CSV row")
    a = ap.parse_args()
    try:
        import flip_evaluator as flip
    except ImportError:
        sys.exit("image_error.py: the Python module flip_evaluator is missing (scripts/chart-deps.sh installs it)")
    ref, test = load_srgb(a.reference), load_srgb(a.test)
    if ref.shape != test.shape:
        sys.exit(f"image_error.py: {a.test}: size {test.shape[1]}x{test.shape[0]} differs from the reference's "
                 f"{ref.shape[1]}x{ref.shape[0]}")
    mse = float(np.mean((srgb_to_linear(ref) - srgb_to_linear(test)) ** 2))
    psnr = float("inf") if mse == 0 else 10.0 * np.log10(1.0 / mse)
    _, mean_flip, _ = flip.evaluate(ref, test, "LDR", inputsRGB=True, applyMagma=False)
    row = {"rmse": mse ** 0.5, "psnr": psnr, "flip": float(mean_flip)}
    print(json.dumps(row) if a.json else f"{row['rmse']:.6g},{row['psnr']:.4g},{row['flip']:.6g}")


if __name__ == "__main__":
    main()
