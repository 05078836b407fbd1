"""Spheres under a similarity transform: a world-space centre and radius (IR table ``spheres``).

The quadratic is solved without catastrophic cancellation: the discriminant
is computed from the distance of the centre to the ray (``r**2 - |f|**2``, with
``f`` the centre-to-ray offset) instead of ``b**2 - c``, and the two roots as
``q`` and ``c / q`` (Press et al.; Haines et al., Ray Tracing Gems ch. 7).

(u, v) are longitude and latitude of the point on the unit sphere ``q``,
with the poles on its Y axis: ``u = 0.5 + atan2(q.x, q.z) / (2 pi)``,
``v = 0.5 + asin(q.y) / pi``. The compiler sends textured spheres to the
ellipsoid table, so they turn with their transform.
"""

from __future__ import annotations

import dataclasses

import numpy as np

from whitted.core.ir import Spheres, cast_table

from .base import ConvexShape, Hits, SurfaceUV, dot3, quadric_drawable, xyz

UV_PER_OBJECT_UNIT = (1 / (2 * np.pi) + 1 / np.pi) / 2
"""How fast (u, v) change per unit of arc on the unit sphere, averaged over u (longitude) and v (latitude)."""


def quadratic_roots(a, b, c, disc):
    """Roots of ``a t^2 + 2 b t + c = 0`` given ``disc = b^2 - a c``; ``(+inf, +inf)`` if ``disc < 0``."""
    miss = disc < 0
    root = np.sqrt(np.where(miss, 0, disc))
    q = -(b + np.copysign(root, b))
    safe_q = np.where(q == 0, 1, q)
    t_a = q / a
    t_b = np.where(q == 0, t_a, c / safe_q)
    near = np.minimum(t_a, t_b)
    far = np.maximum(t_a, t_b)
    inf = np.asarray(np.inf, dtype=near.dtype)
    return np.where(miss, inf, near), np.where(miss, inf, far)


def sphere_roots(origins, directions, center, radius: np.ndarray):
    """``(t_near, t_far)`` of rays and spheres given by components (:func:`whitted.tracer.shapes.base.xyz`) that broadcast.

    Ray components ``(N, 1)`` with centres ``(1, P)`` give ``(N, P)``;
    ``(n,)`` with ``(n,)`` give the n pairs' roots, with the same bits.
    """
    oc = [o - c for o, c in zip(origins, center)]
    b = dot3(oc, directions)
    f = [x - b * d for x, d in zip(oc, directions)]
    r2 = radius * radius
    disc = r2 - dot3(f, f)
    c = dot3(oc, oc) - r2
    return quadratic_roots(np.ones_like(b), b, c, disc)


def roots(origins: np.ndarray, directions: np.ndarray, spheres: Spheres):
    """Entry and exit parameters ``(t_near, t_far)``, each ``(N, P)``, ``+inf`` where a ray misses."""
    return sphere_roots(xyz(origins[:, None]), xyz(directions[:, None]), xyz(spheres.center[None]), spheres.radius[None])


def root_pairs(origins: np.ndarray, directions: np.ndarray, spheres: Spheres, index: np.ndarray):
    """``(t_near, t_far)``, each ``(n,)``, of ray i and sphere ``index[i]``."""
    return sphere_roots(xyz(origins), xyz(directions), xyz(spheres.center[index]), spheres.radius[index])


def longitude_latitude(q: np.ndarray) -> np.ndarray:
    """``(n, 2)`` (u, v) of unit vectors ``q`` (``(n, 3)``)."""
    return np.stack([0.5 + np.arctan2(q[:, 0], q[:, 2]) / (2 * np.pi), 0.5 + np.arcsin(np.clip(q[:, 1], -1, 1)) / np.pi], axis=1)


class Sphere(ConvexShape):
    table = "spheres"

    def build(self, table, dtype):
        return cast_table(table, dtype)  # the IR's own columns, in the working dtype

    def translated(self, table, offset):
        return dataclasses.replace(table, center=np.asarray(table.center, np.float64) - offset)

    def sizes(self, table):
        return np.asarray(table.center, np.float64), np.asarray(table.radius, np.float64), np.asarray(table.radius, np.float64), table.prim

    def count(self, arrays: Spheres) -> int:
        return len(arrays.radius)

    def roots(self, arrays: Spheres, origins, directions):
        return roots(origins, directions, arrays)

    def root_pairs(self, arrays: Spheres, origins, directions, index):
        return root_pairs(origins, directions, arrays, index)

    def bounds(self, arrays: Spheres):
        extent = arrays.radius[:, None]
        return arrays.center - extent, arrays.center + extent

    def surface(self, arrays: Spheres, index, hits: Hits, points):
        radial = points - arrays.center[index]
        normal = radial / np.linalg.norm(radial, axis=1, keepdims=True)
        return arrays.center[index] + arrays.radius[index, None] * normal, normal

    def uv(self, arrays: Spheres, index, hits: Hits, points) -> SurfaceUV:
        radial = points - arrays.center[index]
        q = radial / np.linalg.norm(radial, axis=1, keepdims=True)
        return SurfaceUV(longitude_latitude(q), UV_PER_OBJECT_UNIT / arrays.radius[index], q, 1 / arrays.radius[index])

    def material(self, arrays: Spheres, index, hits: Hits):
        return arrays.material[index]

    def drawables(self, table, prim_paths, diffuse_color):
        out = []
        for center, radius, material, prim in zip(table.center, table.radius, table.material, table.prim):
            to_world = np.diag([radius, radius, radius, 1.0])
            to_world[:3, 3] = center
            out.append(quadric_drawable(prim_paths[prim], to_world, diffuse_color[material]))
        return out


SHAPE = Sphere()
