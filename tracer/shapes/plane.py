"""Bounded planes: parallelograms ``center + a half_u + b half_v``, ``|a|, |b| <= 1`` (IR table ``planes``).

The hit is the plane test ``(o + t d - c) . n = 0`` followed by the
containment test, which expresses the hit in the parallelogram's own
coordinates ``a = (p - c) . dual_u``, ``b = (p - c) . dual_v`` through the dual
basis of its half axes. (u, v) come from the same coordinates:
``u = (a + 1) / 2`` along the width, ``v = (b + 1) / 2`` along the length.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .base import Crossings, Hits, Leaving, Nearest, Shape, SurfaceUV, dot3, nearest_of, polygon_drawable, xyz


@dataclass(frozen=True)
class PlaneArrays:
    center: np.ndarray  # (P, 3)
    normal: np.ndarray  # (P, 3) unit outward normal
    dual_u: np.ndarray  # (P, 3) (p - center) . dual_u = a, the coordinate along half_u
    dual_v: np.ndarray  # (P, 3)
    offset: np.ndarray  # (P,) center . normal, the plane's distance from the origin
    center_u: np.ndarray  # (P,) center . dual_u
    center_v: np.ndarray  # (P,) center . dual_v
    material: np.ndarray  # (P,) int32
    half_u: np.ndarray  # (P, 3) half axes, for the bounding boxes
    half_v: np.ndarray  # (P, 3)


def duals(half_u: np.ndarray, half_v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Dual basis of each parallelogram: ``dual_u . half_u = 1``, ``dual_u . half_v = 0``.

    The normal direction is scaled to about unit length first, so that the
    products stay in range for planes of any size (1e-150 as 1e150).
    """
    n = np.cross(half_u, half_v)
    n = n / np.abs(n).max(axis=1, keepdims=True)
    dual_u = np.cross(half_v, n)
    dual_v = np.cross(n, half_u)
    dual_u /= np.einsum("ij,ij->i", dual_u, half_u)[:, None]
    dual_v /= np.einsum("ij,ij->i", dual_v, half_v)[:, None]
    return dual_u, dual_v


def plane_roots(origins, directions, normal, offset, dual_u, center_u, dual_v, center_v) -> np.ndarray:
    """Parameters of bounded-plane hits (of either sign), ``+inf`` where a ray misses, by components, broadcasting.

    Vectors are given by their components (:func:`whitted.tracer.shapes.base.xyz`):
    ray components ``(N, 1)`` with plane ones ``(1, P)`` (and ``(1, P)``
    scalars) give ``(N, P)``; ``(n,)`` with ``(n,)`` give the n pairs', with
    the same bits.
    """
    denom = dot3(directions, normal)
    numer = offset - dot3(origins, normal)
    parallel = denom == 0
    # A ray all but parallel to a plane (a subnormal denominator) meets it beyond the float range:
    # t overflows to inf, and inf (or inf * 0 = nan) fails the containment test, a miss, which is right.
    with np.errstate(over="ignore", invalid="ignore"):
        t = numer / np.where(parallel, 1, denom)
        point = [o + t * d for o, d in zip(origins, directions)]  # on the plane: its coordinates a, b decide
        a = dot3(point, dual_u) - center_u
        b = dot3(point, dual_v) - center_v
        inside = (np.abs(a) <= 1) & (np.abs(b) <= 1) & ~parallel
    return np.where(inside, t, np.asarray(np.inf, dtype=t.dtype))


def roots(origins: np.ndarray, directions: np.ndarray, planes: PlaneArrays) -> np.ndarray:
    """``(N, P)`` parameters of bounded-plane hits (of either sign), ``+inf`` where a ray misses."""
    return plane_roots(
        xyz(origins[:, None]), xyz(directions[:, None]), xyz(planes.normal[None]), planes.offset[None],
        xyz(planes.dual_u[None]), planes.center_u[None], xyz(planes.dual_v[None]), planes.center_v[None],
    )


def root_pairs(origins: np.ndarray, directions: np.ndarray, planes: PlaneArrays, index: np.ndarray) -> np.ndarray:
    """``(n,)`` parameters of the hits of ray i and plane ``index[i]``, as :func:`roots`."""
    return plane_roots(
        xyz(origins), xyz(directions), xyz(planes.normal[index]), planes.offset[index],
        xyz(planes.dual_u[index]), planes.center_u[index], xyz(planes.dual_v[index]), planes.center_v[index],
    )


def without_start_plane(t: np.ndarray, leaving: Leaving | None) -> np.ndarray:
    """``(N, P)`` plane roots with the plane each ray leaves skipped (a ray cannot meet its flat start again), in place."""
    if leaving is not None:
        rows = np.flatnonzero(leaving.primitive >= 0)
        t[rows, leaving.primitive[rows]] = -np.inf  # behind the ray: no test of t > 0 counts it
    return t


class Plane(Shape):
    table = "planes"

    def build(self, table, dtype):
        def cast(array):
            return np.ascontiguousarray(array, dtype=dtype)

        dual_u, dual_v = duals(table.half_u, table.half_v)
        center, normal = table.center, table.normal
        return PlaneArrays(
            cast(center),
            cast(normal),
            cast(dual_u),
            cast(dual_v),
            offset=cast(np.einsum("ij,ij->i", center, normal)),
            center_u=cast(np.einsum("ij,ij->i", center, dual_u)),
            center_v=cast(np.einsum("ij,ij->i", center, dual_v)),
            material=table.material,
            half_u=cast(table.half_u),
            half_v=cast(table.half_v),
        )

    def translated(self, table, offset):
        return dataclasses.replace(table, center=np.asarray(table.center, np.float64) - offset)

    def sizes(self, table):
        half = np.stack([np.linalg.norm(table.half_u, axis=1), np.linalg.norm(table.half_v, axis=1)], axis=1)
        return np.asarray(table.center, np.float64), half.min(axis=1), half.max(axis=1), table.prim

    def count(self, arrays: PlaneArrays) -> int:
        return len(arrays.material)

    def nearest(self, arrays: PlaneArrays, origins, directions, leaving=None) -> Nearest:
        t = without_start_plane(roots(origins, directions, arrays), leaving)
        return nearest_of(np.where(t > 0, t, np.asarray(np.inf, dtype=t.dtype)))

    def crossings(self, arrays: PlaneArrays, origins, directions, t_max, leaving=None):
        t = without_start_plane(roots(origins, directions, arrays), leaving)
        yield Crossings(((t > 0) & (t < t_max[:, None])).astype(np.int8), arrays.material)

    def bounds(self, arrays: PlaneArrays):
        extent = np.abs(arrays.half_u) + np.abs(arrays.half_v)
        return arrays.center - extent, arrays.center + extent

    def _pair_roots(self, arrays: PlaneArrays, origins, directions, index, leaving):
        t = root_pairs(origins, directions, arrays, index)
        if leaving is not None:
            t = np.where(leaving.primitive == index, np.asarray(-np.inf, dtype=t.dtype), t)  # as without_start_plane
        return t

    def nearest_pairs(self, arrays: PlaneArrays, origins, directions, index, leaving=None) -> Nearest:
        t = self._pair_roots(arrays, origins, directions, index, leaving)
        return Nearest(np.where(t > 0, t, np.asarray(np.inf, dtype=t.dtype)), index)

    def crossing_pairs(self, arrays: PlaneArrays, origins, directions, t_max, index, leaving=None):
        t = self._pair_roots(arrays, origins, directions, index, leaving)
        return ((t > 0) & (t < t_max)).astype(np.int8), arrays.material[index]

    def point_error(self, arrays: PlaneArrays, index, hits: Hits, points):
        return np.zeros(points.shape[0], dtype=points.dtype)  # flat: rays skip the plane they leave

    def surface(self, arrays: PlaneArrays, index, hits: Hits, points):
        normal = arrays.normal[index]
        height = np.einsum("nk,nk->n", points - arrays.center[index], normal)
        return points - height[:, None] * normal, normal

    def uv(self, arrays: PlaneArrays, index, hits: Hits, points) -> SurfaceUV:
        local = points - arrays.center[index]
        a = np.einsum("nk,nk->n", local, arrays.dual_u[index])
        b = np.einsum("nk,nk->n", local, arrays.dual_v[index])
        # |dual_u| is 1 / |half_u| for a rectangle: (u, v) change by 1/2 of that per unit.
        dual_length = (np.linalg.norm(arrays.dual_u[index], axis=1) + np.linalg.norm(arrays.dual_v[index], axis=1)) / 2
        uv = np.stack([(a + 1) / 2, (b + 1) / 2], axis=1)
        return SurfaceUV(uv, dual_length / 2, np.stack([a, b, np.zeros_like(a)], axis=1), dual_length)

    def material(self, arrays: PlaneArrays, index, hits: Hits):
        return arrays.material[index]

    def drawables(self, table, prim_paths, diffuse_color):
        return [
            polygon_drawable(prim_paths[prim], [c - hu - hv, c + hu - hv, c + hu + hv, c - hu + hv], diffuse_color[material])
            for c, hu, hv, material, prim in zip(table.center, table.half_u, table.half_v, table.material, table.prim)
        ]


SHAPE = Plane()
