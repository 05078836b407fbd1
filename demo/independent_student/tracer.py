"""The recursive ray tracer (docs/illumination.md), vectorized over rays.

`Tracer.trace` is one recursive function over a batch of rays of the same
generation: it finds their hits, shades them (local light and shadow rays)
and calls itself once on all their reflected and refracted children.  The
image and the probe trees come from this same function; for a probe a
`Recorder` is passed in, which writes down what each ray did.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .geometry import Geometry
from .textures import lookup


@dataclass(frozen=True)
class Options:
    """One student's tracer: the conventions and the deliberate mistakes."""
    offset: str = "normal"        # normal | ray | tmin | none
    epsilon: float | None = None  # normal offset / scene size (None: 1e-6, or 1e-5 in float32)
    textbook_quadratic: bool = False
    precision: str | None = None  # None: the assignment's
    spp: int | None = None        # None: the assignment's
    inverted_ratio: bool = False
    depth_delta: int = 0
    csg_operand_prim: bool = False
    no_texture: bool = False
    no_area_filter: bool = False
    unweighted_reflection: bool = False
    no_shadows: bool = False
    light_reversed: bool = False
    no_tir: bool = False
    first_light_only: bool = False
    # how the files are written
    minimal: bool = False
    rounded: bool = False
    srgb_twice: bool = False


@dataclass
class Hits:
    t: np.ndarray
    obj: np.ndarray       # object index, -1 for a miss
    leaf: np.ndarray      # CSG operand of the hit, -1 otherwise
    flip: np.ndarray      # the CSG boundary is a subtracted operand's surface


def unit(v):
    return v / np.linalg.norm(v, axis=-1, keepdims=True)


def dot(a, b):
    return np.sum(a * b, axis=-1)


class Tracer:
    def __init__(self, scene, opts: Options = Options()):
        self.scene, self.opts = scene, opts
        s = scene.settings
        precision = opts.precision or s.precision
        self.dtype = np.float32 if precision == "float32" else np.float64
        self.geo = Geometry.build(scene, self.dtype, opts.textbook_quadratic)
        mats = scene.materials or []
        f = lambda name: np.array([getattr(m, name) for m in mats], dtype=float).astype(self.dtype)
        self.m_diffuse = np.array([m.diffuse for m in mats], dtype=float).reshape(-1, 3).astype(self.dtype)
        self.m_ka, self.m_kd, self.m_ks, self.m_n = f("ka"), f("kd"), f("ks"), f("n")
        self.m_kr, self.m_kt, self.m_ior = f("kr"), f("kt"), f("ior")
        self.m_fresnel = np.array([m.fresnel for m in mats] or ["none"])
        self.n_s, self.n_p, self.n_c = len(scene.sphere_prim), len(scene.plane_prim), len(scene.solids)
        self.obj_mat = np.array(scene.sphere_mat + scene.plane_mat + [-1] * self.n_c, dtype=int)
        self.leaf_mat = np.array(scene.leaf_mat, dtype=int)
        self.kt_obj = np.append(self.m_kt, 0)[self.obj_mat]
        self.background = np.array(s.background, dtype=self.dtype)
        self.ambient = np.array(s.ambient, dtype=self.dtype)
        self.max_depth = max(1, s.max_depth + opts.depth_delta)
        self.size = scene.size()
        relative = opts.epsilon or (1e-6 if self.dtype == np.float64 else 1e-5)
        self.eps = self.size * relative
        self.tmin = 1e-6 if opts.offset == "tmin" else 0.0
        self.lights = scene.lights[:1] if opts.first_light_only else scene.lights
        self.shadow_end = 1 - 2.0 ** (-26 if self.dtype == np.float64 else -12)
        self.prims = scene.prim_paths
        cam = scene.camera
        self.pixel_width = float(np.linalg.norm(cam.window_u)) / s.width

    # ------------------------------------------------------------ rays

    def offset(self, p, n, d):
        """Where a new ray from surface point p (facing normal n) in direction d starts."""
        if self.opts.offset == "normal":
            side = np.where(dot(d, n) >= 0, 1, -1).astype(self.dtype)
            return p + (self.eps * side)[:, None] * n
        if self.opts.offset == "ray":
            return p + self.dtype(1e-3) * d
        return p.copy()

    def primary(self, x, y):
        """Primary rays through image positions (x, y) in pixels from the top-left corner."""
        cam, s = self.scene.camera, self.scene.settings
        fx, fy = (np.asarray(x, float) / s.width)[:, None], (np.asarray(y, float) / s.height)[:, None]
        p = cam.window_origin + fx * cam.window_u + fy * cam.window_v
        if cam.projection == "orthographic":
            d = np.broadcast_to(cam.forward, p.shape)
            w0, spread = np.full(len(p), self.pixel_width), np.zeros(len(p))
            o = p
        else:
            to = p - cam.eye
            dist = np.linalg.norm(to, axis=-1)
            o, d = np.broadcast_to(cam.eye, p.shape), to / dist[:, None]
            w0, spread = np.zeros(len(p)), self.pixel_width / dist
        return o.astype(self.dtype), unit(d.astype(self.dtype)), w0, spread

    # ------------------------------------------------------------ intersection

    def intersect(self, o, d) -> Hits:
        n = len(o)
        g, tmin = self.geo, self.tmin
        cand, leaf_of, flip_of = [], [], []
        if self.n_s:
            t0, t1 = g.unit_sphere_roots(g.s_w2o, o, d)
            cand.append(np.where(t0 > tmin, t0, np.where(t1 > tmin, t1, np.inf)))
        if self.n_p:
            t = g.plane_t(o, d)
            cand.append(np.where(t > tmin, t, np.inf))
        if self.n_c:
            t0, t1 = g.leaf_spans(o, d)
            cols, leaves, flips = [], [], []
            for solid in g.solids:
                sp = g.solid_spans(solid, t0, t1)
                ts = np.concatenate([sp.a, sp.b], axis=1)
                ls = np.concatenate([sp.la, sp.lb], axis=1)
                fs = np.concatenate([sp.fa, sp.fb], axis=1)
                ts = np.where(ts > tmin, ts, np.inf)
                k = np.argmin(ts, axis=1)[:, None]
                cols.append(np.take_along_axis(ts, k, 1)[:, 0])
                leaves.append(np.take_along_axis(ls, k, 1)[:, 0])
                flips.append(np.take_along_axis(fs, k, 1)[:, 0])
            cand.append(np.column_stack(cols))
            leaf_of, flip_of = np.column_stack(leaves), np.column_stack(flips)
        if not cand:
            return Hits(np.full(n, np.inf), np.full(n, -1), np.full(n, -1), np.zeros(n, bool))
        allt = np.concatenate(cand, axis=1)
        obj = np.argmin(allt, axis=1)
        t = allt[np.arange(n), obj]
        miss = ~np.isfinite(t)
        obj = np.where(miss, -1, obj)
        leaf, flip = np.full(n, -1), np.zeros(n, bool)
        if self.n_c:
            c = obj - self.n_s - self.n_p
            is_c = c >= 0
            leaf[is_c] = leaf_of[is_c, c[is_c]]
            flip[is_c] = flip_of[is_c, c[is_c]]
        return Hits(t, obj, leaf, flip)

    def surface(self, hits: Hits, o, d):
        """Point, outward normal, material, (u, v), object-space point and uv scale of each hit."""
        g = self.geo
        t = hits.t
        p = o + t[:, None] * d
        n_out = np.zeros_like(p)
        uv = np.zeros((len(p), 2))
        uv_scale = np.ones((len(p), 2))      # world length -> (u, v) length
        q_all = np.zeros((len(p), 3))
        mat = np.zeros(len(p), int)
        is_s = hits.obj < self.n_s
        is_p = (hits.obj >= self.n_s) & (hits.obj < self.n_s + self.n_p)
        is_c = hits.obj >= self.n_s + self.n_p
        for mask, w2o, o2w in ((is_s, g.s_w2o, g.s_o2w), (is_c, g.l_w2o, g.l_o2w)):
            if not mask.any():
                continue
            idx = hits.obj[mask] if mask is is_s else hits.leaf[mask]
            nn, q = Geometry.unit_sphere_normal(w2o[idx], p[mask])
            if mask is is_c:
                nn = np.where(hits.flip[mask][:, None], -nn, nn)
            n_out[mask] = nn
            qn = unit(q.astype(float))
            uv[mask, 0] = 0.5 + np.arctan2(qn[:, 0], qn[:, 2]) / (2 * math.pi)
            uv[mask, 1] = 0.5 + np.arcsin(np.clip(qn[:, 1], -1, 1)) / math.pi
            radius = np.cbrt(np.abs(np.linalg.det(o2w[idx][:, :, :3].astype(float))))
            coslat = np.maximum(np.sqrt(1 - np.clip(qn[:, 1], -1, 1) ** 2), 0.05)
            uv_scale[mask] = np.column_stack([1 / (2 * math.pi * radius * coslat), 1 / (math.pi * radius)])
            q_all[mask] = (q.astype(float) * radius[:, None])
            mat[mask] = self.obj_mat[hits.obj[mask]] if mask is is_s else self.leaf_mat[idx]
        if is_p.any():
            k = hits.obj[is_p] - self.n_s
            n_out[is_p] = g.p_normal[k]
            rel = (p[is_p] - g.p_center[k]).astype(float)
            uv[is_p, 0] = (dot(rel, g.p_du[k]) + 1) / 2
            uv[is_p, 1] = (dot(rel, g.p_dv[k]) + 1) / 2
            uv_scale[is_p] = np.column_stack([1 / (2 * np.linalg.norm(g.p_hu[k], axis=-1)),
                                              1 / (2 * np.linalg.norm(g.p_hv[k], axis=-1))])
            q_all[is_p] = rel
            mat[is_p] = self.obj_mat[hits.obj[is_p]]
        return p, n_out, mat, uv, uv_scale, q_all

    # ------------------------------------------------------------ shadows

    def shadow(self, o, d, tmax):
        """Shadow factor S, first blocker (object, t) of segments o + t d, 0 < t < tmax."""
        g, tmin = self.geo, self.tmin
        n = len(o)
        trans = np.ones(n)
        first_t = np.full(n, np.inf)
        first_obj = np.full(n, -1)
        transmissive = self.scene.settings.shadow_rule == "transmissive"

        def cross(ts, kts, base):
            nonlocal trans, first_t, first_obj
            ok = (ts > tmin) & (ts < tmax[:, None])
            if transmissive:
                trans = trans * np.prod(np.where(ok, kts, 1.0), axis=1)
            else:
                trans = np.where(ok.any(axis=1), 0.0, trans)
            tt = np.where(ok, ts, np.inf)
            k = np.argmin(tt, axis=1)
            best = tt[np.arange(n), k]
            closer = best < first_t
            first_t = np.where(closer, best, first_t)
            first_obj = np.where(closer, base[k] if base.ndim == 1 else base[np.arange(n), k], first_obj)

        if self.n_s:
            t0, t1 = g.unit_sphere_roots(g.s_w2o, o, d)
            kt = np.tile(self.kt_obj[:self.n_s], 2)
            cross(np.concatenate([t0, t1], axis=1), kt[None, :], np.tile(np.arange(self.n_s), 2))
        if self.n_p:
            cross(g.plane_t(o, d), self.kt_obj[self.n_s:self.n_s + self.n_p][None, :],
                  np.arange(self.n_s, self.n_s + self.n_p))
        if self.n_c:
            t0, t1 = g.leaf_spans(o, d)
            kt_leaf = np.append(self.m_kt[self.leaf_mat], 1.0)
            for c, solid in enumerate(g.solids):
                sp = g.solid_spans(solid, t0, t1)
                ts = np.concatenate([sp.a, sp.b], axis=1)
                leaves = np.concatenate([sp.la, sp.lb], axis=1)
                ts = np.where(np.isfinite(ts), ts, np.nan)
                cross(ts, kt_leaf[leaves], np.full(ts.shape[1], self.n_s + self.n_p + c))
        return trans, first_obj, first_t

    # ------------------------------------------------------------ shading

    def textured(self, mat, uv, footprint, q, p):
        """Per hit: Od (N, 3), ks, kr, with textures where they are bound."""
        od = self.m_diffuse[mat].astype(float)
        ks, kr = self.m_ks[mat].astype(float), self.m_kr[mat].astype(float)
        if self.opts.no_texture or not self.scene.textures:
            return od, ks, kr
        filt = self.scene.settings.texture_filter
        for mi in np.unique(mat):
            m = self.scene.materials[mi]
            sel = mat == mi
            for slot, (ti, channel) in m.textures.items():
                tex = self.scene.textures[ti]
                space = tex.params.get("space", "st")
                pos = p[sel] if space == "world" else q[sel]
                rgba = lookup(tex, uv[sel], footprint[sel], pos.astype(float), filt,
                              point_lookup=self.opts.no_area_filter)
                if slot == "diffuse":
                    od[sel] = rgba[:, :3]
                else:
                    value = rgba[:, :3].mean(axis=1) if channel == "rgb" else rgba[:, "rgba".index(channel)]
                    (ks if slot == "ks" else kr)[sel] = value
        return od, ks, kr

    def local_light(self, p, n, v, mat, od, ks, rec_shadows):
        """Ambient, diffuse and specular light with shadow rays; rec_shadows collects the verdicts."""
        dt = self.dtype
        od, ks = od.astype(dt), ks.astype(dt)
        color = (self.m_ka[mat][:, None] * self.ambient) * od
        for light in self.lights:
            if light.kind == "point":
                to = (light.position.astype(dt) - p)
                dist = np.linalg.norm(to, axis=-1)
                L = to / dist[:, None]
            else:
                L = np.broadcast_to(light.direction.astype(dt), p.shape)
                dist = np.full(len(p), np.inf, dtype=dt)
            if self.opts.light_reversed:
                L = -L
            cos = dot(n, L)
            lit = cos > 0
            origin = self.offset(p[lit], n[lit], L[lit])
            if light.kind == "point" and not self.opts.light_reversed:
                length = np.linalg.norm(light.position.astype(dt) - origin, axis=-1)
                tmax = length * dt(self.shadow_end)
            else:
                length = dist[lit]
                tmax = length
            if self.opts.no_shadows:
                trans, blocker, block_t = np.ones(lit.sum()), np.full(lit.sum(), -1), np.full(lit.sum(), np.inf)
            else:
                trans, blocker, block_t = self.shadow(origin, L[lit], tmax)
            S = np.zeros(len(p), dtype=dt)
            S[lit] = trans
            R = 2 * cos[:, None] * n - L
            spec = ks * np.maximum(0, dot(R, v)) ** self.m_n[mat]
            diff = self.m_kd[mat][:, None] * od * np.maximum(cos, 0)[:, None]
            color = color + (S * lit)[:, None] * light.color.astype(dt) * (diff + spec[:, None])
            if rec_shadows is not None:
                rec_shadows.append((light, lit, origin, L[lit], length, trans, blocker, block_t))
        return color

    # ------------------------------------------------------------ media and optics

    @staticmethod
    def stack_top(stack):
        depth = (stack >= 0).sum(axis=1)
        return np.where(depth > 0, stack[np.arange(len(stack)), np.maximum(depth - 1, 0)], -1)

    @staticmethod
    def stack_push(stack, m):
        new = stack.copy()
        depth = (stack >= 0).sum(axis=1)
        new[np.arange(len(stack)), depth] = m
        return new

    @staticmethod
    def stack_pop(stack, m):
        """Remove the innermost (last) occurrence of m, where there is one."""
        match = stack == m[:, None]
        has = match.any(axis=1)
        k = stack.shape[1]
        last = k - 1 - np.argmax(match[:, ::-1], axis=1)
        new = stack.copy()
        for j in range(k - 1):
            sel = has & (j >= last)
            new[sel, j] = stack[sel, j + 1]
        new[has, k - 1] = -1
        return new

    def ior_of(self, m):
        return np.where(m >= 0, np.append(self.m_ior, 1)[m], 1).astype(self.dtype)

    def fresnel(self, mode, n1, n2, cos_i, cos_t):
        if mode == "schlick":
            r0 = ((n1 - n2) / (n1 + n2)) ** 2
            c = np.where(n1 <= n2, cos_i, cos_t)
            f = r0 + (1 - r0) * (1 - c) ** 5
        elif mode == "dielectric":
            rs = (n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t)
            rp = (n2 * cos_i - n1 * cos_t) / (n2 * cos_i + n1 * cos_t)
            f = (rs * rs + rp * rp) / 2
        else:
            return np.zeros_like(cos_i)
        return np.where(n1 == n2, 0, f)

    # ------------------------------------------------------------ the recursion

    def trace(self, o, d, depth, stack, cone_w, cone_s, rec=None, ids=None):
        """Colours (N, 3) returned by rays o + t d of generation `depth`."""
        dt = self.dtype
        n = len(o)
        color = np.zeros((n, 3), dtype=dt)
        hits = self.intersect(o, d)
        hit = hits.obj >= 0
        color[~hit] = self.background
        if rec is not None:
            for i in np.flatnonzero(~hit):
                rec.nodes[ids[i]]["color"] = self.background
        if not hit.any():
            return color
        hi = np.flatnonzero(hit)
        o_h, d_h = o[hi], d[hi]
        h = Hits(hits.t[hi], hits.obj[hi], hits.leaf[hi], hits.flip[hi])
        p, n_out, mat, uv, uv_scale, q = self.surface(h, o_h, d_h)
        entering = dot(d_h, n_out) <= 0
        nf = np.where(entering[:, None], n_out, -n_out)
        cos_i = -dot(d_h, nf)
        m = len(hi)

        # the media on both sides of the surface (docs/illumination.md, nested media)
        st = stack[hi]
        kt_m = self.m_kt[mat]
        glass = kt_m > 0
        top = self.stack_top(st)
        popped = self.stack_pop(st, mat)
        new_stack = np.where((glass & entering)[:, None], self.stack_push(st, mat),
                             np.where((glass & ~entering)[:, None], popped, st))
        n1 = np.where(entering, self.ior_of(top), self.ior_of(mat))
        n2 = np.where(entering, self.ior_of(mat), self.ior_of(self.stack_top(popped)))
        same = glass & np.where(entering, top == mat, self.stack_top(popped) == mat)

        # local light, with textures
        width = cone_w[hi] + cone_s[hi] * h.t.astype(float)
        side = width / np.maximum(np.abs(cos_i.astype(float)), 1 / 20)
        od, ks, kr = self.textured(mat, uv, side[:, None] * uv_scale, q, p.astype(float))
        shadow_rec = None
        local = np.zeros((m, 3), dtype=dt)
        shade = ~same
        if shade.any():
            sub = [] if rec is not None else None
            local[shade] = self.local_light(p[shade], nf[shade], -d_h[shade], mat[shade],
                                            od[shade], ks[shade], sub)
            if rec is not None:
                shadow_rec = (np.flatnonzero(shade), sub)

        # reflection and refraction weights
        kr = kr.astype(dt)
        eta = (n2 / n1) if self.opts.inverted_ratio else (n1 / n2)
        k = 1 - eta * eta * (1 - cos_i * cos_i)
        tir = glass & ~same & (k < 0)
        if self.opts.no_tir:
            tir = np.zeros(m, bool)
        cos_t = np.sqrt(np.maximum(k, 0))
        F = np.zeros(m, dtype=dt)
        modes = self.m_fresnel[mat]
        for mode in np.unique(modes[glass & ~same]):
            sel = glass & ~same & (modes == mode)
            if sel.any():
                ct = np.where(k[sel] < 0, cos_i[sel], cos_t[sel])   # only the no-TIR student gets here
                F[sel] = self.fresnel(mode, n1[sel], n2[sel], cos_i[sel], ct)
        F = np.where(tir, 1, F).astype(dt)
        w_r = np.where(glass, np.where(tir, kr + kt_m, kr + kt_m * F), kr).astype(dt)
        w_t = np.where(glass & ~tir, kt_m * (1 - F), 0).astype(dt)
        w_r = np.where(same, 0, w_r)
        w_t = np.where(same, 1, w_t)

        total = local.copy()
        children = []
        if depth < self.max_depth:
            refl = w_r > 0
            refr = w_t > 0
            r_dir = unit(d_h - 2 * dot(d_h, nf)[:, None] * nf)
            t_dir = unit(eta[:, None] * d_h + (eta * cos_i - cos_t)[:, None] * nf)
            t_dir = np.where(same[:, None], d_h, t_dir)
            parts = []
            for kind, mask, dirs, stacks, weights in (("reflected", refl, r_dir, st, w_r),
                                                      ("refracted", refr, t_dir, new_stack, w_t)):
                if mask.any():
                    idx = np.flatnonzero(mask)
                    parts.append((kind, idx, self.offset(p[idx], nf[idx], dirs[idx]), dirs[idx],
                                  stacks[idx], weights[idx]))
            if parts:
                co = np.concatenate([x[2] for x in parts])
                cd = np.concatenate([x[3] for x in parts])
                cs = np.concatenate([x[4] for x in parts])
                parent = np.concatenate([x[1] for x in parts])
                cids = None
                if rec is not None:
                    cids = []
                    for kind, idx, po, pd, _, pw in parts:
                        for j in range(len(idx)):
                            cids.append(rec.child(ids[hi[idx[j]]], kind, depth + 1, po[j], pd[j], pw[j]))
                    cids = np.array(cids)
                ccolor = self.trace(co, cd, depth + 1, cs, width[parent], cone_s[hi][parent], rec, cids)
                start = 0
                for kind, idx, _, _, _, weights in parts:
                    c = ccolor[start:start + len(idx)]
                    start += len(idx)
                    scale = 1 if (kind == "reflected" and self.opts.unweighted_reflection) else weights[:, None]
                    np.add.at(total, idx, scale * c)
        color[hi] = total
        if rec is not None:
            rec.record_hits(self, ids[hi], h, p, n_out, entering, mat, local, total, F, tir, glass,
                            shadow_rec, o_h, d_h)
        return color

    # ------------------------------------------------------------ pixels

    def sample_positions(self, y, xs, spp):
        """Image positions of the samples of pixels (xs, y): the centre, or a jittered grid."""
        xs = np.asarray(xs)
        if spp == 1:
            return xs + 0.5, np.full(len(xs), y + 0.5)
        rows = int(math.isqrt(spp))
        while spp % rows:
            rows -= 1
        cols = spp // rows
        rng = np.random.default_rng([20240601, self.scene.settings.seed, y])
        jitter = rng.random((self.scene.settings.width, spp, 2))[xs]
        cell = np.arange(spp)
        sx = xs[:, None] + (cell % cols + jitter[:, :, 0]) / cols
        sy = y + (cell // cols + jitter[:, :, 1]) / rows
        return sx.ravel(), sy.ravel()

    def spp(self):
        return self.opts.spp or self.scene.settings.spp

    def empty_stack(self, n):
        return np.full((n, self.max_depth + 2), -1, dtype=int)

    def render(self, rows_per_tile=None):
        s = self.scene.settings
        spp = self.spp()
        image = np.zeros((s.height, s.width, 3))
        rows_per_tile = rows_per_tile or max(1, 4096 // (s.width * spp))
        for y0 in range(0, s.height, rows_per_tile):
            ys = range(y0, min(s.height, y0 + rows_per_tile))
            pos = [self.sample_positions(y, np.arange(s.width), spp) for y in ys]
            x = np.concatenate([p[0] for p in pos])
            y = np.concatenate([p[1] for p in pos])
            o, d, w0, spread = self.primary(x, y)
            c = self.trace(o, d, 1, self.empty_stack(len(o)), w0, spread)
            image[y0:y0 + len(ys)] = c.reshape(len(ys), s.width, spp, 3).mean(axis=2)
        return image

    def probe(self, px, py, rec):
        """Trace the samples of one pixel with recording on; returns the pixel's colour."""
        spp = self.spp()
        x, y = self.sample_positions(py, np.array([px]), spp)
        o, d, w0, spread = self.primary(x, y)
        ids = np.array([rec.root(o[i], d[i]) for i in range(len(o))])
        c = self.trace(o, d, 1, self.empty_stack(len(o)), w0, spread, rec, ids)
        return c.mean(axis=0), [rec.nodes[i] for i in ids]
