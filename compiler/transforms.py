"""World transforms from USD's own xform computation, checked and as NumPy."""

from __future__ import annotations

import numpy as np
from pxr import UsdGeom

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
    if not np.all(np.isfinite(matrix)):
        collector.error_at(prim, "the world transform has NaN or infinite entries", "xformOpOrder")
        return None
    if not np.allclose(matrix[3], (0.0, 0.0, 0.0, 1.0)):
        collector.error_at(prim, "the world transform is projective; only affine transforms are traced", "xformOpOrder")
        return None
    linear = matrix[:3, :3]
    scale = np.abs(linear).max()
    if scale == 0 or abs(np.linalg.det(linear)) <= 1e-12 * scale**3:
        collector.error_at(
            prim,
            "the world transform is singular (a zero scale flattens the prim); it cannot be traced",
            "xformOpOrder",
        )
        return None
    return matrix


def similarity_scale(linear: np.ndarray, rtol: float = 1e-9) -> float | None:
    """The uniform scale ``s`` if ``linear`` is ``s`` times a rotation (or reflection), else ``None``."""
    gram = linear.T @ linear
    s2 = np.trace(gram) / 3.0
    if np.max(np.abs(gram - s2 * np.eye(3))) <= rtol * s2:
        return float(np.sqrt(s2))
    return None


def transform_normal(matrix: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """Map an object-space normal to world space by the inverse transpose, unit length."""
    world = np.linalg.inv(matrix[:3, :3]).T @ normal
    return world / np.linalg.norm(world)
