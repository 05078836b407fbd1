"""Colour encoding shared by every writer: linear RGB to sRGB, through colour-science."""

from __future__ import annotations

import warnings

import numpy as np

with warnings.catch_warnings():
    # colour-science announces every optional dependency it lacks (SciPy,
    # Matplotlib); whitted uses none of those features.
    warnings.filterwarnings("ignore", message='".*" related API features are not available')
    import colour


def srgb_encode(linear) -> np.ndarray:
    """Linear RGB -> sRGB-encoded values in [0, 1] (clipped first), float64."""
    return colour.cctf_encoding(np.clip(np.asarray(linear, dtype=np.float64), 0.0, 1.0), function="sRGB")


def srgb_decode(encoded) -> np.ndarray:
    """sRGB-encoded values in [0, 1] -> linear RGB (float32 in, float32 out)."""
    values = np.asarray(encoded)
    return colour.cctf_decoding(np.clip(values, 0.0, 1.0).astype(np.float64), function="sRGB").astype(values.dtype)


def srgb_hex(linear) -> str:
    """``#rrggbb`` of one linear RGB colour."""
    r, g, b = (int(round(v * 255)) for v in srgb_encode(linear))
    return f"#{r:02x}{g:02x}{b:02x}"
