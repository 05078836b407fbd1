"""Triangle meshes: every mesh's triangles in one table of world-space corners (IR table ``triangles``).

**Intersection** is the watertight test of Woop, Benthin and Wald (2013),
"Watertight Ray/Triangle Intersection", as pbrt-v4 writes it
(``IntersectTriangle``): the corners are moved to the ray's origin, the axes
permuted so the ray runs along the largest component of its direction, and
sheared so it becomes the +z axis; the hit is then a 2D point-in-triangle test
of the origin by three edge functions. An edge shared by two triangles is
computed from the same two transformed corners in both, so its edge function
is the same number with the opposite sign: a ray through a shared edge or
vertex hits one of the neighbours or both, never neither. In float32, edge
functions that round to exactly zero are computed again in float64 (pbrt's
fallback). pbrt's conservative bound ``t > delta_t`` then drops hits that
rounding could have put behind the origin.

The ``(N, P)`` methods (every ray against every triangle) and the pairwise
methods (ray i against triangle ``index[i]``, for the bounding volume
hierarchy) call one broadcasting function, :func:`watertight_t`, of
elementwise operations only, so both give bit-identical ``t``. Both group
the rays by the axis they run along most (pbrt's permutation), so within a
group the permutation is plain indexing.

**Start surface.** A ray leaving a triangle skips it (it is flat, as a bounded
plane is), and starts off the surface by :meth:`Triangles.point_error`, pbrt's
bound on the rounding error of the hit point (``gamma(7)`` times the
barycentric sum of ``|b_i p_i|``), so it cannot meet a neighbour at a shared
edge by rounding either.

**Normals.** The outward side is the geometric normal's,
``(p1 - p0) x (p2 - p0)`` (the compiler has ordered the corners by the mesh's
orientation, see ``docs/scene-format.md``); for a closed mesh it points out of
the solid. A smooth triangle's normal is its corner normals interpolated by
the barycentric coordinates, turned to the geometric normal's side where
interpolation leaves it on the other.

The wavefront tells a ray entering a surface from one leaving it by the
normal :meth:`Triangles.surface` gives, so on a smooth mesh a grazing ray
can be counted on the side its shading normal says rather than the
geometric one (the usual shading-normal compromise; it shows, if at all, at
the silhouettes of smooth glass meshes).

**(u, v)** are the corner st interpolated (or, for a mesh without st, the
barycentric ``(b1, b2)``); ``uv_per_world`` is ``sqrt(st area / world
area)`` of the triangle. A mesh's *object space* (solid textures) has world
axes and units, its origin at the minimum corner of the mesh's bounding box.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .base import Crossings, Hits, Leaving, Nearest, Shape, SurfaceUV, nearest_of, polygon_drawable

DRAWN_TRIANGLES_PER_MESH = 1024
"""A mesh of at most this many triangles is drawn triangle by triangle; a bigger one as the outline of its bounding box."""

PAIRS_PER_BLOCK = 1 << 17
"""The most (ray, triangle) pairs one pass of :func:`watertight_t` works on: it holds some 20 such arrays at once."""


@dataclass(frozen=True)
class TriangleArrays:
    vertices: np.ndarray  # (P, 3, 3) corners p0, p1, p2 (render space)
    normal: np.ndarray  # (P, 3) unit geometric normal (outward)
    dual1: np.ndarray  # (P, 3) (p - p0) . dual1 = b1, the barycentric coordinate of p1
    dual2: np.ndarray  # (P, 3) (p - p0) . dual2 = b2
    corner_normals: np.ndarray | None  # (P, 3, 3) unit shading normals, or None when no mesh is smooth
    smooth: np.ndarray | None  # (P,) bool: the corner normals shade the triangle (else it is flat), or None
    st: np.ndarray | None  # (P, 3, 2) corner st, or None when no mesh has st
    uv_per_world: np.ndarray  # (P,) sqrt(st area / world area)
    reference: np.ndarray  # (P, 3) the origin of the mesh's object space: its bounding box's minimum corner
    material: np.ndarray  # (P,) int32


def gamma(n: int, dtype) -> float:
    """pbrt's ``gamma(n) = n u / (1 - n u)``: the relative error bound of n rounded operations (``u`` the unit roundoff)."""
    u = float(np.finfo(dtype).eps) / 2
    return n * u / (1 - n * u)


def dominant_axis(directions: np.ndarray) -> np.ndarray:
    """``(...)`` the axis (0, 1, 2) of each direction's largest magnitude component: pbrt's ``MaxComponentIndex``."""
    magnitude = np.abs(directions)
    x, y, z = magnitude[..., 0], magnitude[..., 1], magnitude[..., 2]
    return np.where(x > y, np.where(x > z, 0, 2), np.where(y > z, 1, 2))


def _edge(ax, ay, bx, by, wide: bool):
    """The 2D edge function ``a.x b.y - a.y b.x`` of transformed corners; exact products in float64 if ``wide``."""
    if wide:
        ax, ay, bx, by = (np.asarray(v, np.float64) for v in (ax, ay, bx, by))
    return ax * by - ay * bx


def watertight_t(origins: np.ndarray, directions: np.ndarray, vertices: np.ndarray, kz: int) -> np.ndarray:
    """Watertight ray-triangle hit parameters, ``+inf`` for a miss (or a hit not conservatively in front).

    ``origins`` and ``directions`` ``(..., 3)`` and ``vertices`` ``(..., 3, 3)``
    (corner, axis) broadcast against each other: ``(N, 1, 3)`` rays with
    ``(1, P, 3, 3)`` triangles give ``(N, P)``; ``(n, 3)`` with ``(n, 3, 3)``
    give ``(n,)`` pairs. Every ray's :func:`dominant_axis` must be ``kz`` (the
    callers group rays by it), so the permutation is plain indexing. Only
    elementwise operations, so a pair's ``t`` is the same bits in either
    form. ``t`` is in the dtype of the inputs.
    """
    dtype = np.result_type(origins, directions, vertices)
    kx = 0 if kz == 2 else kz + 1
    ky = 0 if kx == 2 else kx + 1
    dz = directions[..., kz]
    shear_x, shear_y, shear_z = -directions[..., kx] / dz, -directions[..., ky] / dz, 1 / dz
    corners = []
    for k in range(3):
        corner = vertices[..., k, :]
        pz = corner[..., kz] - origins[..., kz]
        px = corner[..., kx] - origins[..., kx] + shear_x * pz
        py = corner[..., ky] - origins[..., ky] + shear_y * pz
        corners.append((px, py, pz))
    (x0, y0, z0), (x1, y1, z1), (x2, y2, z2) = corners
    e0, e1, e2 = _edge(x1, y1, x2, y2, False), _edge(x2, y2, x0, y0, False), _edge(x0, y0, x1, y1, False)
    if dtype == np.float32:
        on_edge = (e0 == 0) | (e1 == 0) | (e2 == 0)
        if np.any(on_edge):  # pbrt's fallback: the edge functions again from exact float64 products
            e0 = np.where(on_edge, _edge(x1, y1, x2, y2, True).astype(dtype), e0)
            e1 = np.where(on_edge, _edge(x2, y2, x0, y0, True).astype(dtype), e1)
            e2 = np.where(on_edge, _edge(x0, y0, x1, y1, True).astype(dtype), e2)
    inside = ~(((e0 < 0) | (e1 < 0) | (e2 < 0)) & ((e0 > 0) | (e1 > 0) | (e2 > 0)))
    # Few pairs pass the edge test (a ray meets few of many triangles): the rest of the test runs on those only.
    shape = inside.shape
    candidates = np.flatnonzero(inside)
    pick = lambda a: np.broadcast_to(a, shape).reshape(-1)[candidates]  # noqa: E731
    e0, e1, e2, shear_z = pick(e0), pick(e1), pick(e2), pick(shear_z)
    x0, x1, x2, y0, y1, y2 = pick(x0), pick(x1), pick(x2), pick(y0), pick(y1), pick(y2)
    z0, z1, z2 = pick(z0) * shear_z, pick(z1) * shear_z, pick(z2) * shear_z
    det = e0 + e1 + e2
    t_scaled = e0 * z0 + e1 * z1 + e2 * z2
    miss = (det == 0) | ((det < 0) & (t_scaled >= 0)) | ((det > 0) & (t_scaled <= 0))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        inverse = 1 / np.where(det == 0, 1, det)
        t = t_scaled * inverse
        # pbrt's conservative bound on the error of t: a hit within it of the origin may lie behind it.
        max_z = np.maximum(np.maximum(np.abs(z0), np.abs(z1)), np.abs(z2))
        max_x = np.maximum(np.maximum(np.abs(x0), np.abs(x1)), np.abs(x2))
        max_y = np.maximum(np.maximum(np.abs(y0), np.abs(y1)), np.abs(y2))
        delta_z = gamma(3, dtype) * max_z
        delta_x = gamma(5, dtype) * (max_x + max_z)
        delta_y = gamma(5, dtype) * (max_y + max_z)
        delta_e = 2 * (gamma(2, dtype) * max_x * max_y + delta_y * max_x + delta_x * max_y)
        max_e = np.maximum(np.maximum(np.abs(e0), np.abs(e1)), np.abs(e2))
        delta_t = 3 * (gamma(3, dtype) * max_e * max_z + delta_e * max_z + delta_z * max_e) * np.abs(inverse)
        miss |= ~(t > delta_t)
    out = np.full(shape, np.inf, dtype=dtype)
    out.reshape(-1)[candidates] = np.where(miss, np.asarray(np.inf, dtype=dtype), t)
    return out


def _blocks(rows: np.ndarray, per_block: int):
    """``rows`` in consecutive pieces of at most ``per_block``."""
    for start in range(0, len(rows), per_block):
        yield rows[start:start + per_block]


def all_pairs_t(arrays: TriangleArrays, origins: np.ndarray, directions: np.ndarray, leaving: Leaving | None) -> np.ndarray:
    """``(N, P)`` hit parameters of every ray against every triangle (``inf`` for none), the start triangle skipped.

    Rays go through :func:`watertight_t` grouped by their dominant axis, in
    blocks of :data:`PAIRS_PER_BLOCK` pairs, so its temporaries stay small
    whatever N and P.
    """
    n, count = origins.shape[0], arrays.vertices.shape[0]
    t = np.empty((n, count), dtype=origins.dtype)
    axis = dominant_axis(directions)
    vertices = arrays.vertices[None]
    for kz in range(3):
        for rows in _blocks(np.flatnonzero(axis == kz), max(1, PAIRS_PER_BLOCK // max(1, count))):
            t[rows] = watertight_t(origins[rows, None, :], directions[rows, None, :], vertices, kz)
    if leaving is not None:
        rows = np.flatnonzero(leaving.primitive >= 0)
        t[rows, leaving.primitive[rows]] = np.inf  # a ray never meets the flat triangle it leaves
    return t


def pairs_t(arrays: TriangleArrays, origins, directions, index: np.ndarray, leaving: Leaving | None) -> np.ndarray:
    """``(n,)`` hit parameter of ray i against triangle ``index[i]`` (``inf`` for none), the start triangle skipped."""
    t = np.empty(origins.shape[0], dtype=origins.dtype)
    axis = dominant_axis(directions)
    for kz in range(3):
        for rows in _blocks(np.flatnonzero(axis == kz), PAIRS_PER_BLOCK):
            t[rows] = watertight_t(origins[rows], directions[rows], arrays.vertices[index[rows]], kz)
    if leaving is not None:
        t = np.where(leaving.primitive == index, np.asarray(np.inf, dtype=t.dtype), t)
    return t


def barycentrics(arrays: TriangleArrays, index: np.ndarray, points: np.ndarray) -> np.ndarray:
    """``(n, 3)`` barycentric coordinates of points on triangles ``index``, clamped into the triangle."""
    local = points - arrays.vertices[index, 0]
    b1 = np.clip(np.einsum("nk,nk->n", local, arrays.dual1[index]), 0, 1)
    b2 = np.clip(np.einsum("nk,nk->n", local, arrays.dual2[index]), 0, 1 - b1)
    return np.stack([1 - b1 - b2, b1, b2], axis=1)


def shading_normals(arrays: TriangleArrays, index: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """``(n, 3)`` unit normals at barycentric ``weights``: interpolated corner normals on the outward side, else geometric."""
    geometric = arrays.normal[index]
    if arrays.corner_normals is None:
        return geometric
    smooth = np.einsum("nc,nck->nk", weights, arrays.corner_normals[index])
    smooth = np.where((np.einsum("nk,nk->n", smooth, geometric) < 0)[:, None], -smooth, smooth)
    length = np.linalg.norm(smooth, axis=1, keepdims=True)
    # A flat triangle (equal corners) shows its geometric normal exactly; opposite corner normals that
    # cancel leave no direction, and the geometric normal stands in.
    usable = (length[:, 0] > 1e-6) & arrays.smooth[index]
    return np.where(usable[:, None], smooth / np.where(usable[:, None], length, 1), geometric)


def _shaded(normals: np.ndarray, geometric: np.ndarray) -> np.ndarray:
    """``(P,)`` whether a triangle's corner normals shade it: they differ from each other or from its geometric normal.

    A flat triangle (a mesh without normals carries its geometric normal at
    every corner) then shows its geometric normal exactly.
    """
    equal = np.all(normals == normals[:, :1], axis=(1, 2))
    return ~(equal & np.all(np.abs(normals[:, 0] - geometric) <= 1e-9, axis=1))


def _unit_rows(v: np.ndarray) -> np.ndarray:
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


class Triangles(Shape):
    table = "triangles"

    def build(self, table, dtype):
        def cast(array):
            return np.ascontiguousarray(array, dtype=dtype)

        vertices = np.asarray(table.vertices, np.float64)
        edge1, edge2 = vertices[:, 1] - vertices[:, 0], vertices[:, 2] - vertices[:, 0]
        cross = np.cross(edge1, edge2)
        # Scaled to about unit length before the duals, so the products stay in range at any scale (as for planes).
        scaled = cross / np.abs(cross).max(axis=1, keepdims=True)
        dual1, dual2 = np.cross(edge2, scaled), np.cross(scaled, edge1)
        dual1 /= np.einsum("ij,ij->i", dual1, edge1)[:, None]
        dual2 /= np.einsum("ij,ij->i", dual2, edge2)[:, None]
        world_area = np.linalg.norm(cross, axis=1) / 2
        if len(table.st):
            d1, d2 = table.st[:, 1] - table.st[:, 0], table.st[:, 2] - table.st[:, 0]
            st_area = np.abs(d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]) / 2
        else:
            st_area = np.full(len(vertices), 0.5)  # the barycentric (b1, b2) triangle
        reference = np.zeros_like(vertices[:, 0])
        for prim in np.unique(table.prim):
            mine = table.prim == prim
            reference[mine] = vertices[mine].reshape(-1, 3).min(axis=0)
        return TriangleArrays(
            vertices=cast(vertices),
            normal=cast(_unit_rows(scaled)),
            dual1=cast(dual1),
            dual2=cast(dual2),
            corner_normals=cast(table.normals) if len(table.normals) else None,
            smooth=_shaded(table.normals, _unit_rows(scaled)) if len(table.normals) else None,
            st=cast(table.st) if len(table.st) else None,
            uv_per_world=cast(np.sqrt(st_area / world_area)),
            reference=cast(reference),
            material=table.material,
        )

    def translated(self, table, offset):
        return dataclasses.replace(table, vertices=np.asarray(table.vertices, np.float64) - offset)

    def sizes(self, table):
        """One part per mesh: its bounding box's centre and half diagonal, and its median triangle's longest edge.

        The watertight test has no tolerance, so a sliver's thin altitude is no
        feature that rounding breaks; what float32 must resolve is the
        tessellation, whose scale is the typical triangle's size. A mesh of a
        triangle or two can have an edge longer than its box's half diagonal:
        its smallest feature is then taken as its largest.
        """
        vertices = np.asarray(table.vertices, np.float64)
        longest_edge = np.linalg.norm(vertices - np.roll(vertices, 1, axis=1), axis=2).max(axis=1)
        prims = np.unique(table.prim)
        centre, smallest, largest = np.zeros((len(prims), 3)), np.zeros(len(prims)), np.zeros(len(prims))
        for row, prim in enumerate(prims):
            mine = table.prim == prim
            corners = vertices[mine].reshape(-1, 3)
            lo, hi = corners.min(axis=0), corners.max(axis=0)
            centre[row], largest[row] = (lo + hi) / 2, np.linalg.norm(hi - lo) / 2
            smallest[row] = min(np.median(longest_edge[mine]), largest[row])
        return centre, smallest, largest, prims.astype(table.prim.dtype)

    def count(self, arrays: TriangleArrays) -> int:
        return len(arrays.material)

    def bounds(self, arrays: TriangleArrays) -> tuple[np.ndarray, np.ndarray]:
        """``(lo (P, 3), hi (P, 3))``: each triangle's axis-aligned box, exact (its corners are the ones intersected)."""
        return arrays.vertices.min(axis=1), arrays.vertices.max(axis=1)

    def nearest(self, arrays: TriangleArrays, origins, directions, leaving=None) -> Nearest:
        return nearest_of(all_pairs_t(arrays, origins, directions, leaving))

    def nearest_pairs(self, arrays: TriangleArrays, origins, directions, index, leaving=None) -> Nearest:
        """Pairwise: the hit of ray i on triangle ``index[i]``; ``t = inf`` for a miss (the same bits as :meth:`nearest`)."""
        index = np.asarray(index, dtype=np.int64)
        return Nearest(pairs_t(arrays, origins, directions, index, leaving), index)

    def crossings(self, arrays: TriangleArrays, origins, directions, t_max, leaving=None):
        t = all_pairs_t(arrays, origins, directions, leaving)
        yield Crossings((t < t_max[:, None]).astype(np.int8), arrays.material)  # every finite t is > 0

    def crossing_pairs(self, arrays: TriangleArrays, origins, directions, t_max, index, leaving=None):
        """Pairwise shadow crossings: ``(count (n,) int8, material (n,))`` of triangle ``index[i]`` on ``0 < t < t_max[i]``."""
        index = np.asarray(index, dtype=np.int64)
        t = pairs_t(arrays, origins, directions, index, leaving)
        return (t < t_max).astype(np.int8), arrays.material[index]

    def point_error(self, arrays: TriangleArrays, index, hits: Hits, points):
        weights = barycentrics(arrays, index, points)
        corners = arrays.vertices[index]
        spread = gamma(7, points.dtype) * np.abs(weights[:, :, None] * corners).sum(axis=1)  # pbrt's pError, (n, 3)
        geometric = arrays.normal[index]
        along_normal = np.einsum("nk,nk->n", np.abs(geometric), spread)
        # Rays start off along the shading normal: divided by its cosine with the geometric normal,
        # the offset clears the geometric plane by the bound too.
        cosine = np.abs(np.einsum("nk,nk->n", shading_normals(arrays, index, weights), geometric))
        return (along_normal / np.maximum(cosine, 1e-2)).astype(points.dtype, copy=False)

    def surface(self, arrays: TriangleArrays, index, hits: Hits, points):
        weights = barycentrics(arrays, index, points)
        on_triangle = np.einsum("nc,nck->nk", weights, arrays.vertices[index])
        return on_triangle, shading_normals(arrays, index, weights)

    def uv(self, arrays: TriangleArrays, index, hits: Hits, points) -> SurfaceUV:
        weights = barycentrics(arrays, index, points)
        uv = weights[:, 1:] if arrays.st is None else np.einsum("nc,nck->nk", weights, arrays.st[index])
        return SurfaceUV(uv, arrays.uv_per_world[index], points - arrays.reference[index], np.ones_like(weights[:, 0]))

    def material(self, arrays: TriangleArrays, index, hits: Hits):
        return arrays.material[index]

    def drawables(self, table, prim_paths, diffuse_color):
        out = []
        for prim in dict.fromkeys(table.prim.tolist()):  # meshes in table order
            rows = np.flatnonzero(table.prim == prim)
            colors = diffuse_color[table.material[rows]]
            if rows.size <= DRAWN_TRIANGLES_PER_MESH:
                out.extend(polygon_drawable(prim_paths[prim], table.vertices[row], color) for row, color in zip(rows, colors))
            else:
                out.extend(box_outline(prim_paths[prim], table.vertices[rows].reshape(-1, 3), colors.mean(axis=0)))
        return out


def box_outline(prim: str, points: np.ndarray, color) -> list[dict]:
    """The six faces of the axis-aligned bounding box of ``points`` ``(K, 3)``, as outline polygons."""
    lo, hi = points.min(axis=0), points.max(axis=0)
    corner = lambda bits: np.where(np.array(bits, dtype=bool), hi, lo)  # noqa: E731
    faces = []
    for axis in range(3):
        u, v = (axis + 1) % 3, (axis + 2) % 3
        for side in (0, 1):
            square = []
            for a, b in ((0, 0), (1, 0), (1, 1), (0, 1)):
                bits = [0, 0, 0]
                bits[axis], bits[u], bits[v] = side, a, b
                square.append(corner(bits))
            faces.append(polygon_drawable(prim, np.array(square), color, role="operand"))
    return faces


SHAPE = Triangles()
