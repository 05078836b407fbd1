"""Ray-object intersections, vectorized over rays.

Spheres (and ellipsoids, and CSG operands) are unit spheres under an affine
map: the ray is taken into object space, where the quadratic is solved; t is
the same parameter in both spaces.  Bounded planes are the plane test and
then the containment test in the plane's own (u, v) axes.  CSG solids follow
the course text: each operand is inside on a span of t, a node combines the
span lists of its children, and the hit is the nearest span boundary beyond
the ray's start.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

INF = np.inf


@dataclass
class Geometry:
    """The scene's primitives as arrays of the working precision."""
    dtype: object
    s_w2o: np.ndarray      # (S, 3, 4) world -> object (unit sphere)
    s_o2w: np.ndarray      # (S, 3, 4)
    p_center: np.ndarray   # (P, 3)
    p_normal: np.ndarray   # (P, 3)
    p_hu: np.ndarray       # (P, 3)
    p_hv: np.ndarray       # (P, 3)
    p_du: np.ndarray       # (P, 3) dual axes: (x - c) . du in [-1, 1] inside
    p_dv: np.ndarray       # (P, 3)
    l_w2o: np.ndarray      # (L, 3, 4) CSG operands
    l_o2w: np.ndarray
    solids: list           # scene.CsgSolid
    textbook: bool = False  # the textbook quadratic formula instead of the stable one

    @classmethod
    def build(cls, scene, dtype, textbook=False):
        def affine(ms, inverse):
            ms = [np.linalg.inv(m) if inverse else m for m in ms]
            return np.array([m[:3, :4] for m in ms], dtype=float).reshape(-1, 3, 4).astype(dtype)

        hu = np.array(scene.plane_hu, dtype=float).reshape(-1, 3)
        hv = np.array(scene.plane_hv, dtype=float).reshape(-1, 3)
        du, dv = np.zeros_like(hu), np.zeros_like(hv)
        for i in range(len(hu)):         # dual basis of the (possibly sheared) sides
            gram = np.array([[hu[i] @ hu[i], hu[i] @ hv[i]], [hv[i] @ hu[i], hv[i] @ hv[i]]])
            inv = np.linalg.inv(gram)
            du[i] = inv[0, 0] * hu[i] + inv[0, 1] * hv[i]
            dv[i] = inv[1, 0] * hu[i] + inv[1, 1] * hv[i]
        as_array = lambda xs: np.array(xs, dtype=float).reshape(-1, 3).astype(dtype)
        return cls(dtype, affine(scene.sphere_o2w, True), affine(scene.sphere_o2w, False),
                   as_array(scene.plane_center), as_array(scene.plane_normal), hu.astype(dtype),
                   hv.astype(dtype), du.astype(dtype), dv.astype(dtype),
                   affine(scene.leaf_o2w, True), affine(scene.leaf_o2w, False), scene.solids,
                   textbook)

    # ------------------------------------------------------------ quadrics

    def unit_sphere_roots(self, w2o, o, d):
        """Both roots (N, K) of ray (N, 3) against unit spheres under w2o (K, 3, 4); NaN if missed."""
        oo = np.einsum("kij,nj->nki", w2o[:, :, :3], o) + w2o[:, :, 3]
        dd = np.einsum("kij,nj->nki", w2o[:, :, :3], d)
        a = np.sum(dd * dd, axis=-1)
        with np.errstate(invalid="ignore", divide="ignore"):
            if self.textbook:
                b = 2 * np.sum(oo * dd, axis=-1)
                c = np.sum(oo * oo, axis=-1) - 1
                disc = b * b - 4 * a * c
                root = np.sqrt(np.where(disc >= 0, disc, np.nan))
                t0, t1 = (-b - root) / (2 * a), (-b + root) / (2 * a)
            else:
                # half-b form; the smaller root through c / q to avoid cancellation
                b = np.sum(oo * dd, axis=-1)
                # disc / a = 1 - |o perpendicular to d|^2, computed without b^2 - ac cancelling
                perp = oo - (b / a)[..., None] * dd
                disc = a * (1 - np.sum(perp * perp, axis=-1))
                root = np.sqrt(np.where(disc >= 0, disc, np.nan))
                q = -(b + np.copysign(root, b))
                c = np.sum(oo * oo, axis=-1) - 1
                ta, tb = q / a, c / q
                t0, t1 = np.minimum(ta, tb), np.maximum(ta, tb)
        return t0, t1

    @staticmethod
    def unit_sphere_normal(w2o, point):
        """Outward world normals at points (N, 3) of the spheres w2o (N, 3, 4); also object points."""
        q = np.einsum("nij,nj->ni", w2o[:, :, :3], point) + w2o[:, :, 3]
        n = np.einsum("nji,nj->ni", w2o[:, :, :3], q)    # inverse transpose of o2w
        return n / np.linalg.norm(n, axis=-1, keepdims=True), q

    # ------------------------------------------------------------ planes

    def plane_t(self, o, d):
        """t (N, P) of each ray against each bounded plane; NaN outside or parallel."""
        denom = d @ self.p_normal.T
        num = np.sum(self.p_center * self.p_normal, axis=-1)[None, :] - o @ self.p_normal.T
        with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
            t = num / denom
            a = o @ self.p_du.T - np.sum(self.p_center * self.p_du, axis=-1) + t * (d @ self.p_du.T)
            b = o @ self.p_dv.T - np.sum(self.p_center * self.p_dv, axis=-1) + t * (d @ self.p_dv.T)
        inside = (np.abs(a) <= 1) & (np.abs(b) <= 1) & (denom != 0)
        return np.where(inside, t, np.nan)

    # ------------------------------------------------------------ CSG

    def leaf_spans(self, o, d):
        """(N, L) entry and exit t of every CSG operand (NaN when the ray misses it)."""
        return self.unit_sphere_roots(self.l_w2o, o, d)

    def solid_spans(self, solid, t0, t1):
        """The solid's spans for every ray: SpanList of (N, K)."""
        return eval_tree(solid.tree, t0, t1)


@dataclass
class SpanList:
    """Per ray, K spans [a, b] (sorted, disjoint; empty ones are (+inf, +inf)).

    Each boundary knows the operand (leaf) whose surface it is and whether that
    surface is reversed (a subtracted operand)."""
    a: np.ndarray
    b: np.ndarray
    la: np.ndarray
    lb: np.ndarray
    fa: np.ndarray
    fb: np.ndarray

    @property
    def valid(self):
        return self.a < self.b

    def take(self, order):
        pick = lambda x: np.take_along_axis(x, order, axis=1)
        return SpanList(*(pick(x) for x in (self.a, self.b, self.la, self.lb, self.fa, self.fb)))

    def normalized(self):
        """Empty spans as (+inf, +inf), sorted by entry, and no all-empty columns."""
        v = self.valid
        a, b = np.where(v, self.a, INF), np.where(v, self.b, INF)
        s = SpanList(a, b, self.la, self.lb, self.fa, self.fb).take(np.argsort(a, axis=1, kind="stable"))
        keep = s.valid.any(axis=0)
        keep[0] = True
        return SpanList(*(x[:, keep] for x in (s.a, s.b, s.la, s.lb, s.fa, s.fb)))


def leaf_list(t0, t1, leaf):
    n = len(t0)
    ok = np.isfinite(t0) & (t0 < t1)
    col = lambda x: x[:, None]
    lf = np.full((n, 1), leaf)
    return SpanList(col(np.where(ok, t0, INF)), col(np.where(ok, t1, INF)), lf, lf.copy(),
                    np.zeros((n, 1), bool), np.zeros((n, 1), bool))


def intersect(x: SpanList, y: SpanList) -> SpanList:
    ka, kb = x.a.shape[1], y.a.shape[1]
    rep = lambda v: np.repeat(v, kb, axis=1)
    til = lambda v: np.tile(v, (1, ka))
    xa, xb, ya, yb = rep(x.a), rep(x.b), til(y.a), til(y.b)
    start_x, end_x = xa >= ya, xb <= yb
    return SpanList(np.where(start_x, xa, ya), np.where(end_x, xb, yb),
                    np.where(start_x, rep(x.la), til(y.la)), np.where(end_x, rep(x.lb), til(y.lb)),
                    np.where(start_x, rep(x.fa), til(y.fa)), np.where(end_x, rep(x.fb), til(y.fb))
                    ).normalized()


def union(x: SpanList, y: SpanList) -> SpanList:
    s = SpanList(*(np.concatenate([p, q], axis=1) for p, q in
                   zip((x.a, x.b, x.la, x.lb, x.fa, x.fb), (y.a, y.b, y.la, y.lb, y.fa, y.fb))))
    s = s.normalized()
    n, k = s.a.shape
    out = SpanList(np.full((n, k), INF), np.full((n, k), INF), np.full((n, k), -1),
                   np.full((n, k), -1), np.zeros((n, k), bool), np.zeros((n, k), bool))
    rows = np.arange(n)
    count = np.zeros(n, int)
    cur = [v[:, 0].copy() for v in (s.a, s.b, s.la, s.lb, s.fa, s.fb)]

    def emit(mask):
        for dst, src in zip((out.a, out.b, out.la, out.lb, out.fa, out.fb), cur):
            dst[rows[mask], count[mask]] = src[mask]
        count[mask] += 1

    for j in range(1, k):
        na, nb, nla, nlb, nfa, nfb = (v[:, j] for v in (s.a, s.b, s.la, s.lb, s.fa, s.fb))
        valid = na < nb
        overlap = valid & (na <= cur[1])
        longer = overlap & (nb > cur[1])
        cur[1] = np.where(longer, nb, cur[1])
        cur[3] = np.where(longer, nlb, cur[3])
        cur[5] = np.where(longer, nfb, cur[5])
        new = valid & ~overlap
        emit(new & (cur[0] < cur[1]))
        for i, v in enumerate((na, nb, nla, nlb, nfa, nfb)):
            cur[i] = np.where(new, v, cur[i])
    emit(cur[0] < cur[1])
    return out.normalized()


def complement(y: SpanList) -> SpanList:
    n = y.a.shape[0]
    inf, neg = np.full((n, 1), INF), np.full((n, 1), -INF)
    none = np.full((n, 1), -1)
    f = np.zeros((n, 1), bool)
    # gaps: (-inf, a0), (b0, a1), ..., (b_{k-1}, +inf); empty spans are (+inf, +inf)
    a = np.concatenate([neg, y.b], axis=1)
    b = np.concatenate([y.a, inf], axis=1)
    la = np.concatenate([none, y.lb], axis=1)
    lb = np.concatenate([y.la, none], axis=1)
    fa = np.concatenate([f, ~y.fb], axis=1)
    fb = np.concatenate([~y.fa, f], axis=1)
    return SpanList(a, b, la, lb, fa, fb)


def eval_tree(node, t0, t1) -> SpanList:
    if node[0] == "leaf":
        leaf = node[1]
        return leaf_list(t0[:, leaf], t1[:, leaf], leaf)
    op, kids = node
    lists = [eval_tree(k, t0, t1) for k in kids]
    result = lists[0]
    for other in lists[1:]:
        if op == "union":
            result = union(result, other)
        elif op == "intersection":
            result = intersect(result, other)
        elif op == "difference":
            result = intersect(result, complement(other))
        else:
            raise ValueError(f"unknown CSG operation {op!r}")
    return result
