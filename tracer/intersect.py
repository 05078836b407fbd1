"""Rays against the whole scene, vectorized over all rays and all primitives of a kind.

Rays are ``origins (N, 3)`` and unit ``directions (N, 3)``; a ray is
``p(t) = o + t d`` with ``t`` in scene units. Each function here loops over
the primitive kinds present (the registry :data:`whitted.tracer.shapes.SHAPES`,
in global-id order) and leaves the geometry of a kind to its module.

Two paths give the same hits and shadows, bit for bit. *Brute force* tests
every ray against every primitive of a kind, ``(N, P)`` at once, the rays in
chunks (:data:`RAY_PRIMITIVE_BUDGET`) so memory does not grow with rays x
primitives. When the render scene has a BVH (:mod:`whitted.tracer.bvh`,
large scenes), all rays of a generation walk it together instead: a
*frontier* of (ray, node) pairs, box-tested at once, pairs that miss or
enter beyond the ray's best hit dropped, interior nodes replaced by their
children and leaves expanded to (ray, primitive) pairs, which each kind tests
with its pairwise methods (``nearest_pairs``, ``crossing_pairs``), whose
arithmetic is that of its ``(N, P)`` ones.
"""

from __future__ import annotations

import numpy as np

from .bvh import BVH, ray_pads, segments, slab_entries
from .scene import RenderScene, hits_by_kind
from .shapes import SHAPES
from .shapes.base import Crossings, Hits, Leaving, Nearest

__all__ = [
    "Hits", "Leaving", "nearest_hits", "hit_materials", "first_blockers", "segment_crossings", "surface_geometry",
    "point_errors", "hit_records",
]


def _within_kind(scene: RenderScene, kind: str, leaving: Leaving | None) -> Leaving | None:
    """``leaving`` with global ids turned into indices within ``kind`` (-1 for the rays that leave another kind)."""
    if leaving is None:
        return None
    first = scene.kind_offsets[kind]
    mine = (leaving.primitive >= first) & (leaving.primitive < first + scene.kind_counts[kind])
    return Leaving(np.where(mine, leaving.primitive - first, -1), leaving.inward)


RAY_PRIMITIVE_BUDGET = 1 << 20
"""The most (ray, primitive) pairs one kind's intersection works on at once.

A kind's tests make temporaries of a few columns per pair (``(rays,
primitives, 3)`` float64 and the like), so rays go through in chunks of
``RAY_PRIMITIVE_BUDGET // primitives`` (at least one ray): some 25 MiB per
float64 column of temporaries, whatever the number of rays or primitives.
Normal scenes (tens of primitives, 16,384-sample tiles) fit in one chunk.
"""


def ray_chunks(ray_count: int, primitive_count: int) -> list[slice]:
    """Slices of ``ray_count`` rays, each at most :data:`RAY_PRIMITIVE_BUDGET` pairs with ``primitive_count`` primitives."""
    per_chunk = max(1, RAY_PRIMITIVE_BUDGET // max(1, primitive_count))
    return [slice(start, min(start + per_chunk, ray_count)) for start in range(0, ray_count, per_chunk)] or [slice(0, 0)]


def _chunk_of(leaving: Leaving | None, chunk: slice) -> Leaving | None:
    return None if leaving is None else Leaving(leaving.primitive[chunk], leaving.inward[chunk])


def _kind_nearest(shape, arrays, origins: np.ndarray, directions: np.ndarray, leaving: Leaving | None) -> Nearest:
    """``shape.nearest`` over the rays in budgeted chunks (the same values as in one call)."""
    chunks = ray_chunks(origins.shape[0], shape.count(arrays))
    if len(chunks) == 1:
        return shape.nearest(arrays, origins, directions, leaving)
    parts = [shape.nearest(arrays, origins[c], directions[c], _chunk_of(leaving, c)) for c in chunks]
    joined = lambda name: None if getattr(parts[0], name) is None else np.concatenate([getattr(p, name) for p in parts])  # noqa: E731
    return Nearest(joined("t"), joined("index"), joined("leaf"), joined("flip"))


def _kind_crossings(shape, arrays, origins: np.ndarray, directions: np.ndarray, t_max: np.ndarray, leaving: Leaving | None):
    """``shape.crossings`` over the rays in budgeted chunks.

    In one chunk, the kind's own :class:`Crossings` pass through unchanged.
    Over several, each chunk's non-zero counts are gathered, so the result
    is ``(N, K)`` with a per-ray ``material``, K the most surfaces any one
    segment crosses (zero counts pad the rest): memory bounded by the work,
    not by rays x primitives.
    """
    chunks = ray_chunks(origins.shape[0], shape.count(arrays))
    if len(chunks) == 1:
        yield from shape.crossings(arrays, origins, directions, t_max, leaving)
        return
    rows, columns, counts, materials = [], [], [], []
    for c in chunks:
        for part in shape.crossings(arrays, origins[c], directions[c], t_max[c], _chunk_of(leaving, c)):
            ray, column = np.nonzero(part.count)
            rows.append(ray + c.start)
            columns.append(column)
            counts.append(part.count[ray, column])
            material = part.material
            materials.append(material[column] if material.ndim == 1 else material[ray, column])
    yield packed_crossings(origins.shape[0], _joined(rows), [_joined(columns)], _joined(counts, np.int8), _joined(materials))


def _joined(parts: list, dtype=np.int64) -> np.ndarray:
    return np.concatenate(parts) if parts else np.zeros(0, dtype=dtype)


def packed_crossings(n: int, ray: np.ndarray, keys: list, count: np.ndarray, material: np.ndarray) -> Crossings:
    """The ``(n, K)`` :class:`Crossings` of single crossings ``(ray, count, material)``, each ``(m,)``, non-zero counts.

    Each ray's crossings fill its row in the order of ``keys`` (arrays ``(m,)``,
    the first most significant: the primitive, then its surface), the order in
    which the kind's own :class:`Crossings` has its columns, so the
    transmissive rule multiplies the same factors in the same order. K is the
    most crossings of any one ray (zero counts pad the rest): memory bounded
    by the work, not by rays x primitives.
    """
    order = np.lexsort([*reversed(keys), ray])
    row = ray[order]
    first = np.searchsorted(row, np.arange(n))
    slot = np.arange(row.shape[0]) - first[row]  # the k-th crossing of its ray
    width = max(int(slot.max(initial=-1)) + 1, 1)
    packed_count = np.zeros((n, width), dtype=np.int8)
    packed_material = np.zeros((n, width), dtype=np.int64)
    packed_count[row, slot] = count[order]
    packed_material[row, slot] = material[order]
    return Crossings(packed_count, packed_material)


FRONTIER_BUDGET = 1 << 16
"""The most (ray, node) pairs one step of a BVH traversal box-tests at once.

A step makes a few ``(pairs, 3)`` temporaries (some 1.5 MiB per float64
column), and expands the leaves it reaches to at most
``FRONTIER_BUDGET * MAX_LEAF`` (ray, primitive) pairs: tens of MiB whatever
the numbers of rays and primitives. Larger frontiers wait on a stack.
"""


FRONTIER_MERGE = 1 << 13
"""A frontier smaller than this takes the next ones of the stack along (fewer, fuller steps)."""


def leaf_pairs(bvh: BVH, origins: np.ndarray, directions: np.ndarray, limit: np.ndarray, done: np.ndarray | None = None):
    """Yield ``(ray, primitive)`` pairs ``(m,)``: each ray with the primitives (global ids) of the leaves its segment enters.

    The rays walk the tree together, one frontier of (ray, node) pairs at a
    time. A pair is dropped when the ray misses the node's box, the box lies
    behind the origin or is entered beyond ``limit[ray]`` (``(N,)``: the best
    hit so far, or the segment's end), or ``done[ray]`` (``(N,)`` bool, or
    ``None``). Both are read at every step, so the caller tightens them while
    the walk goes on. Interior nodes give two frontiers, each ray's nearer
    children (by the sign of its direction along the split axis) walked
    before the farther ones, so hits found near cut the walk far away, as in
    pbrt's depth-first traversal; small frontiers are merged
    (:data:`FRONTIER_MERGE`), so the steps stay few and full.
    """
    n = origins.shape[0]
    with np.errstate(divide="ignore"):
        inverse = 1 / directions
    pads = ray_pads(origins)
    negative = directions < 0
    stack = [(np.arange(n), np.zeros(n, dtype=np.int64))]
    while stack:
        ray, node = stack.pop()
        while ray.shape[0] < FRONTIER_MERGE and stack:
            more_ray, more_node = stack.pop()
            ray, node = np.concatenate([ray, more_ray]), np.concatenate([node, more_node])
        if ray.shape[0] > FRONTIER_BUDGET:
            stack.append((ray[FRONTIER_BUDGET:], node[FRONTIER_BUDGET:]))
            ray, node = ray[:FRONTIER_BUDGET], node[:FRONTIER_BUDGET]
        if done is not None:
            ray, node = ray[~done[ray]], node[~done[ray]]
        enter, exit_ = slab_entries(bvh, origins[ray], inverse[ray], pads[ray], node)
        keep = ~((enter > exit_) | (exit_ < 0) | (enter > limit[ray]))  # NaN (no verdict) keeps the pair
        ray, node = ray[keep], node[keep]
        is_leaf = bvh.count[node] > 0
        inner_ray, inner = ray[~is_leaf], node[~is_leaf]
        if inner.size:
            second = negative[inner_ray, bvh.axis[inner]]  # going down the split axis, the second child is nearer
            stack.append((inner_ray, bvh.first[inner] + ~second))  # the farther children wait below
            stack.append((inner_ray, bvh.first[inner] + second))
        leaf_ray, leaf = ray[is_leaf], node[is_leaf]
        if leaf.size:
            segment, _, local = segments(bvh.count[leaf])
            yield leaf_ray[segment], bvh.primitives[bvh.first[leaf][segment] + local]


def _pairs_by_kind(scene: RenderScene, ray: np.ndarray, primitive: np.ndarray, leaving: Leaving | None):
    """Yield ``(kind, shape, arrays, rows, index, leaving within the kind)`` for the (ray, primitive) pairs of each kind."""
    for kind, mask, index in hits_by_kind(scene, primitive):
        rows = ray[mask]
        within = None if leaving is None else _within_kind(scene, kind, Leaving(leaving.primitive[rows], leaving.inward[rows]))
        yield kind, SHAPES[kind], scene.primitives[kind], rows, index, within


def _keep_nearest(best: Hits, ray: np.ndarray, primitive: np.ndarray, found: Nearest) -> None:
    """Fold pairwise hits into ``best`` (in place): the nearest ``t`` per ray, ties to the lower global id."""
    t = found.t
    better = (t < best.t[ray]) | ((t == best.t[ray]) & (primitive < best.primitive[ray]))
    ray, t, primitive = ray[better], t[better], primitive[better]
    order = np.lexsort((primitive, t, ray))
    first = order[np.concatenate([[True], ray[order][1:] != ray[order][:-1]])] if order.size else order
    rows = ray[first]
    best.t[rows], best.primitive[rows] = t[first], primitive[first]
    if best.leaf is not None:
        best.leaf[rows] = -1 if found.leaf is None else found.leaf[better][first]
        best.flip[rows] = False if found.flip is None else found.flip[better][first]


def _bvh_nearest(scene: RenderScene, origins: np.ndarray, directions: np.ndarray, leaving: Leaving | None) -> Hits:
    """:func:`nearest_hits` through the scene's BVH."""
    n = origins.shape[0]
    parts = any(SHAPES[kind].has_parts for kind in scene.primitives)
    best = Hits(
        np.full(n, np.inf, dtype=scene.dtype), np.full(n, -1, dtype=np.int64),
        np.full(n, -1, dtype=np.int64) if parts else None, np.zeros(n, dtype=bool) if parts else None,
    )
    for ray, primitive in leaf_pairs(scene.bvh, origins, directions, best.t):
        for kind, shape, arrays, rows, index, within in _pairs_by_kind(scene, ray, primitive, leaving):
            found = shape.nearest_pairs(arrays, origins[rows], directions[rows], index, within)
            _keep_nearest(best, rows, index + scene.kind_offsets[kind], found)
    return best


def _bvh_crossings(scene: RenderScene, origins: np.ndarray, directions: np.ndarray, t_max: np.ndarray, leaving: Leaving | None):
    """:func:`segment_crossings` through the scene's BVH.

    ``opaque`` rule: one :class:`Crossings` ``(N, 1)``, 1 where a segment is
    blocked; a ray leaves the walk at its first blocker. ``transmissive``:
    one per kind with crossings, gathered in the kind's own column order
    (:func:`packed_crossings`).
    """
    n = origins.shape[0]
    opaque = not scene.transmissive_shadows
    blocked = np.zeros(n, dtype=bool)
    found: dict[str, list] = {}
    for ray, primitive in leaf_pairs(scene.bvh, origins, directions, t_max, blocked if opaque else None):
        for kind, shape, arrays, rows, index, within in _pairs_by_kind(scene, ray, primitive, leaving):
            count, material = shape.crossing_pairs(arrays, origins[rows], directions[rows], t_max[rows], index, within)
            count = count.reshape(rows.shape[0], -1)
            if opaque:
                blocked[rows[count.any(axis=1)]] = True
                continue
            pair, column = np.nonzero(count)
            material = material.reshape(rows.shape[0], -1)
            found.setdefault(kind, []).append((rows[pair], index[pair], column, count[pair, column], material[pair, column]))
    if opaque:
        yield Crossings(blocked[:, None].astype(np.int8), np.zeros(1, dtype=np.int64))
        return
    for kind in scene.primitives:  # registry order, as the brute force multiplies
        if kind in found:
            ray, index, column, count, material = (np.concatenate(part) for part in zip(*found[kind]))
            yield packed_crossings(n, ray, [index, column], count, material)


def _hits_by_shape(scene: RenderScene, hits: Hits):
    """Yield ``(shape, arrays, mask, index, hits of the kind)`` for each kind with hits."""
    for kind, mask, index in hits_by_kind(scene, hits.primitive):
        yield SHAPES[kind], scene.primitives[kind], mask, index, hits.subset(mask)


def nearest_hits(scene: RenderScene, origins: np.ndarray, directions: np.ndarray, leaving: Leaving | None = None) -> Hits:
    """The closest hit in front of each ray, over every primitive kind present.

    ``leaving`` (global ids) names the surface each ray starts on, which it
    cannot meet again (see :class:`whitted.tracer.shapes.base.Leaving`).
    Ties go to the kind first in the registry, then to the lower index (the
    prim order of the scene file within a kind): coplanar surfaces show the
    first one, the same way at every pixel. With a BVH the rays walk it
    (:func:`leaf_pairs`), with the same result.
    """
    if scene.bvh is not None:
        return _bvh_nearest(scene, origins, directions, leaving)
    n = origins.shape[0]
    best_t = np.full(n, np.inf, dtype=scene.dtype)
    best = np.full(n, -1, dtype=np.int64)
    leaf = flip = None
    for kind, arrays in scene.primitives.items():
        found = _kind_nearest(SHAPES[kind], arrays, origins, directions, _within_kind(scene, kind, leaving))
        closer = found.t < best_t
        best_t = np.where(closer, found.t, best_t)
        best = np.where(closer, found.index + scene.kind_offsets[kind], best)
        if found.leaf is not None and leaf is None:
            leaf = np.full(n, -1, dtype=np.int64)
            flip = np.zeros(n, dtype=bool)
        if leaf is not None:
            leaf = np.where(closer, -1 if found.leaf is None else found.leaf, leaf)
            flip = np.where(closer, False if found.flip is None else found.flip, flip)
    return Hits(best_t, best, leaf, flip)


def hit_records(scene: RenderScene, origins: np.ndarray, directions: np.ndarray, hits: Hits) -> dict[int, dict]:
    """Extra facts about hits, for ray trees: ``{row: record}`` from each kind's ``hit_records``.

    Today only CSG solids record anything: each operand's span and the
    solid's spans along the ray (see :meth:`whitted.tracer.shapes.csg.Csg.hit_records`).
    """
    records: dict[int, dict] = {}
    for kind, arrays in scene.primitives.items():
        records.update(SHAPES[kind].hit_records(arrays, scene.kind_offsets[kind], origins, directions, hits))
    return records


def hit_materials(scene: RenderScene, hits: Hits) -> np.ndarray:
    """Material row of each hit ``(N,)``; all hits must be real. A CSG hit takes its operand's."""
    material = np.zeros(hits.primitive.shape[0], dtype=np.int32)
    for shape, arrays, mask, index, kind_hits in _hits_by_shape(scene, hits):
        material[mask] = shape.material(arrays, index, kind_hits)
    return material


def first_blockers(scene: RenderScene, origins: np.ndarray, directions: np.ndarray, t_max: np.ndarray, leaving: Leaving | None = None):
    """The first primitive on each segment ``0 < t < t_max`` and its ``t``; ``(-1, inf)`` if none.

    Used to explain shadow verdicts in ray trees; the verdict itself comes from
    :func:`segment_crossings`.
    """
    hits = nearest_hits(scene, origins, directions, leaving)
    inside = hits.hit & (hits.t < t_max)
    inf = np.asarray(np.inf, dtype=hits.t.dtype)
    return np.where(inside, hits.primitive, -1), np.where(inside, hits.t, inf)


def segment_crossings(scene: RenderScene, origins: np.ndarray, directions: np.ndarray, t_max: np.ndarray, leaving: Leaving | None = None):
    """Yield :class:`whitted.tracer.shapes.base.Crossings`: the surfaces each segment ``0 < t < t_max`` crosses.

    A sphere or ellipsoid counts 2 when the segment passes through it and 1
    when the segment starts or ends inside it; a bounded plane counts 1; a
    CSG solid counts each boundary of its spans. With a BVH the segments
    walk it (:func:`_bvh_crossings`), with the same shadows.
    """
    if scene.bvh is not None:
        yield from _bvh_crossings(scene, origins, directions, t_max, leaving)
        return
    for kind, arrays in scene.primitives.items():
        yield from _kind_crossings(SHAPES[kind], arrays, origins, directions, t_max, _within_kind(scene, kind, leaving))


def surface_geometry(scene: RenderScene, origins: np.ndarray, directions: np.ndarray, hits: Hits):
    """Hit points and unit outward normals ``(N, 3)`` for rays that hit (``hits.hit`` all true).

    Points are projected back onto the surface they hit, which removes most
    of the rounding error of ``o + t d`` before secondary rays leave them.
    """
    point = origins + hits.t[:, None] * directions
    normal = np.zeros_like(point)
    for shape, arrays, mask, index, kind_hits in _hits_by_shape(scene, hits):
        point[mask], normal[mask] = shape.surface(arrays, index, kind_hits, point[mask])
    return point, normal


def point_errors(scene: RenderScene, hits: Hits, points: np.ndarray) -> np.ndarray:
    """``(N,)`` how far rays spawned at the hit ``points`` start off the surface (each kind's ``point_error``)."""
    error = np.zeros(points.shape[0], dtype=points.dtype)
    for shape, arrays, mask, index, kind_hits in _hits_by_shape(scene, hits):
        error[mask] = shape.point_error(arrays, index, kind_hits, points[mask])
    return error

