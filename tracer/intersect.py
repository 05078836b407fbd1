"""Ray-primitive intersection, vectorized over all rays and all primitives of a kind.

Rays are ``origins (N, 3)`` and unit ``directions (N, 3)``; a ray is
``p(t) = o + t d`` with ``t`` in scene units. Each ``*_roots`` function returns
``(N, P)`` arrays of ray parameters, ``+inf`` where a ray misses.

The quadratics are solved without catastrophic cancellation: the discriminant
is computed from the distance of the centre to the ray (``r**2 - |f|**2``, with
``f`` the centre-to-ray offset) instead of ``b**2 - c``, and the two roots as
``q`` and ``c / q`` (Press et al.; Haines et al., Ray Tracing Gems ch. 7).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .csg import boundaries_within, first_boundary, solid_spans
from .scene import EllipsoidArrays, PlaneArrays, RenderScene, SphereArrays, hits_by_kind


def _quadratic_roots(a, b, c, disc):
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


def sphere_roots(origins: np.ndarray, directions: np.ndarray, spheres: SphereArrays):
    """Entry and exit parameters ``(t_near, t_far)``, each ``(N, P)``, for world-space spheres."""
    oc = origins[:, None, :] - spheres.center[None, :, :]
    b = np.einsum("npk,nk->np", oc, directions)
    f = oc - b[..., None] * directions[:, None, :]
    r2 = spheres.radius * spheres.radius
    disc = r2[None, :] - np.einsum("npk,npk->np", f, f)
    c = np.einsum("npk,npk->np", oc, oc) - r2[None, :]
    return _quadratic_roots(np.ones_like(b), b, c, disc)


def ellipsoid_object_rays(origins: np.ndarray, directions: np.ndarray, ellipsoids: EllipsoidArrays):
    """Rays in each ellipsoid's object space (where it is the unit sphere): ``(N, P, 3)`` each.

    The ray parameter ``t`` is the same in both spaces, because the map is
    affine and the object-space direction is not renormalized.
    """
    o_obj = np.einsum("pij,nj->npi", ellipsoids.linear, origins) + ellipsoids.translation[None]
    d_obj = np.einsum("pij,nj->npi", ellipsoids.linear, directions)
    return o_obj, d_obj


def ellipsoid_roots(origins: np.ndarray, directions: np.ndarray, ellipsoids: EllipsoidArrays):
    """``(t_near, t_far)``, each ``(N, P)``, for transformed unit spheres."""
    o_obj, d_obj = ellipsoid_object_rays(origins, directions, ellipsoids)
    a = np.einsum("npk,npk->np", d_obj, d_obj)
    b = np.einsum("npk,npk->np", o_obj, d_obj)
    c = np.einsum("npk,npk->np", o_obj, o_obj) - 1
    f = o_obj - (b / a)[..., None] * d_obj
    disc = a * (1 - np.einsum("npk,npk->np", f, f))
    return _quadratic_roots(a, b, c, disc)


def plane_roots(origins: np.ndarray, directions: np.ndarray, planes: PlaneArrays):
    """``(N, P)`` parameters of bounded-plane hits: the plane test, then the containment test.

    The plane test solves ``(o + t d - c) . n = 0``; the containment test
    expresses the hit in the parallelogram's own coordinates
    ``a = (p - c) . dual_u``, ``b = (p - c) . dual_v`` and keeps ``|a|, |b| <= 1``.
    Every dot product with a plane's vectors is one ``(N, 3) @ (3, P)`` product.
    """
    denom = directions @ planes.normal.T
    numer = planes.offset[None, :] - origins @ planes.normal.T
    parallel = denom == 0
    t = numer / np.where(parallel, 1, denom)
    a = origins @ planes.dual_u.T - planes.center_u[None, :] + t * (directions @ planes.dual_u.T)
    b = origins @ planes.dual_v.T - planes.center_v[None, :] + t * (directions @ planes.dual_v.T)
    inside = (np.abs(a) <= 1) & (np.abs(b) <= 1) & ~parallel
    return np.where(inside, t, np.asarray(np.inf, dtype=t.dtype))


def _first_positive(t_near: np.ndarray, t_far: np.ndarray) -> np.ndarray:
    """The nearest root in front of the origin (``t > 0``), per ray and primitive."""
    inf = np.asarray(np.inf, dtype=t_near.dtype)
    return np.where(t_near > 0, t_near, np.where(t_far > 0, t_far, inf))


@dataclass
class Hits:
    """Nearest hits of N rays. ``primitive`` is a global id, ``-1`` for a miss.

    For hits on CSG solids, ``leaf`` is the operand whose surface was hit and
    ``flip`` whether the solid's outward normal is that surface's reversed
    (``leaf`` is -1 elsewhere).
    """

    t: np.ndarray  # (N,)
    primitive: np.ndarray  # (N,) int64
    leaf: np.ndarray | None = None  # (N,) int64
    flip: np.ndarray | None = None  # (N,) bool

    @property
    def hit(self) -> np.ndarray:
        return self.primitive >= 0

    def subset(self, index) -> "Hits":
        pick = lambda a: None if a is None else a[index]  # noqa: E731
        return Hits(self.t[index], self.primitive[index], pick(self.leaf), pick(self.flip))


def csg_leaf_roots(scene: RenderScene, origins: np.ndarray, directions: np.ndarray):
    """``(near, far)`` of every CSG leaf, ``(N, L)``."""
    return ellipsoid_roots(origins, directions, scene.csg.leaves)


def csg_solid_spans(scene: RenderScene, origins: np.ndarray, directions: np.ndarray):
    """Root spans of every CSG solid: a list of :class:`whitted.tracer.csg.Spans`."""
    roots = csg_leaf_roots(scene, origins, directions)
    return [solid_spans(scene.csg.table, solid, roots)[0] for solid in range(scene.kind_counts["csg"])]


def _candidates(scene: RenderScene, origins: np.ndarray, directions: np.ndarray):
    """Per kind present: ``(kind, (N, P) parameter of the first hit in front)``."""
    if scene.spheres is not None:
        yield "spheres", _first_positive(*sphere_roots(origins, directions, scene.spheres))
    if scene.ellipsoids is not None:
        yield "ellipsoids", _first_positive(*ellipsoid_roots(origins, directions, scene.ellipsoids))
    if scene.planes is not None:
        t = plane_roots(origins, directions, scene.planes)
        yield "planes", np.where(t > 0, t, np.asarray(np.inf, dtype=t.dtype))


def nearest_hits(scene: RenderScene, origins: np.ndarray, directions: np.ndarray) -> Hits:
    """The closest hit in front of each ray, over every primitive kind present."""
    n = origins.shape[0]
    rows = np.arange(n)
    best_t = np.full(n, np.inf, dtype=scene.dtype)
    best = np.full(n, -1, dtype=np.int64)
    for kind, t in _candidates(scene, origins, directions):
        if t.shape[1] == 0:
            continue
        index = np.argmin(t, axis=1)
        t_min = t[rows, index]
        closer = t_min < best_t
        best_t = np.where(closer, t_min, best_t)
        best = np.where(closer, index + scene.kind_offsets[kind], best)
    if scene.csg is None:
        return Hits(best_t, best)
    leaf = np.full(n, -1, dtype=np.int64)
    flip = np.zeros(n, dtype=bool)
    for solid, spans in enumerate(csg_solid_spans(scene, origins, directions)):
        t, solid_leaf, solid_flip, _ = first_boundary(spans)
        closer = t < best_t
        best_t = np.where(closer, t, best_t)
        best = np.where(closer, scene.kind_offsets["csg"] + solid, best)
        leaf = np.where(closer, solid_leaf, leaf)
        flip = np.where(closer, solid_flip, flip)
    return Hits(best_t, best, leaf, flip)


def csg_span_records(scene: RenderScene, origins: np.ndarray, directions: np.ndarray, hits: Hits) -> dict[int, dict]:
    """For rays that hit a CSG solid: each operand's span and the solid's spans (for ray trees).

    Returns ``{row: {"solid", "operand", "operands": [(leaf, t0, t1) or (leaf, None, None)],
    "spans": [(t0, t1), ...]}}`` with ``solid`` the solid's index and leaves as leaf indices.
    """
    records: dict[int, dict] = {}
    if scene.csg is None or hits.leaf is None:
        return records
    table = scene.csg.table
    first = scene.kind_offsets["csg"]
    for solid in np.unique(hits.primitive[hits.leaf >= 0]) - first:
        rows = np.flatnonzero(hits.primitive == first + solid)
        near, far = csg_leaf_roots(scene, origins[rows], directions[rows])
        root, _ = solid_spans(table, int(solid), (near, far))
        nodes = range(int(table.first_node[solid]), int(table.root[solid]) + 1)
        leaves = [int(table.node_leaf[k]) for k in nodes if table.node_leaf[k] >= 0]
        for i, row in enumerate(rows):
            operands = [
                (leaf, float(near[i, leaf]), float(far[i, leaf])) if np.isfinite(near[i, leaf]) else (leaf, None, None)
                for leaf in leaves
            ]
            spans = [(float(a), float(b)) for a, b in zip(root.start[i], root.end[i]) if np.isfinite(a)]
            records[int(row)] = {"solid": int(solid), "operand": int(hits.leaf[row]), "operands": operands, "spans": spans}
    return records


def hit_materials(scene: RenderScene, hits: Hits) -> np.ndarray:
    """Material row of each hit (all hits must be real); a CSG hit takes its leaf's."""
    material = scene.primitive_material[hits.primitive]
    if hits.leaf is not None:
        on_csg = hits.leaf >= 0
        material = np.where(on_csg, scene.csg.leaf_material[np.where(on_csg, hits.leaf, 0)], material)
    return material


def first_blockers(scene: RenderScene, origins: np.ndarray, directions: np.ndarray, t_max: np.ndarray):
    """The first primitive on each segment ``0 < t < t_max`` and its ``t``; ``(-1, inf)`` if none.

    Used to explain shadow verdicts in ray trees; the verdict itself comes from
    :func:`segment_crossings`.
    """
    hits = nearest_hits(scene, origins, directions)
    inside = hits.hit & (hits.t < t_max)
    inf = np.asarray(np.inf, dtype=hits.t.dtype)
    return np.where(inside, hits.primitive, -1), np.where(inside, hits.t, inf)


def segment_crossings(scene: RenderScene, origins: np.ndarray, directions: np.ndarray, t_max: np.ndarray):
    """Per kind present: ``(kind, (N, P) int8)``, how many surfaces of each primitive ``0 < t < t_max`` crosses.

    A sphere or ellipsoid counts 2 when the segment passes through it and 1
    when the segment starts or ends inside it; a bounded plane counts 1.
    """
    limit = t_max[:, None]
    for kind in ("spheres", "ellipsoids"):
        table = getattr(scene, kind)
        if table is None:
            continue
        roots = sphere_roots if kind == "spheres" else ellipsoid_roots
        near, far = roots(origins, directions, table)
        inside_near = (near > 0) & (near < limit)
        inside_far = (far > 0) & (far < limit)
        yield kind, inside_near.astype(np.int8) + inside_far.astype(np.int8)
    if scene.planes is not None:
        t = plane_roots(origins, directions, scene.planes)
        yield "planes", ((t > 0) & (t < limit)).astype(np.int8)


def csg_crossings(scene: RenderScene, origins: np.ndarray, directions: np.ndarray, t_max: np.ndarray):
    """Per CSG solid: ``(mask (N, B), leaves (N, B))`` of its boundaries with ``0 < t < t_max``."""
    for spans in csg_solid_spans(scene, origins, directions):
        yield boundaries_within(spans, t_max)


def surface_geometry(scene: RenderScene, origins: np.ndarray, directions: np.ndarray, hits: Hits):
    """Hit points and unit outward normals ``(N, 3)`` for rays that hit (``hits.hit`` all true).

    Points are projected back onto the surface they hit, which removes most
    of the rounding error of ``o + t d`` before secondary rays leave them.
    """
    point = origins + hits.t[:, None] * directions
    normal = np.zeros_like(point)
    for kind, mask, index in hits_by_kind(scene, hits.primitive):
        table = getattr(scene, kind)
        p = point[mask]
        if kind == "csg":
            # The surface of the operand that bounds the span; reversed for subtracted operands.
            index = hits.leaf[mask]
            table = scene.csg.leaves
            kind = "ellipsoids"
        if kind == "spheres":
            radial = p - table.center[index]
            n = radial / np.linalg.norm(radial, axis=1, keepdims=True)
            point[mask] = table.center[index] + table.radius[index, None] * n
        elif kind == "ellipsoids":
            linear = table.linear[index]
            p_obj = np.einsum("nij,nj->ni", linear, p) + table.translation[index]
            p_obj /= np.linalg.norm(p_obj, axis=1, keepdims=True)
            # Back to world space through the inverse of the world-to-object map.
            point[mask] = np.linalg.solve(linear, (p_obj - table.translation[index])[..., None])[..., 0]
            n = np.einsum("nji,nj->ni", linear, p_obj)  # inverse transpose of object-to-world
            n /= np.linalg.norm(n, axis=1, keepdims=True)
            if hits.leaf is not None:
                n = np.where(hits.flip[mask][:, None], -n, n)
        else:
            n = table.normal[index]
            height = np.einsum("nk,nk->n", p - table.center[index], n)
            point[mask] = p - height[:, None] * n
        normal[mask] = n
    return point, normal
