"""CSG by ray-inside spans, as the course text describes.

Along a ray, each operand (a sphere or ellipsoid) is inside on one span of
``t``, ``[t_near, t_far)``. A Boolean node's spans are its operation applied
to its children's span lists: union, intersection or difference of the sets
of ``t`` where the ray is inside. The solid's spans are those of its root; the
nearest span boundary beyond the ray's start is the hit. A boundary at the
start of a span is entered, one at the end is left.

Span lists are padded arrays over all rays at once: ``start``, ``end``
``(N, K)`` (empty slots are ``+inf``), and for each boundary the leaf whose
surface it is and whether that surface's normal is flipped (the surfaces of a
subtracted operand face into it, so the solid's outward normal there is
reversed).

The operation on two span lists sorts all their boundaries, evaluates the
Boolean at each boundary (spans are half-open, so the state at ``t`` holds
on ``[t, next t)``) and keeps the boundaries where the result changes. At
coincident boundaries only the first changes the state, so no span of zero
length is ever made: ``A - A`` is empty, ``A u A`` and ``A n A`` are ``A``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from whitted.core.ir import CSG_DIFFERENCE, CSG_INTERSECTION, CSG_LEAF, CSG_UNION


@dataclass
class Spans:
    """Padded span lists of N rays: ``(N, K)`` arrays."""

    start: np.ndarray
    end: np.ndarray
    start_leaf: np.ndarray
    end_leaf: np.ndarray
    start_flip: np.ndarray
    end_flip: np.ndarray

    @classmethod
    def of_leaf(cls, near: np.ndarray, far: np.ndarray, leaf: int) -> "Spans":
        """One span per ray; a missed leaf gives an empty list (``+inf``)."""
        ids = np.full((near.shape[0], 1), leaf, dtype=np.int64)
        no = np.zeros((near.shape[0], 1), dtype=bool)
        return cls(near[:, None], far[:, None], ids, ids.copy(), no, no.copy())

    def count(self) -> np.ndarray:
        return np.sum(np.isfinite(self.start), axis=1)


def _inside(spans_start: np.ndarray, spans_end: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Whether each ``t`` (``(N, M)``) lies in one of the half-open spans ``(N, K)``."""
    return np.any((spans_start[:, None, :] <= t[:, :, None]) & (t[:, :, None] < spans_end[:, None, :]), axis=2)


def combine(op: int, a: Spans, b: Spans) -> Spans:
    """The spans of ``a op b`` (union, intersection, or difference ``a - b``)."""
    flip_b = op == CSG_DIFFERENCE
    t = np.concatenate([a.start, a.end, b.start, b.end], axis=1)
    leaf = np.concatenate([a.start_leaf, a.end_leaf, b.start_leaf, b.end_leaf], axis=1)
    flip = np.concatenate([a.start_flip, a.end_flip, b.start_flip ^ flip_b, b.end_flip ^ flip_b], axis=1)
    order = np.argsort(t, axis=1, kind="stable")
    t = np.take_along_axis(t, order, axis=1)
    leaf = np.take_along_axis(leaf, order, axis=1)
    flip = np.take_along_axis(flip, order, axis=1)
    in_a = _inside(a.start, a.end, t)
    in_b = _inside(b.start, b.end, t)
    if op == CSG_UNION:
        after = in_a | in_b
    elif op == CSG_INTERSECTION:
        after = in_a & in_b
    else:
        after = in_a & ~in_b
    before = np.concatenate([np.zeros((t.shape[0], 1), dtype=bool), after[:, :-1]], axis=1)
    opens = after & ~before
    closes = before & ~after
    width = max(int(opens.sum(axis=1).max(initial=0)), 1)
    out = Spans(
        np.full((t.shape[0], width), np.inf, dtype=t.dtype),
        np.full((t.shape[0], width), np.inf, dtype=t.dtype),
        np.full((t.shape[0], width), -1, dtype=np.int64),
        np.full((t.shape[0], width), -1, dtype=np.int64),
        np.zeros((t.shape[0], width), dtype=bool),
        np.zeros((t.shape[0], width), dtype=bool),
    )
    for mask, times, leaves, flips in (
        (opens, out.start, out.start_leaf, out.start_flip),
        (closes, out.end, out.end_leaf, out.end_flip),
    ):
        rows, cols = np.nonzero(mask)
        slot = (np.cumsum(mask, axis=1) - 1)[rows, cols]
        times[rows, slot] = t[rows, cols]
        leaves[rows, slot] = leaf[rows, cols]
        flips[rows, slot] = flip[rows, cols]
    return out


def solid_spans(csg, solid: int, leaf_roots: tuple[np.ndarray, np.ndarray]) -> tuple[Spans, dict[int, Spans]]:
    """Spans of every node of ``solid``, bottom-up; returns the root's and all nodes'.

    ``leaf_roots`` are ``(near, far)`` of every leaf, ``(N, L)``.
    """
    near, far = leaf_roots
    spans: dict[int, Spans] = {}
    for node in range(int(csg.first_node[solid]), int(csg.root[solid]) + 1):
        op = int(csg.node_op[node])
        if op == CSG_LEAF:
            leaf = int(csg.node_leaf[node])
            spans[node] = Spans.of_leaf(near[:, leaf], far[:, leaf], leaf)
        else:
            spans[node] = combine(op, spans[int(csg.node_left[node])], spans[int(csg.node_right[node])])
    return spans[int(csg.root[solid])], spans


def first_boundary(spans: Spans):
    """The nearest boundary with ``t > 0``: ``(t, leaf, flip, entering)``, each ``(N,)``; ``t = inf`` if none."""
    t = np.concatenate([spans.start, spans.end], axis=1)
    t = np.where(t > 0, t, np.asarray(np.inf, dtype=t.dtype))
    index = np.argmin(t, axis=1)
    rows = np.arange(t.shape[0])
    leaf = np.concatenate([spans.start_leaf, spans.end_leaf], axis=1)[rows, index]
    flip = np.concatenate([spans.start_flip, spans.end_flip], axis=1)[rows, index]
    return t[rows, index], leaf, flip, index < spans.start.shape[1]


def boundaries_within(spans: Spans, t_max: np.ndarray):
    """Boundaries with ``0 < t < t_max``: a mask ``(N, 2K)`` and their leaves."""
    t = np.concatenate([spans.start, spans.end], axis=1)
    leaf = np.concatenate([spans.start_leaf, spans.end_leaf], axis=1)
    return (t > 0) & (t < t_max[:, None]), leaf
