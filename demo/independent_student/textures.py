"""Texture lookups: images (nearest, bilinear, area) and the procedural patterns.

(s, t) = (0, 0) is the bottom-left corner of an image.  The area filter
averages the texture over a square footprint (its size in (s, t) is given
per lookup): images through a summed-area table, exactly across repeat and
mirror tile edges; procedural patterns by a 4 x 4 grid of samples.
All lookups are computed in float64.
"""
from __future__ import annotations

import numpy as np

# ---------------------------------------------------------------- wrapping


def wrap_index(i, n, mode):
    """Integer texel indices wrapped; also a mask of texels that are black."""
    if mode == "repeat":
        return np.mod(i, n), np.ones(i.shape, bool)
    if mode == "mirror":
        j = np.mod(i, 2 * n)
        return np.where(j < n, j, 2 * n - 1 - j), np.ones(i.shape, bool)
    inside = (i >= 0) & (i < n)
    return np.clip(i, 0, n - 1), (inside if mode == "black" else np.ones(i.shape, bool))


def texel(tex, ix, iy):
    h, w = tex.texels.shape[:2]
    x, okx = wrap_index(ix, w, tex.wrap[0])
    y, oky = wrap_index(iy, h, tex.wrap[1])
    return tex.texels[y, x] * (okx & oky)[:, None]


def image_coords(tex, st):
    """Continuous texel coordinates: x from the left, y from the top."""
    h, w = tex.texels.shape[:2]
    return st[:, 0] * w, (1.0 - st[:, 1]) * h


def lookup_nearest(tex, st):
    x, y = image_coords(tex, st)
    return texel(tex, np.floor(x).astype(int), np.floor(y).astype(int))


def lookup_bilinear(tex, st):
    x, y = image_coords(tex, st)
    x0, y0 = np.floor(x - 0.5), np.floor(y - 0.5)
    fx, fy = (x - 0.5 - x0)[:, None], (y - 0.5 - y0)[:, None]
    x0, y0 = x0.astype(int), y0.astype(int)
    return ((1 - fx) * (1 - fy) * texel(tex, x0, y0) + fx * (1 - fy) * texel(tex, x0 + 1, y0)
            + (1 - fx) * fy * texel(tex, x0, y0 + 1) + fx * fy * texel(tex, x0 + 1, y0 + 1))


def sat_at(tex, x, y):
    """Integral of the texels over [0, x] x [0, y] for x in [0, w], y in [0, h] (bilinear in a cell)."""
    sat = tex.sat
    h, w = tex.texels.shape[:2]
    x = np.clip(x, 0, w)
    y = np.clip(y, 0, h)
    x0 = np.minimum(np.floor(x).astype(int), w - 1)
    y0 = np.minimum(np.floor(y).astype(int), h - 1)
    fx, fy = (x - x0)[:, None], (y - y0)[:, None]
    return ((1 - fx) * (1 - fy) * sat[y0, x0] + fx * (1 - fy) * sat[y0, x0 + 1]
            + (1 - fx) * fy * sat[y0 + 1, x0] + fx * fy * sat[y0 + 1, x0 + 1])


def axis_terms(x, n, mode):
    """The cumulative integral along one axis of the wrapped texture, as a sum of
    coefficient * (integral of the base image up to position): two terms."""
    if mode == "repeat":
        q = np.floor(x / n)
        return [(q, np.full(x.shape, float(n))), (np.ones(x.shape), x - q * n)]
    if mode == "mirror":
        q = np.floor(x / (2 * n))
        r = x - q * 2 * n
        first = r <= n
        return [(np.where(first, 2 * q, 2 * q + 2), np.full(x.shape, float(n))),
                (np.where(first, 1.0, -1.0), np.where(first, r, 2 * n - r))]
    return [(np.ones(x.shape), np.clip(x, 0, n)), (np.zeros(x.shape), np.zeros(x.shape))]


def integral(tex, x, y):
    h, w = tex.texels.shape[:2]
    total = 0.0
    for cx, px in axis_terms(x, w, tex.wrap[0]):
        for cy, py in axis_terms(y, h, tex.wrap[1]):
            total = total + (cx * cy)[:, None] * sat_at(tex, px, py)
    return total


def lookup_area(tex, st, size):
    """Mean of the texture over the box of sides `size` (in s, t) centred at st."""
    h, w = tex.texels.shape[:2]
    x, y = image_coords(tex, st)
    hx = np.maximum(size[:, 0] * w, 1e-9) / 2
    hy = np.maximum(size[:, 1] * h, 1e-9) / 2
    x0, x1, y0, y1 = x - hx, x + hx, y - hy, y + hy
    clamp_x, clamp_y = tex.wrap[0] in ("clamp", "black"), tex.wrap[1] in ("clamp", "black")
    area = (x1 - x0) * (y1 - y0)
    if clamp_x or clamp_y:
        # clamp: average over the part of the box inside the image, black: outside is 0
        if clamp_x:
            cx0, cx1 = np.clip(x0, 0, w), np.clip(x1, 0, w)
            if tex.wrap[0] == "clamp":
                cx0 = np.minimum(cx0, w - 1e-6)
                cx1 = np.maximum(cx1, cx0 + 1e-6)
            x0, x1 = cx0, cx1
        if clamp_y:
            cy0, cy1 = np.clip(y0, 0, h), np.clip(y1, 0, h)
            if tex.wrap[1] == "clamp":
                cy0 = np.minimum(cy0, h - 1e-6)
                cy1 = np.maximum(cy1, cy0 + 1e-6)
            y0, y1 = cy0, cy1
        if "clamp" in tex.wrap:
            area = np.maximum((x1 - x0) * (y1 - y0), 1e-12)
    box = integral(tex, x1, y1) - integral(tex, x0, y1) - integral(tex, x1, y0) + integral(tex, x0, y0)
    return box / area[:, None]


# ---------------------------------------------------------------- procedurals

PERM = np.array([
    151, 160, 137, 91, 90, 15, 131, 13, 201, 95, 96, 53, 194, 233, 7, 225, 140, 36, 103, 30, 69,
    142, 8, 99, 37, 240, 21, 10, 23, 190, 6, 148, 247, 120, 234, 75, 0, 26, 197, 62, 94, 252, 219,
    203, 117, 35, 11, 32, 57, 177, 33, 88, 237, 149, 56, 87, 174, 20, 125, 136, 171, 168, 68, 175,
    74, 165, 71, 134, 139, 48, 27, 166, 77, 146, 158, 231, 83, 111, 229, 122, 60, 211, 133, 230,
    220, 105, 92, 41, 55, 46, 245, 40, 244, 102, 143, 54, 65, 25, 63, 161, 1, 216, 80, 73, 209, 76,
    132, 187, 208, 89, 18, 169, 200, 196, 135, 130, 116, 188, 159, 86, 164, 100, 109, 198, 173,
    186, 3, 64, 52, 217, 226, 250, 124, 123, 5, 202, 38, 147, 118, 126, 255, 82, 85, 212, 207, 206,
    59, 227, 47, 16, 58, 17, 182, 189, 28, 42, 223, 183, 170, 213, 119, 248, 152, 2, 44, 154, 163,
    70, 221, 153, 101, 155, 167, 43, 172, 9, 129, 22, 39, 253, 19, 98, 108, 110, 79, 113, 224, 232,
    178, 185, 112, 104, 218, 246, 97, 228, 251, 34, 242, 193, 238, 210, 144, 12, 191, 179, 162,
    241, 81, 51, 145, 235, 249, 14, 239, 107, 49, 192, 214, 31, 181, 199, 106, 157, 184, 84, 204,
    176, 115, 121, 50, 45, 127, 4, 150, 254, 138, 236, 205, 93, 222, 114, 67, 29, 24, 72, 243, 141,
    128, 195, 78, 66, 215, 61, 156, 180])


def perlin(p, perm):
    """Ken Perlin's improved noise (2002) at points (N, 3), in about [-1, 1]."""
    cell = np.floor(p).astype(int)
    f = p - cell
    i, j, k = (cell[:, a] & 255 for a in range(3))
    fade = f * f * f * (f * (f * 6 - 15) + 10)

    def grad(h, x, y, z):
        h = h & 15
        u = np.where(h < 8, x, y)
        v = np.where(h < 4, y, np.where((h == 12) | (h == 14), x, z))
        return np.where(h & 1, -u, u) + np.where(h & 2, -v, v)

    P = np.concatenate([perm, perm])
    total = 0.0
    for dx in (0, 1):
        for dy in (0, 1):
            for dz in (0, 1):
                h = P[P[P[i + dx] + j + dy] + k + dz]
                g = grad(h, f[:, 0] - dx, f[:, 1] - dy, f[:, 2] - dz)
                w = ((fade[:, 0] if dx else 1 - fade[:, 0]) * (fade[:, 1] if dy else 1 - fade[:, 1])
                     * (fade[:, 2] if dz else 1 - fade[:, 2]))
                total = total + w * g
    return total


def procedural(tex, st, pos):
    """RGB (N, 3) of a procedural pattern at (s, t) or, for solid noise, at `pos`."""
    prm = tex.params
    s, t = st[:, 0], st[:, 1]
    if tex.kind == "checker":
        a = (np.floor(2 * s) + np.floor(2 * t)) % 2 == 0
    elif tex.kind == "stripes":
        x = s if prm["direction"] == "s" else t
        a = (x - np.floor(x)) < prm["width"]
    elif tex.kind == "bricks":
        bw, bh = prm["brickSize"]
        row = np.floor(t / bh)
        x = s / bw + row * prm["rowOffset"]
        fx, fy = (x - np.floor(x)) * bw, (t / bh - row) * bh
        mortar = (fx < prm["mortarWidth"]) | (fy < prm["mortarWidth"])
        return np.where(mortar[:, None], np.array(prm["mortarColor"]), np.array(prm["brickColor"]))
    elif tex.kind == "noise":
        perm = PERM if prm["seed"] == 0 else np.random.default_rng(prm["seed"]).permutation(256)
        p = (np.column_stack([s, t, np.zeros_like(s)]) if prm["space"] == "st" else pos) * prm["frequency"]
        value, amp, norm = 0.0, 1.0, 0.0
        for _ in range(int(prm["octaves"])):
            value = value + amp * perlin(p, perm)
            norm += amp
            amp *= 0.5
            p = p * 2.0
        mix = np.clip(0.5 + 0.5 * value / norm, 0, 1)[:, None]    # 0: colour B, 1: colour A
        return mix * np.array(prm["colorA"]) + (1 - mix) * np.array(prm["colorB"])
    else:
        raise ValueError(tex.kind)
    return np.where(a[:, None], np.array(prm["colorA"]), np.array(prm["colorB"]))


# ---------------------------------------------------------------- entry point


def lookup(tex, uv, footprint, pos, filter_override="", point_lookup=False):
    """RGBA (N, 4) of a texture at surface coordinates uv (N, 2).

    footprint (N, 2) is the side of the averaged square in (u, v); pos (N, 3)
    the point in the space a solid texture uses."""
    m = tex.st_matrix
    st = uv @ m[:, :2].T + m[:, 2]
    size = footprint @ np.abs(m[:, :2]).T          # the square's box in (s, t)
    mode = "nearest" if point_lookup else (filter_override or tex.filter)
    if tex.kind == "image":
        if mode == "nearest":
            rgba = lookup_nearest(tex, st)
        elif mode == "bilinear":
            rgba = lookup_bilinear(tex, st)
        else:
            rgba = lookup_area(tex, st, size)
    else:
        if mode == "area" and tex.kind != "noise" or (mode == "area" and tex.params["space"] == "st"):
            offsets = (np.arange(4) + 0.5) / 4 - 0.5
            acc = 0.0
            for ox in offsets:
                for oy in offsets:
                    acc = acc + procedural(tex, st + size * np.array([ox, oy]), pos)
            rgb = acc / 16
        else:
            rgb = procedural(tex, st, pos)
        rgba = np.column_stack([rgb, np.ones(len(st))])
    return rgba * tex.scale + tex.bias
