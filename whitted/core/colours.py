"""Colour encoding shared by every writer and reader: linear RGB to and from sRGB.

The sRGB transfer function of IEC 61966-2-1:1999, written out here rather
than taken from a colour library, because it is four lines of NumPy and a
colour library costs more to import than a small render takes. colour-science
computes the same curve (the tests compare the two); the grader uses it for
colour differences.

Encoding (linear ``L`` in [0, 1] to encoded ``V``)::

    V = 12.92 L                     for L <= 0.0031308
    V = 1.055 L^(1/2.4) - 0.055     otherwise

Decoding is its inverse, with the standard's threshold ``V <= 0.04045``.
"""

from __future__ import annotations

import numpy as np

LINEAR_THRESHOLD = 0.0031308
"""Linear values at or below this are encoded by the straight segment."""
ENCODED_THRESHOLD = 0.04045
"""Encoded values at or below this are decoded by the straight segment (IEC 61966-2-1)."""
SLOPE = 12.92
GAMMA = 2.4
SCALE = 1.055
OFFSET = 0.055


def srgb_encode(linear) -> np.ndarray:
    """Linear RGB -> sRGB-encoded values in [0, 1] (clipped to [0, 1] first), float64, same shape."""
    values = np.clip(np.asarray(linear, dtype=np.float64), 0.0, 1.0)
    # The operations in this order give the same float64 results as colour-science's
    # ``cctf_encoding(..., function="sRGB")``, so PNG codes do not change.
    return np.where(values <= LINEAR_THRESHOLD, values * SLOPE, SCALE * np.power(values, 1 / GAMMA) - OFFSET)


def srgb_decode(encoded) -> np.ndarray:
    """sRGB-encoded values in [0, 1] (clipped first) -> linear RGB, computed in float64, returned in the input's dtype."""
    values = np.asarray(encoded)
    clipped = np.clip(values, 0.0, 1.0).astype(np.float64)
    linear = np.where(clipped <= ENCODED_THRESHOLD, clipped / SLOPE, np.power((clipped + OFFSET) / SCALE, GAMMA))
    return linear.astype(values.dtype)


def srgb_hex(linear) -> str:
    """``#rrggbb`` of one linear RGB colour."""
    r, g, b = (int(round(v * 255)) for v in srgb_encode(linear))
    return f"#{r:02x}{g:02x}{b:02x}"
