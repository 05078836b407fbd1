"""CSG solids: Boolean trees over unit spheres under affine maps (IR table ``csg``).

Each operand (a *leaf*) is intersected as an ellipsoid; the span algebra of
:mod:`whitted.tracer.csg` combines the operands' inside spans into the
solid's, and the solid's nearest span boundary in front of the ray is the
hit. The surface, normal, (u, v) and material at a hit are those of the
operand whose surface bounds the span, with the normal reversed on the
surfaces of subtracted operands. A solid counts as one primitive; its
operands are drawn as dashed outlines.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from whitted.core.ir import CSG_INTERSECTION, CSG_LEAF, CSG_UNION

from ..csg import boundaries_within, first_boundary, solid_spans
from . import ellipsoid
from .base import Crossings, Hits, Nearest, Shape, SurfaceUV, quadric_drawable, semi_axes, translated_maps


@dataclass(frozen=True)
class CsgArrays:
    """The IR's CSG table (node structure, integer arrays) and its leaves as unit spheres."""

    table: object  # whitted.core.ir.Csg
    leaves: ellipsoid.EllipsoidArrays  # world-to-object maps and materials of the leaves


def leaf_roots(arrays: CsgArrays, origins: np.ndarray, directions: np.ndarray):
    """``(near, far)`` of every leaf, ``(N, L)``."""
    return ellipsoid.roots(origins, directions, arrays.leaves)


def solids_spans(arrays: CsgArrays, origins: np.ndarray, directions: np.ndarray):
    """Root spans of every solid: a list of :class:`whitted.tracer.csg.Spans`."""
    roots = leaf_roots(arrays, origins, directions)
    return [solid_spans(arrays.table, solid, roots)[0] for solid in range(len(arrays.table.root))]


def span_crossings(arrays: CsgArrays, spans, t_max: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(count, material)``, each ``(N, 2K)``: the boundaries of one solid's spans on ``0 < t < t_max``."""
    crossed, leaves = boundaries_within(spans, t_max)
    return crossed.astype(np.int8), arrays.leaves.material[np.where(crossed, leaves, 0)]


def solid_boxes(table, leaf_lo: np.ndarray, leaf_hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(lo, hi)`` ``(C, 3)``: a box of each solid from its operands' boxes ``(L, 3)``.

    A union's box is the union of its operands' boxes, an intersection's
    their intersection (collapsed to a point where it is empty), a
    difference's its left operand's: each contains the set of its node.
    """
    lo = np.zeros((len(table.node_op), 3), dtype=leaf_lo.dtype)
    hi = np.zeros_like(lo)
    for node, op in enumerate(table.node_op):  # post-order: operands come first (a few nodes per solid)
        left, right = int(table.node_left[node]), int(table.node_right[node])
        if op == CSG_LEAF:
            lo[node], hi[node] = leaf_lo[table.node_leaf[node]], leaf_hi[table.node_leaf[node]]
        elif op == CSG_UNION:
            lo[node], hi[node] = np.minimum(lo[left], lo[right]), np.maximum(hi[left], hi[right])
        elif op == CSG_INTERSECTION:
            a, b = np.maximum(lo[left], lo[right]), np.minimum(hi[left], hi[right])
            middle = (a + b) / 2
            lo[node], hi[node] = np.where(a > b, middle, a), np.where(a > b, middle, b)
        else:
            lo[node], hi[node] = lo[left], hi[left]
    return lo[table.root], hi[table.root]


def _rows_by_solid(index: np.ndarray):
    """Yield ``(solid, rows)`` for each solid among the pairs' ``index``."""
    for solid in np.unique(index):
        yield int(solid), np.flatnonzero(index == solid)


class Csg(Shape):
    table = "csg"
    has_parts = True

    def build(self, table, dtype):
        return CsgArrays(table, ellipsoid.unit_sphere_maps(table.leaf_world_to_object, table.leaf_material, dtype))

    def translated(self, table, offset):
        to_world, to_object = translated_maps(table.leaf_object_to_world, table.leaf_world_to_object, offset)
        return dataclasses.replace(table, leaf_object_to_world=to_world, leaf_world_to_object=to_object)

    def sizes(self, table):
        return (*semi_axes(table.leaf_object_to_world), table.leaf_prim)  # per operand: the solid's features are its operands'

    def count(self, arrays: CsgArrays) -> int:
        return len(arrays.table.root)

    def nearest(self, arrays: CsgArrays, origins, directions, leaving=None) -> Nearest:
        # A solid need not be convex: its rays start offset by point_error instead of skipping it.
        n = origins.shape[0]
        best_t = np.full(n, np.inf, dtype=origins.dtype)
        best = np.full(n, -1, dtype=np.int64)
        leaf = np.full(n, -1, dtype=np.int64)
        flip = np.zeros(n, dtype=bool)
        for solid, spans in enumerate(solids_spans(arrays, origins, directions)):
            t, solid_leaf, solid_flip, _ = first_boundary(spans)
            closer = t < best_t
            best_t = np.where(closer, t, best_t)
            best = np.where(closer, solid, best)
            leaf = np.where(closer, solid_leaf, leaf)
            flip = np.where(closer, solid_flip, flip)
        return Nearest(best_t, best, leaf, flip)

    def crossings(self, arrays: CsgArrays, origins, directions, t_max, leaving=None):
        # One Crossings for the kind: the solids' span boundaries side by side, in solid order.
        parts = [span_crossings(arrays, spans, t_max) for spans in solids_spans(arrays, origins, directions)]
        yield Crossings(np.concatenate([c for c, _ in parts], axis=1), np.concatenate([m for _, m in parts], axis=1))

    def bounds(self, arrays: CsgArrays):
        return solid_boxes(arrays.table, *ellipsoid.unit_sphere_bounds(arrays.leaves))

    def nearest_pairs(self, arrays: CsgArrays, origins, directions, index, leaving=None) -> Nearest:
        # Few solids per scene: each solid's pairs go through the solid's own span algebra, as in nearest.
        n = origins.shape[0]
        t = np.full(n, np.inf, dtype=origins.dtype)
        leaf = np.full(n, -1, dtype=np.int64)
        flip = np.zeros(n, dtype=bool)
        for solid, rows in _rows_by_solid(index):
            spans, _ = solid_spans(arrays.table, solid, leaf_roots(arrays, origins[rows], directions[rows]))
            t[rows], leaf[rows], flip[rows], _ = first_boundary(spans)
        return Nearest(t, index, leaf, flip)

    def crossing_pairs(self, arrays: CsgArrays, origins, directions, t_max, index, leaving=None):
        parts = []
        for solid, rows in _rows_by_solid(index):
            spans, _ = solid_spans(arrays.table, solid, leaf_roots(arrays, origins[rows], directions[rows]))
            parts.append((rows, *span_crossings(arrays, spans, t_max[rows])))
        width = max((c.shape[1] for _, c, _ in parts), default=1)
        count = np.zeros((index.shape[0], width), dtype=np.int8)
        material = np.zeros((index.shape[0], width), dtype=arrays.leaves.material.dtype)
        for rows, c, m in parts:
            count[rows, : c.shape[1]], material[rows, : m.shape[1]] = c, m
        return count, material

    def surface(self, arrays: CsgArrays, index, hits: Hits, points):
        # The surface of the operand that bounds the span; reversed for subtracted operands.
        on_surface, normal = ellipsoid.geometry(arrays.leaves, hits.leaf, points)
        return on_surface, np.where(hits.flip[:, None], -normal, normal)

    def point_error(self, arrays: CsgArrays, index, hits: Hits, points):
        return ellipsoid.point_error_bound(arrays.leaves, hits.leaf, points)

    def uv(self, arrays: CsgArrays, index, hits: Hits, points) -> SurfaceUV:
        return ellipsoid.surface_uv(arrays.leaves, hits.leaf, points)

    def material(self, arrays: CsgArrays, index, hits: Hits):
        return arrays.leaves.material[hits.leaf]

    def drawables(self, table, prim_paths, diffuse_color):
        return [
            quadric_drawable(prim_paths[prim], to_world, diffuse_color[material], role="operand")
            for to_world, material, prim in zip(table.leaf_object_to_world, table.leaf_material, table.leaf_prim)
        ]

    def hit_records(self, arrays: CsgArrays, first: int, origins, directions, hits: Hits) -> dict[int, dict]:
        """For rays that hit a solid: each operand's span and the solid's spans (the Boolean operation, visible).

        Returns ``{row: {"kind": "csg", "solid", "operand", "operands": [(leaf, t0, t1) or (leaf, None, None)],
        "spans": [(t0, t1), ...]}}`` with ``solid`` the solid's index and operands as leaf indices.
        """
        table = arrays.table
        on_csg = (hits.primitive >= first) & (hits.primitive < first + self.count(arrays))
        records: dict[int, dict] = {}
        for solid in np.unique(hits.primitive[on_csg]) - first:
            rows = np.flatnonzero(hits.primitive == first + solid)
            near, far = leaf_roots(arrays, origins[rows], directions[rows])
            root, _ = solid_spans(table, int(solid), (near, far))
            nodes = range(int(table.first_node[solid]), int(table.root[solid]) + 1)
            leaves = [int(table.node_leaf[k]) for k in nodes if table.node_leaf[k] >= 0]
            for i, row in enumerate(rows):
                operands = [
                    (leaf, float(near[i, leaf]), float(far[i, leaf])) if np.isfinite(near[i, leaf]) else (leaf, None, None)
                    for leaf in leaves
                ]
                spans = [(float(a), float(b)) for a, b in zip(root.start[i], root.end[i]) if np.isfinite(a)]
                records[int(row)] = {
                    "kind": self.table, "solid": int(solid), "operand": int(hits.leaf[row]), "operands": operands, "spans": spans,
                }
        return records

    def describe_record(self, table, prim_paths, record: dict) -> dict:
        leaf_path = lambda leaf: prim_paths[table.leaf_prim[leaf]]  # noqa: E731
        return {
            "csg": {
                "solid": prim_paths[table.prim[record["solid"]]],
                "operand": leaf_path(record["operand"]),
                "operands": [
                    {"prim": leaf_path(leaf), "span": None if t0 is None else [t0, t1]} for leaf, t0, t1 in record["operands"]
                ],
                "spans": [list(span) for span in record["spans"]],
            }
        }


SHAPE = Csg()
