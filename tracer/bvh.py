"""A bounding volume hierarchy over all primitives of a render scene, built with NumPy one tree level at a time.

The tree is pbrt-v4's ``BVHAggregate`` (binned surface area heuristic), built
breadth first: every node of a level is split at once, with the primitives of
each node binned along each axis (:data:`BINS` bins of its centroid bounds),
the bins' counts and boxes scanned from both ends, and the cheapest split by
the heuristic taken, so the work is a few NumPy passes over the primitives per
level, never a Python loop per primitive or per node. It is flattened into node
arrays: a node is a leaf of ``count > 0`` primitives
``primitives[first : first + count]`` (global ids), or an interior node
(``count == 0``) whose two children are nodes ``first`` and ``first + 1``,
split along ``axis`` (so a ray going up that axis meets ``first`` first).

The boxes are padded for rounding (:func:`padded`, :func:`ray_pads`) so that
a box test does not reject a hit that a primitive's own arithmetic finds a
few ulps outside the primitive's true box: traversing the tree then gives
the same hits, bit for bit, as testing every primitive
(:mod:`whitted.tracer.intersect`; ``tests/test_bvh.py`` checks it on
random scenes of every kind). A primitive test that erred by more than the
padding (a grazing hit on an extremely thin ellipsoid seen from very far)
is the one way the two could differ.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

BVH_MIN_PRIMITIVES = 16
"""Render scenes with at least this many primitives get a BVH (unless told otherwise).

The measured crossover (``benchmarks/bench_bvh.py --counts 4 8 16 32 64
--scenes cornell_room.usda whitted_1980.usda``, 320x240, depth 1): with 4
to 8 random spheres the two are level (0.9x to 1.3x, within the noise), from 16
on the tree wins (1.3x to 1.4x at 16, 2.2x to 2.5x at 32); the Cornell room
(8 primitives, 5 of them walls that every ray's box test enters) is 1.6x
slower with it, the showcase ``whitted_1980.usda`` (66) 2.4x to 3.4x faster.
"""

BINS = 12
"""Bins per axis of the surface area heuristic (pbrt-v4 uses 12)."""

MAX_LEAF = 4
"""The most primitives in a leaf; larger nodes are always split (by halves when their centroids coincide)."""

TRAVERSAL_COST = 0.5
"""Cost of visiting a node relative to testing one primitive, in the surface area heuristic (pbrt-v4's 1/2)."""

COMPILED_BUILD_MIN_PRIMITIVES = 1000
"""From this many primitives :func:`build_bvh` builds the tree with the compiled engine where it is built:
the same nodes (:func:`whitted.tracer.compiled.build_bvh_arrays`), 7 times faster at 100,000 spheres."""

PAD_ULPS = 64
"""Box padding, in units of the working dtype's epsilon times the magnitude of the coordinates involved.

Covers the rounding of the slab test and of the primitives' own tests near
a box face (a grazing hit computed a few ulps outside the true surface).
"""


@dataclass(frozen=True)
class BVH:
    """A flattened BVH: ``M`` nodes over ``P`` primitives (global ids), boxes in the working dtype."""

    lo: np.ndarray  # (M, 3) node box corners, padded (see padded)
    hi: np.ndarray  # (M, 3)
    first: np.ndarray  # (M,) int64: the first child (interior) or the first position in primitives (leaf)
    count: np.ndarray  # (M,) int64: primitives of a leaf, 0 for an interior node
    axis: np.ndarray  # (M,) int8: an interior node's split axis; its first child holds the lower centroids along it
    primitives: np.ndarray  # (P,) int64: global primitive ids in leaf order
    depth: int  # levels of the tree (1 for a single leaf)

    @property
    def leaves(self) -> np.ndarray:
        """Node ids of the leaves."""
        return np.flatnonzero(self.count > 0)


def surface_area(lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """Surface areas of boxes whose corners are ``(3, ...)`` (coordinates first); 0 for empty boxes (``lo > hi``)."""
    size = np.maximum(hi - lo, 0)  # an empty box is (inf, -inf): -inf, clipped
    return 2 * (size[0] * size[1] + size[1] * size[2] + size[2] * size[0])


def running(op, a: np.ndarray) -> np.ndarray:
    """``op.accumulate(a, axis=1)`` as a loop over that (short) axis: whole slabs per step, many times faster."""
    out = np.empty_like(a)
    out[:, 0] = a[:, 0]
    for j in range(1, a.shape[1]):
        op(out[:, j - 1], a[:, j], out=out[:, j])
    return out


def segments(counts: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(segment, offset, local)`` for consecutive runs of ``counts`` (all > 0) items.

    ``segment (total,)`` is each item's run, ``offset (runs,)`` where each run
    starts, ``local (total,)`` each item's place within its run.
    """
    offset = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
    segment = np.repeat(np.arange(counts.shape[0]), counts)
    return segment, offset, np.arange(segment.shape[0]) - offset[segment]


def _split_costs(lo, hi, centroid, segment, counts, cmin, extent):
    """Binned SAH over the open nodes: ``(cost (k,), axis (k,), bin (k,), bins (total, 3))``.

    A split after bin ``s`` of ``axis`` sends the primitives of bins ``<= s``
    left. ``cost`` is ``inf`` for a node with no split that leaves both sides
    non-empty (its centroids all coincide).
    """
    k = counts.shape[0]
    n_bins = int(np.clip(counts.max(), 2, BINS))  # deep levels of small nodes need fewer bins
    with np.errstate(invalid="ignore", divide="ignore"):
        scaled = (centroid - cmin[segment]) / extent[segment] * n_bins
    bins = np.clip(np.where(extent[segment] > 0, scaled, 0), 0, n_bins - 1).astype(np.int64)  # (total, 3)
    # Cells ordered (bin, node, axis): the scans along the bins run over whole (node, axis) slabs at a time.
    key = (bins * k + segment[:, None]) * 3 + np.arange(3)  # (total, 3)
    cells = n_bins * k * 3
    bin_count = np.bincount(key.ravel(), minlength=cells).reshape(n_bins, k, 3)
    bin_lo = np.full((3, cells), np.inf)  # (coordinate, cell), contiguous per coordinate for ufunc.at
    bin_hi = np.full((3, cells), -np.inf)
    for axis in range(3):
        for c in range(3):
            np.minimum.at(bin_lo[c], key[:, axis], lo[:, c])
            np.maximum.at(bin_hi[c], key[:, axis], hi[:, c])
    bin_lo = bin_lo.reshape(3, n_bins, k, 3)
    bin_hi = bin_hi.reshape(3, n_bins, k, 3)
    # Left side of the split after bin s: bins 0..s; right side: bins s+1..n_bins-1.
    left_count = np.cumsum(bin_count, axis=0)[:-1]
    right_count = counts[None, :, None] - left_count
    left_area = surface_area(running(np.minimum, bin_lo), running(np.maximum, bin_hi))[:-1]
    right_lo = running(np.minimum, bin_lo[:, ::-1])[:, ::-1]
    right_hi = running(np.maximum, bin_hi[:, ::-1])[:, ::-1]
    right_area = surface_area(right_lo, right_hi)[1:]
    node_area = np.maximum(surface_area(bin_lo[:, :, :, 0].min(axis=1), bin_hi[:, :, :, 0].max(axis=1)), np.finfo(np.float64).tiny)
    cost = TRAVERSAL_COST + (left_count * left_area + right_count * right_area) / node_area[None, :, None]
    cost = np.where((left_count > 0) & (right_count > 0), cost, np.inf)  # (split, node, axis)
    cost = cost.transpose(1, 2, 0).reshape(k, -1)  # (node, axis * (n_bins - 1) + split)
    best = np.argmin(cost, axis=1)
    return cost[np.arange(k), best], best // (n_bins - 1), best % (n_bins - 1), bins


SIZE_CLASSES = (2, 4, 8)
"""Nodes of at most this many primitives are binned apart, with as many bins (deep levels: most nodes are small)."""


def _level_splits(lo, hi, centroid, segment, counts, cmin, extent):
    """:func:`_split_costs` of a level's nodes, in groups by size: ``(cost, axis, bin)`` ``(k,)`` and ``bins (total, 3)``.

    A node's bins are at most its primitive count, so the many small nodes of
    the deep levels do not pay for :data:`BINS` bins each. Single primitives
    are leaves (cost ``inf``).
    """
    k = counts.shape[0]
    cost, axis, split = np.full(k, np.inf), np.zeros(k, dtype=np.int64), np.zeros(k, dtype=np.int64)
    bins = np.zeros((segment.shape[0], 3), dtype=np.int64)
    smallest = 1
    for largest in (*SIZE_CLASSES, np.iinfo(np.int64).max):
        nodes = (counts > smallest) & (counts <= largest)
        smallest = largest
        if not nodes.any():
            continue
        items = nodes[segment]
        renumbered = (np.cumsum(nodes) - 1)[segment[items]]
        found = _split_costs(lo[items], hi[items], centroid[items], renumbered, counts[nodes], cmin[nodes], extent[nodes])
        cost[nodes], axis[nodes], split[nodes], bins[items] = found
    return cost, axis, split, bins


def build_bvh(lo: np.ndarray, hi: np.ndarray) -> BVH:
    """The BVH of ``P`` primitives with boxes ``lo``, ``hi`` ``(P, 3)`` (global ids ``0 .. P - 1``), boxes in their dtype."""
    dtype = lo.dtype.type
    box_lo, box_hi = lo.astype(np.float64), hi.astype(np.float64)
    p = box_lo.shape[0]
    if p == 0:
        raise ValueError("a BVH needs at least one primitive")
    if p >= COMPILED_BUILD_MIN_PRIMITIVES:
        from .compiled import build_bvh_arrays

        built = build_bvh_arrays(box_lo, box_hi)
        if built is not None:
            node_lo, node_hi, first, count, split_axis, order, depth = built
            return BVH(*padded(node_lo, node_hi, dtype), first, count, split_axis, order, depth)
    centroid = (box_lo + box_hi) / 2
    order = np.arange(p, dtype=np.int64)
    capacity = 2 * p - 1
    node_lo = np.zeros((capacity, 3))
    node_hi = np.zeros((capacity, 3))
    first = np.zeros(capacity, dtype=np.int64)
    count = np.zeros(capacity, dtype=np.int64)
    split_axis = np.zeros(capacity, dtype=np.int8)
    ids, starts, counts = np.array([0]), np.array([0]), np.array([p])  # the open nodes of this level, by start
    used, depth = 1, 0
    while ids.size:
        depth += 1
        segment, offset, local = segments(counts)
        members = order[starts[segment] + local]
        node_lo[ids] = np.minimum.reduceat(box_lo[members], offset)
        node_hi[ids] = np.maximum.reduceat(box_hi[members], offset)
        cmin = np.minimum.reduceat(centroid[members], offset)
        extent = np.maximum.reduceat(centroid[members], offset) - cmin
        cost, axis, split, bins = _level_splits(box_lo[members], box_hi[members], centroid[members], segment, counts, cmin, extent)
        coincide = ~np.isfinite(cost)  # no split separates the centroids: halve by position
        leaf = (counts == 1) | ((counts <= MAX_LEAF) & (coincide | (counts <= cost)))
        count[ids[leaf]], first[ids[leaf]] = counts[leaf], starts[leaf]
        splits = ~leaf
        # Each primitive of a splitting node goes right or left, keeping its order within the side.
        right = np.where(coincide[segment], local >= counts[segment] // 2, bins[np.arange(segment.shape[0]), axis[segment]] > split[segment])
        moving = splits[segment]
        left_rank = np.cumsum(~right) - ~right
        left_rank = left_rank - left_rank[offset][segment]
        n_left = np.add.reduceat((~right).astype(np.int64), offset)
        right_rank = local - left_rank
        place = np.where(right, n_left[segment] + right_rank, left_rank)
        order[(starts[segment] + place)[moving]] = members[moving]
        k = int(splits.sum())
        children = used + 2 * np.arange(k)
        first[ids[splits]] = children
        split_axis[ids[splits]] = axis[splits]  # halved nodes: any axis does
        used += 2 * k
        ids = np.stack([children, children + 1], axis=1).ravel()
        starts = np.stack([starts[splits], starts[splits] + n_left[splits]], axis=1).ravel()
        counts = np.stack([n_left[splits], counts[splits] - n_left[splits]], axis=1).ravel()
    lo_padded, hi_padded = padded(node_lo[:used], node_hi[:used], dtype)
    return BVH(lo_padded, hi_padded, first[:used], count[:used], split_axis[:used], order, depth)


def padded(lo: np.ndarray, hi: np.ndarray, dtype) -> tuple[np.ndarray, np.ndarray]:
    """Boxes ``(M, 3)`` (float64) grown by :data:`PAD_ULPS` epsilons of their largest coordinate, cast outward to ``dtype``."""
    eps = float(np.finfo(dtype).eps)
    pad = PAD_ULPS * eps * np.maximum(np.abs(lo), np.abs(hi)).max(axis=1, keepdims=True) + float(np.finfo(dtype).tiny)
    big = float(np.finfo(dtype).max)
    with np.errstate(over="ignore"):
        low = np.clip(lo - pad, -big, big).astype(dtype)
        high = np.clip(hi + pad, -big, big).astype(dtype)
    return np.nextafter(low, dtype(-np.inf)), np.nextafter(high, dtype(np.inf))


def ray_pads(origins: np.ndarray) -> np.ndarray:
    """``(N,)`` how far each ray's box tests grow the boxes: :data:`PAD_ULPS` epsilons of its origin's magnitude.

    A primitive's arithmetic rounds in proportion to the size of the ray's
    origin too (``o - c`` for a sphere), which the boxes' own padding does not see.
    """
    eps = origins.dtype.type(PAD_ULPS * float(np.finfo(origins.dtype).eps))
    return np.abs(origins).max(axis=1, initial=0) * eps


def slab_entries(bvh: BVH, origins, inverse, pads, node) -> tuple[np.ndarray, np.ndarray]:
    """``(enter, exit)`` ``(n,)`` ray parameters of n (ray, node) pairs' padded boxes; rays given row by row.

    ``inverse`` are ``1 / directions`` (``inf`` for zero components). A NaN
    (``0 * inf``: an origin on a slab's plane, parallel to it) counts as
    inside that slab, so a box is never rejected by it.
    """
    pad = pads[:, None]
    with np.errstate(invalid="ignore"):
        t0 = (bvh.lo[node] - pad - origins) * inverse
        t1 = (bvh.hi[node] + pad - origins) * inverse
        near = np.minimum(t0, t1)  # NaN if either is
        far = np.maximum(t0, t1)
    enter = np.fmax(np.fmax(near[:, 0], near[:, 1]), near[:, 2])  # fmax skips NaN
    exit_ = np.fmin(np.fmin(far[:, 0], far[:, 1]), far[:, 2])
    return enter, exit_
