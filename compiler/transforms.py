"""World transforms from USD's own xform computation, checked and as NumPy."""

from __future__ import annotations

import numpy as np
from pxr import UsdGeom

from whitted.core.affine import affine_problem

from .diagnostics import Collector
from .stage import TIME


def note_transform_read(prim, collector: Collector) -> None:
    """Record ``xformOpOrder`` and the ops it lists as read: USD applies exactly those.

    An ``xformOp:`` attribute missing from ``xformOpOrder`` stays unread, so it
    is reported (USD ignores it).
    """
    ops = UsdGeom.Xformable(prim).GetOrderedXformOps()
    collector.reads.consumed(prim, "xformOpOrder", *(op.GetAttr().GetName() for op in ops))


def world_matrix(prim, collector: Collector) -> np.ndarray | None:
    """The prim's local-to-world matrix, acting on column vectors (4x4 float64).

    USD composes the whole xform stack (rotations, translations, uniform and
    non-uniform scales, pivots) and returns a row-vector matrix; we transpose
    it so that ``p_world = M @ p``. A NaN, projective or singular transform is
    reported to ``collector`` and gives ``None``.
    """
    note_transform_read(prim, collector)
    usd_matrix = UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(TIME)
    matrix = np.array(usd_matrix, dtype=np.float64).T
    problem = affine_problem(matrix)
    if problem is not None:
        collector.error_at(prim, f"the world transform {problem}", "xformOpOrder")
        return None
    return matrix


def transform_normal(matrix: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Map an object-space normal to world space by the inverse transpose, unit length."""
    world = np.linalg.inv(matrix[:3, :3]).T @ normal
    return world / np.linalg.norm(world)
