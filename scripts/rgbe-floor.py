#!/usr/bin/env python3
"""The error that storing an image as RGBE adds, against its mean.

RGBE keeps 8 bits of mantissa under the largest channel's exponent, so a
pixel is rounded by up to half a step of 1/256 to 1/128 of its largest
channel. Rounding that is uniform over the step adds step^2 / 12 to the
pixel's squared error. Over the image, as a share of its mean luminance,
that is the least relative RMSE a comparison of two RGBE images can
resolve; most of it lies in the pixels that a lamp's edge crosses, which
are a hundred times the mean. The lamps' interiors, one exact value that
every image rounds alike, are left out.

Usage: scripts/rgbe-floor.py IMAGE.hdr [...]
"""
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from hdr import read_hdr  # noqa: E402

WEIGHTS = np.array([0.2126, 0.7152, 0.0722])


def rounding_floor(rgb):
    """Relative RMS error of RGBE rounding over the image, and the number
    of lamp-interior pixels left out."""
    rgb = rgb.astype(np.float64)
    top = rgb.max(axis=-1)
    exponent = np.floor(np.log2(np.maximum(top, 1e-30))) + 1
    step = 2.0 ** (exponent - 8)
    y = (rgb * WEIGHTS).sum(-1)
    var = step ** 2 / 12 * (WEIGHTS ** 2).sum()
    interior = y >= 0.999 * y.max()
    var[interior] = 0
    return np.sqrt(var.mean()) / y.mean(), int(interior.sum())


def main(paths):
    for path in paths:
        floor, left_out = rounding_floor(read_hdr(path))
        print("%s: RGBE rounding %.3f %% of the mean luminance "
              "(%d lamp-interior pixels left out)"
              % (os.path.basename(path), 100 * floor, left_out))


if __name__ == "__main__":
    if len(sys.argv) < 2:
        sys.exit(__doc__)
    main(sys.argv[1:])
