"""Affine maps as whitted traces them: the checks and conventions the compiler and SceneBuilder share.

Matrices are 4x4 float64 acting on column vectors (``p_world = M @ [x, y, z, 1]``).
"""

from __future__ import annotations

import numpy as np

PLANE_AXES = {
    "X": (np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0]), np.array([1.0, 0.0, 0.0])),
    "Y": (np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0])),
    "Z": (np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0])),
}
"""USD's Plane: for each ``axis`` token, the object-space (width direction, length direction, normal)."""

SINGULAR_RTOL = 1e-12
"""A linear part whose determinant is below this times its largest entry cubed is singular."""


def affine_problem(matrix: np.ndarray) -> str | None:
    """Why a 4x4 matrix cannot be traced (``"has NaN or infinite entries"``, ...), or ``None`` if it can.

    It must be finite, affine (last row 0 0 0 1) and invertible: a zero scale
    flattens a primitive into something with no inside.
    """
    if not np.all(np.isfinite(matrix)):
        return "has NaN or infinite entries"
    if not np.allclose(matrix[3], (0.0, 0.0, 0.0, 1.0)):
        return "is projective; only affine transforms are traced"
    linear = matrix[:3, :3]
    scale = np.abs(linear).max()
    if scale == 0 or abs(np.linalg.det(linear)) <= SINGULAR_RTOL * scale**3:
        return "is singular (a zero scale flattens the prim); it cannot be traced"
    return None


def similarity_scale(linear: np.ndarray, rtol: float = 1e-9) -> float | None:
    """The uniform scale ``s`` if the 3x3 ``linear`` is ``s`` times a rotation (or reflection), else ``None``."""
    gram = linear.T @ linear
    s2 = np.trace(gram) / 3.0
    if np.max(np.abs(gram - s2 * np.eye(3))) <= rtol * s2:
        return float(np.sqrt(s2))
    return None
