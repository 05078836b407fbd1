"""Whether float32 is safe for a scene: an estimate from its sizes and its distances from the eye.

The tracer renders camera-relative (:mod:`whitted.tracer.scene`), so a point
on a primitive carries a rounding error of about ``u (d + R)``: ``u`` the
unit roundoff (2**-24 in float32), ``d`` the primitive's distance from the
eye and ``R`` its largest extent (the hit point is rebuilt from the centre).
A scene's image is at risk when that error is no longer small beside the
smallest feature ``s`` anywhere in it, so the estimate is the worst ratio
``u (d + R) / s`` over the scene's primitives against the smallest feature
of all. Above :data:`FLOAT32_LIMIT`, or for a scene outside
:data:`FLOAT32_RANGE`, float32 is advised against, with the primitives that
set the verdict named; the render goes on.
"""

from __future__ import annotations

import numpy as np

from whitted.core.ir import SceneIR

from .shapes import SHAPES

FLOAT32_LIMIT = 2.0**-12
"""Largest rounding error, as a fraction of the smallest feature, that float32 is advised for (about 1/4000).
The shipped scenes sit between 2**-19 and 2**-13 and render in float32 as in float64; the tiny sphere on a huge one of
docs/stability.md sits near 2**6."""

FLOAT32_RANGE = (1e-15, 1e15)
"""Scene units float32 is advised for: the intersection formulas square distances, and float32's squares overflow
beyond about 1e19 and lose precision below about 1e-19; the stability suite renders 1e-15 to 1e15 (scaled scenes)."""

OPERATIONS = 8
"""Rounded operations counted between a scene's numbers and a hit point (pbrt's gamma(n) with n = 8)."""


def float32_risk(ir: SceneIR) -> tuple[float, str]:
    """``(ratio, reason)``: the estimated float32 rounding error over the smallest feature, and why, in words."""
    u = float(np.finfo(np.float32).eps) / 2
    eye = np.asarray(ir.camera.eye, np.float64)
    rows = []
    for kind, shape in SHAPES.items():
        table = getattr(ir, kind)
        if table is not None:
            centre, smallest, largest, prim = shape.sizes(table)
            rows.append((np.linalg.norm(centre - eye, axis=1), smallest, largest, np.asarray(prim)))
    if not rows:
        return 0.0, "the scene has no primitives"
    distance, smallest, largest, prim = (np.concatenate(column) for column in zip(*rows))
    reach = distance + largest
    low, high = FLOAT32_RANGE
    if reach.max() > high or smallest.min() < low:
        far, finest = int(np.argmax(reach)), int(np.argmin(smallest))
        return float("inf"), (
            f"the scene reaches {reach[far]:.3g} from the eye ({ir.prim_paths[prim[far]]}) and its smallest feature is "
            f"{smallest[finest]:.3g} ({ir.prim_paths[prim[finest]]}): float32 is advised for {low:g} to {high:g} only"
        )
    error = OPERATIONS * u * (distance + largest)
    worst, finest = int(np.argmax(error)), int(np.argmin(smallest))
    ratio = float(error[worst] / smallest[finest]) if smallest[finest] > 0 else float("inf")
    reason = (
        f"float32 rounds points on {ir.prim_paths[prim[worst]]} ({distance[worst]:.3g} from the eye, "
        f"{largest[worst]:.3g} across) by up to {error[worst]:.3g}, {ratio:.2g} of the smallest feature "
        f"({ir.prim_paths[prim[finest]]}, {smallest[finest]:.3g})"
    )
    return ratio, reason


def precision_warnings(ir: SceneIR, precision: str) -> list[str]:
    """The advice for rendering ``ir`` in ``precision``: one warning if float32 is estimated unsafe, else none."""
    if precision != "float32":
        return []
    ratio, reason = float32_risk(ir)
    if ratio <= FLOAT32_LIMIT:
        return []
    if ratio == float("inf"):
        return [f"{reason}; use --precision float64"]
    return [f"{reason}; above {FLOAT32_LIMIT:.2g} the image may show rounding artefacts: use --precision float64"]
