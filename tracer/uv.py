"""Surface parameterizations (u, v) in [0, 1]^2, per primitive kind.

* **Bounded plane**: from its own axes over its extent: with the hit at
  ``center + a half_u + b half_v`` (``|a|, |b| <= 1``), ``u = (a + 1) / 2``
  along the width and ``v = (b + 1) / 2`` along the length.
* **Sphere and ellipsoid**: longitude and latitude of the point on the
  object-space unit sphere ``q``, with the poles on its Y axis:
  ``u = 0.5 + atan2(q.x, q.z) / (2 pi)``, ``v = 0.5 + asin(q.y) / pi``.
  A textured sphere is compiled as an ellipsoid, so it keeps its rotation.
* **CSG**: the parameterization of the operand that was hit.

Each also gives ``uv_per_world``, the rate of change of (u, v) per scene unit
on the surface (an average over both directions), used to turn a ray's
footprint into texture space.
"""

from __future__ import annotations

import numpy as np

from .intersect import Hits
from .scene import EllipsoidArrays, RenderScene, hits_by_kind


def _ellipsoid_uv(table: EllipsoidArrays, index: np.ndarray, points: np.ndarray):
    linear = table.linear[index]
    q = np.einsum("nij,nj->ni", linear, points) + table.translation[index]
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    u = 0.5 + np.arctan2(q[:, 0], q[:, 2]) / (2 * np.pi)
    v = 0.5 + np.arcsin(np.clip(q[:, 1], -1, 1)) / np.pi
    # World scale of the unit sphere: the cube root of the object-to-world volume factor.
    object_per_world = np.cbrt(np.abs(np.linalg.det(linear)))  # the unit sphere's size is 1 / this
    uv_per_world = (1 / (2 * np.pi) + 1 / np.pi) / 2 * object_per_world
    return np.stack([u, v], axis=1), uv_per_world, q, object_per_world


def surface_uv(scene: RenderScene, hits: Hits, points: np.ndarray):
    """``(uv (N, 2), uv_per_world (N,), object_point (N, 3), object_per_world (N,))`` for real hits.

    ``object_point`` is the point in the primitive's object space (the unit
    sphere for spheres, ellipsoids and CSG operands; the plane's ``(a, b, 0)``),
    used by solid textures; ``object_per_world`` converts lengths on the
    surface from scene units to object-space units.
    """
    n = points.shape[0]
    uv = np.zeros((n, 2), dtype=points.dtype)
    rate = np.ones(n, dtype=points.dtype)
    object_point = np.zeros_like(points)
    object_rate = np.ones(n, dtype=points.dtype)
    for kind, mask, index in hits_by_kind(scene, hits.primitive):
        p = points[mask]
        if kind == "planes":
            local = p - scene.planes.center[index]
            a = np.einsum("nk,nk->n", local, scene.planes.dual_u[index])
            b = np.einsum("nk,nk->n", local, scene.planes.dual_v[index])
            uv[mask] = np.stack([(a + 1) / 2, (b + 1) / 2], axis=1)
            # |dual_u| is 1 / |half_u| for a rectangle: (u, v) change by 1/2 of that per unit.
            duals = (np.linalg.norm(scene.planes.dual_u[index], axis=1) + np.linalg.norm(scene.planes.dual_v[index], axis=1)) / 2
            rate[mask] = duals / 2
            object_point[mask] = np.stack([a, b, np.zeros_like(a)], axis=1)
            object_rate[mask] = duals
        elif kind in ("ellipsoids", "csg"):
            table = scene.ellipsoids if kind == "ellipsoids" else scene.csg.leaves
            leaf_index = index if kind == "ellipsoids" else hits.leaf[mask]
            uv[mask], rate[mask], object_point[mask], object_rate[mask] = _ellipsoid_uv(table, leaf_index, p)
        else:  # untextured spheres: the compiler sends textured ones to the ellipsoid table
            radial = p - scene.spheres.center[index]
            q = radial / np.linalg.norm(radial, axis=1, keepdims=True)
            uv[mask] = np.stack([0.5 + np.arctan2(q[:, 0], q[:, 2]) / (2 * np.pi), 0.5 + np.arcsin(np.clip(q[:, 1], -1, 1)) / np.pi], axis=1)
            rate[mask] = (1 / (2 * np.pi) + 1 / np.pi) / 2 / scene.spheres.radius[index]
            object_point[mask] = q
            object_rate[mask] = 1 / scene.spheres.radius[index]
    return uv, rate, object_point, object_rate
