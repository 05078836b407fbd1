"""Colour differences of snapshot colours: linear RGB to CIE Lab, CIEDE2000 with colour-science.

Snapshot colours are linear RGB with sRGB primaries (``docs/trace-format.md``),
so no transfer function is decoded before the conversion to XYZ; Lab is on
the 0-100 scale that CIEDE2000 expects.
"""

from __future__ import annotations

import warnings

import numpy as np

from .tree_geometry import vector


def _colour():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # colour-science warns about optional packages it does not need here
        import colour
    return colour


def linear_rgb_to_lab(rgb) -> np.ndarray:
    """CIE Lab (L on the 0-100 scale) of linear RGB values with sRGB primaries and D65 white: ``(..., 3)``.

    Snapshot colours are linear (no transfer function), so no decoding is applied.
    """
    colour = _colour()
    space = colour.RGB_COLOURSPACES["sRGB"]
    xyz = colour.RGB_to_XYZ(np.asarray(rgb, dtype=np.float64), space, apply_cctf_decoding=False)
    return colour.XYZ_to_Lab(xyz, space.whitepoint)


def delta_e_2000(a, b) -> np.ndarray:
    """CIEDE2000 between linear RGB colours ``a`` and ``b`` ``(N, 3)``: ``(N,)``."""
    a, b = np.atleast_2d(np.asarray(a, dtype=np.float64)), np.atleast_2d(np.asarray(b, dtype=np.float64))
    if a.size == 0:
        return np.zeros(0)
    colour = _colour()
    if a.shape != b.shape:
        raise ValueError(f"colours must come in pairs, got {a.shape} and {b.shape}")
    lab = linear_rgb_to_lab(np.concatenate([a, b]))  # one conversion: colour-science's cost here is per call
    return np.atleast_1d(colour.delta_E(lab[: len(a)], lab[len(a) :], method="CIE 2000"))


def composed_colour(ray: dict, weighted: bool = True) -> np.ndarray:
    """``local + sum(weight * child colour)`` of a ray that hit (``weighted=False``: the children's colours unweighted)."""
    total = vector(ray["hit"]["local"]).copy()
    for child in ray["children"]:
        total += (float(child["weight"]) if weighted else 1.0) * vector(child["color"])
    return total
