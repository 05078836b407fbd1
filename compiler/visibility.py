"""Which prims are traced: visibility and purpose, as USD computes them."""

from __future__ import annotations

from pxr import Usd, UsdGeom

from .diagnostics import Collector
from .stage import TIME

TRACED_PURPOSES = (UsdGeom.Tokens.default_, UsdGeom.Tokens.render)


def renderable(prim: Usd.Prim, collector: Collector) -> bool:
    """Whether ``prim`` is visible (with its ancestors) and of purpose ``default`` or ``render``.

    ``visibility`` and ``purpose`` count as read (USD evaluates them for whitted).
    """
    collector.reads.consumed(prim, "visibility", "purpose")
    imageable = UsdGeom.Imageable(prim)
    if imageable.ComputeVisibility(TIME) == UsdGeom.Tokens.invisible:
        return False
    return imageable.ComputePurpose() in TRACED_PURPOSES
