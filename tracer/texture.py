"""Texture evaluation: procedural patterns and images, with three filters.

Texture coordinates (s, t) have their origin at the image's bottom-left
corner (t up), as in USD. Every function takes ``(N, 2)`` coordinates and
returns ``(N, 4)`` linear RGBA.

Filters:

* ``nearest``: the texel under (s, t) (the course text: "do not worry about
  aliasing");
* ``bilinear``: the four nearest texels, weighted;
* ``area``: the average over the ray's footprint, a square of side ``f`` (in
  (s, t) units) around (s, t). Images use a summed-area table of the image,
  built once per texture: box integrals are exact under every wrap mode (a
  mix per axis too), across tile edges and beyond clamped or black edges.
  Procedural patterns average a 4 x 4 stratified grid over the footprint.
  Footprints under a texel are widened to one texel.

Wrap modes apply to images; procedural patterns are infinite.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from whitted.core.ir import TEXTURE_FILTERS, TEXTURE_KINDS, TEXTURE_SPACES, WRAP_MODES, Textures

NEAREST, BILINEAR, AREA = (TEXTURE_FILTERS.index(f) for f in TEXTURE_FILTERS)
REPEAT, MIRROR, CLAMP, BLACK = (WRAP_MODES.index(w) for w in WRAP_MODES)
SUPERSAMPLE = (np.stack(np.meshgrid(np.arange(4), np.arange(4)), axis=-1).reshape(-1, 2) + 0.5) / 4 - 0.5
# For solid textures: 16 stratified points in the cube of the footprint's side (2 x 2 x 4 cells).
SUPERSAMPLE_3D = (np.stack(np.meshgrid(np.arange(2), np.arange(2), np.arange(4), indexing="ij"), axis=-1).reshape(-1, 3) + 0.5) / np.array([2, 2, 4]) - 0.5


# --------------------------------------------------------------------------- procedural patterns


def checker(st: np.ndarray, params: np.ndarray) -> np.ndarray:
    """Squares of side 1/2: colour A where floor(2s) + floor(2t) is even."""
    even = (np.floor(2 * st[:, 0]) + np.floor(2 * st[:, 1])) % 2 == 0
    return np.where(even[:, None], params[0:3], params[3:6])


def stripes(st: np.ndarray, params: np.ndarray) -> np.ndarray:
    """Period-1 stripes across s (or t): colour A on the first ``width`` of each period."""
    coordinate = st[:, int(params[7])]
    return np.where(((coordinate % 1.0) < params[6])[:, None], params[0:3], params[3:6])


def bricks(st: np.ndarray, params: np.ndarray) -> np.ndarray:
    """Bricks of ``brickSize`` (s, t) in running bond: rows shifted by ``rowOffset`` of a brick."""
    width, height, mortar, offset = params[6], params[7], params[8], params[9]
    row = np.floor(st[:, 1] / height)
    x = (st[:, 0] + row * offset * width) % width
    y = st[:, 1] % height
    is_mortar = (x < mortar) | (y < mortar)
    return np.where(is_mortar[:, None], params[3:6], params[0:3])


_PERMUTATION_CACHE: dict[int, np.ndarray] = {}


def noise_permutation(seed: int) -> np.ndarray:
    """The noise texture's lattice permutation for ``seed``: 256 shuffled indices, repeated once ``(512,)``
    (the JSON scene of a handout carries it, so a student can reproduce the noise)."""
    if seed not in _PERMUTATION_CACHE:
        p = np.random.default_rng(seed).permutation(256)
        _PERMUTATION_CACHE[seed] = np.concatenate([p, p])
    return _PERMUTATION_CACHE[seed]


def _fade(t):
    return t * t * t * (t * (t * 6 - 15) + 10)


_GRADIENTS = np.array(
    [[1, 1, 0], [-1, 1, 0], [1, -1, 0], [-1, -1, 0], [1, 0, 1], [-1, 0, 1], [1, 0, -1], [-1, 0, -1],
     [0, 1, 1], [0, -1, 1], [0, 1, -1], [0, -1, -1], [1, 1, 0], [-1, 1, 0], [0, -1, 1], [0, -1, -1]],
    dtype=np.float64,
)


def perlin(points: np.ndarray, seed: int = 0) -> np.ndarray:
    """Ken Perlin's improved gradient noise (2002) at ``(N, 3)`` points, in about [-1, 1]."""
    perm = noise_permutation(seed)
    cell = np.floor(points).astype(np.int64)
    f = points - cell
    cell &= 255
    u, v, w = (_fade(f[:, k]) for k in range(3))
    corners = {}
    for dx in (0, 1):
        for dy in (0, 1):
            for dz in (0, 1):
                h = perm[perm[perm[cell[:, 0] + dx] + cell[:, 1] + dy] + cell[:, 2] + dz] & 15
                corners[dx, dy, dz] = np.einsum("nk,nk->n", _GRADIENTS[h], f - np.array([dx, dy, dz]))
    lerp = lambda a, b, t: a + t * (b - a)  # noqa: E731
    x00 = lerp(corners[0, 0, 0], corners[1, 0, 0], u)
    x10 = lerp(corners[0, 1, 0], corners[1, 1, 0], u)
    x01 = lerp(corners[0, 0, 1], corners[1, 0, 1], u)
    x11 = lerp(corners[0, 1, 1], corners[1, 1, 1], u)
    return lerp(lerp(x00, x10, v), lerp(x01, x11, v), w)


def noise(points: np.ndarray, params: np.ndarray) -> np.ndarray:
    """Fractal sum of Perlin noise (``octaves``, doubling frequency), mixing colour A into B."""
    frequency, octaves, seed = params[6], int(params[7]), int(params[8])
    value = np.zeros(points.shape[0])
    amplitude, norm = 1.0, 0.0
    for octave in range(octaves):
        value += amplitude * perlin(points * frequency * 2**octave, seed + octave)
        norm += amplitude
        amplitude *= 0.5
    mix = np.clip(0.5 + 0.5 * value / norm * 1.5, 0, 1)[:, None]
    return params[0:3] + mix * (params[3:6] - params[0:3])


PROCEDURALS = {"checker": checker, "stripes": stripes, "bricks": bricks}


# --------------------------------------------------------------------------- images


def _wrap_index(i: np.ndarray, size: int, mode: int):
    """Integer texel indices under a wrap mode; returns ``(index, valid)`` (``valid`` false for black)."""
    if mode == REPEAT:
        return i % size, np.ones(i.shape, bool)
    if mode == MIRROR:
        period = i % (2 * size)
        return np.where(period < size, period, 2 * size - 1 - period), np.ones(i.shape, bool)
    if mode == CLAMP:
        return np.clip(i, 0, size - 1), np.ones(i.shape, bool)
    return np.clip(i, 0, size - 1), (i >= 0) & (i < size)


def _axis_pieces(x: np.ndarray, size: int, mode: int):
    """The integral over ``[0, x]`` of one axis of the wrapped image, as weighted texel intervals.

    Returns a list of ``(low, high, weight)`` arrays: the wrapped integral is
    ``sum(weight * integral over [low, high] of the tile)``. For ``repeat`` it
    is ``q`` whole tiles plus ``[0, r]``; for ``mirror`` (period ``2 size``)
    ``2 q`` tiles, ``[0, min(r, size)]`` and the reflected ``[2 size - r, size]``;
    ``clamp`` continues with the edge texels' value outside; ``black`` with 0.
    """
    zero = np.zeros_like(x)
    full = np.full_like(x, size)
    if mode == REPEAT:
        q = np.floor(x / size)
        return [(zero, full, q), (zero, x - q * size, np.ones_like(x))]
    if mode == MIRROR:
        q = np.floor(x / (2 * size))
        r = x - q * 2 * size
        back = r > size
        return [(zero, full, 2 * q), (zero, np.minimum(r, size), np.ones_like(x)),
                (np.where(back, 2 * size - r, size), full, back.astype(x.dtype))]
    inside = [(zero, np.clip(x, 0, size), np.ones_like(x))]
    if mode == BLACK:
        return inside
    # Clamp: beyond the right edge the last texel repeats, left of 0 the first one (a negative length).
    return inside + [(full - 1, full, np.maximum(x - size, 0)), (zero, np.ones_like(x), np.minimum(x, 0))]


@dataclass
class Image:
    """An image texture: texels ``(H, W, 4)`` with row 0 at the top, and wrap modes for s and t."""

    texels: np.ndarray
    wrap: tuple[int, int]
    _sat: np.ndarray | None = None  # summed-area table of the tile, built on the first area lookup

    @classmethod
    def build(cls, texels: np.ndarray, wrap) -> "Image":
        # The IR's float32 texels, not a float64 copy: a 4096-square image stays 256 MiB, and each
        # lookup widens only the texels it reads (float32 -> float64 is exact, so the values are the same).
        return cls(np.asarray(texels), (int(wrap[0]), int(wrap[1])))

    @property
    def sat(self) -> np.ndarray:
        """``(H + 1, W + 1, 4)`` float64: ``sat[y, x]`` is the sum of the texels above and left of (x, y).

        Built in place (the two running sums write into the table itself), so
        the table, 512 MiB for a 4096-square image, is the only new array.
        """
        if self._sat is None:
            h, w, _ = self.texels.shape
            sat = np.zeros((h + 1, w + 1, 4))
            inner = sat[1:, 1:]
            inner[...] = self.texels  # widened in place (a cumsum that casts would buffer a full copy)
            np.cumsum(inner, axis=0, out=inner)
            np.cumsum(inner, axis=1, out=inner)
            self._sat = sat
        return self._sat

    def _texel(self, ix, iy):
        h, w, _ = self.texels.shape
        x, vx = _wrap_index(ix, w, self.wrap[0])
        y, vy = _wrap_index(iy, h, self.wrap[1])
        return np.where((vx & vy)[:, None], self.texels[y, x].astype(np.float64), 0.0)

    def nearest(self, st: np.ndarray) -> np.ndarray:
        h, w, _ = self.texels.shape
        return self._texel(np.floor(st[:, 0] * w).astype(np.int64), np.floor((1 - st[:, 1]) * h).astype(np.int64))

    def bilinear(self, st: np.ndarray) -> np.ndarray:
        h, w, _ = self.texels.shape
        x = st[:, 0] * w - 0.5
        y = (1 - st[:, 1]) * h - 0.5
        x0, y0 = np.floor(x).astype(np.int64), np.floor(y).astype(np.int64)
        fx, fy = (x - x0)[:, None], (y - y0)[:, None]
        return (
            (1 - fx) * (1 - fy) * self._texel(x0, y0) + fx * (1 - fy) * self._texel(x0 + 1, y0)
            + (1 - fx) * fy * self._texel(x0, y0 + 1) + fx * fy * self._texel(x0 + 1, y0 + 1)
        )

    def _table(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """The summed-area table at continuous coordinates in ``[0, W] x [0, H]`` (exact: bilinear in a cell)."""
        sat = self.sat
        h, w = sat.shape[0] - 1, sat.shape[1] - 1
        x0 = np.clip(np.floor(x).astype(np.int64), 0, w - 1)
        y0 = np.clip(np.floor(y).astype(np.int64), 0, h - 1)
        fx, fy = (x - x0)[:, None], (y - y0)[:, None]
        return (1 - fx) * (1 - fy) * sat[y0, x0] + fx * (1 - fy) * sat[y0, x0 + 1] + (1 - fx) * fy * sat[y0 + 1, x0] + fx * fy * sat[y0 + 1, x0 + 1]

    def _integral(self, x: np.ndarray, y: np.ndarray) -> np.ndarray:
        """Integral of the wrapped image over ``[0, x] x [0, y]`` (texel units)."""
        h, w, _ = self.texels.shape
        total = np.zeros((x.shape[0], 4))
        for x_lo, x_hi, x_weight in _axis_pieces(x, w, self.wrap[0]):
            for y_lo, y_hi, y_weight in _axis_pieces(y, h, self.wrap[1]):
                rectangle = self._table(x_hi, y_hi) - self._table(x_lo, y_hi) - self._table(x_hi, y_lo) + self._table(x_lo, y_lo)
                total += (x_weight * y_weight)[:, None] * rectangle
        return total

    def area(self, st: np.ndarray, footprint: np.ndarray) -> np.ndarray:
        """Mean of the wrapped image over the square of side ``footprint`` (st units) around each point.

        Boxes smaller than a texel are widened to one texel (then the mean is
        the bilinear value at the centre, for repeat and mirror).
        """
        h, w, _ = self.texels.shape
        half_x = np.maximum(footprint * w, 1.0) / 2
        half_y = np.maximum(footprint * h, 1.0) / 2
        cx, cy = st[:, 0] * w, (1 - st[:, 1]) * h
        x0, x1, y0, y1 = cx - half_x, cx + half_x, cy - half_y, cy + half_y
        box = self._integral(x1, y1) - self._integral(x0, y1) - self._integral(x1, y0) + self._integral(x0, y0)
        return box / ((x1 - x0) * (y1 - y0))[:, None]


# --------------------------------------------------------------------------- the scene's textures


@dataclass(frozen=True)
class TextureArrays:
    """Textures ready to evaluate; built once per render from the IR."""

    ir: Textures
    images: dict  # texture index -> Image
    st_scale: np.ndarray  # (T,) how much the st transform magnifies (sqrt |det|)

    @classmethod
    def build(cls, textures: Textures) -> "TextureArrays":
        images = {}
        for i, kind in enumerate(textures.kind):
            if TEXTURE_KINDS[kind] == "image":
                h, w = textures.image_shape[i]
                start = textures.image_offset[i]
                texels = textures.texels[start : start + h * w].reshape(h, w, 4)
                images[i] = Image.build(texels, tuple(textures.wrap[i]))
        st_scale = np.sqrt(np.abs(np.linalg.det(textures.st_transform[:, :, :2])))
        return cls(textures, images, st_scale)

    def evaluate(self, i: int, uv: np.ndarray, footprints: dict, object_point: np.ndarray, world_point: np.ndarray, filter_override: str = "") -> np.ndarray:
        """RGBA ``(N, 4)`` of texture ``i`` at surface coordinates ``uv``.

        ``footprints`` holds each hit's footprint side in ``"uv"``, ``"object"``
        and ``"world"`` units; a texture uses the one of its own space.
        """
        t = self.ir
        st = uv @ t.st_transform[i][:, :2].T + t.st_transform[i][:, 2]
        footprint = footprints["uv"] * self.st_scale[i]
        chosen = TEXTURE_FILTERS.index(filter_override) if filter_override else int(t.filter[i])
        kind = TEXTURE_KINDS[t.kind[i]]
        if kind == "image":
            image = self.images[i]
            if chosen == NEAREST:
                value = image.nearest(st)
            elif chosen == BILINEAR:
                value = image.bilinear(st)
            else:
                value = image.area(st, footprint)
        else:
            value = np.ones((st.shape[0], 4))
            value[:, :3] = self._procedural(i, kind, st, footprint, footprints, object_point, world_point, chosen == AREA)
        return value * t.scale[i] + t.bias[i]

    def _procedural(self, i, kind, st, footprint, footprints, object_point, world_point, area: bool) -> np.ndarray:
        params = self.ir.params[i]
        if kind == "noise":
            space = TEXTURE_SPACES[self.ir.space[i]]
            if space == "st":
                points, offsets, size = np.concatenate([st, np.zeros((st.shape[0], 1))], axis=1), None, footprint
            else:
                points = object_point if space == "object" else world_point
                size = footprints[space]  # the footprint in the noise's own space
            if not area:
                return noise(points, params)
            offsets = (
                np.concatenate([SUPERSAMPLE, np.zeros((len(SUPERSAMPLE), 1))], axis=1) if space == "st" else SUPERSAMPLE_3D
            )
            samples = points[:, None, :] + offsets[None] * size[:, None, None]
            return noise(samples.reshape(-1, 3), params).reshape(len(points), -1, 3).mean(axis=1)
        pattern = PROCEDURALS[kind]
        if not area:
            return pattern(st, params)
        samples = st[:, None, :] + SUPERSAMPLE[None] * footprint[:, None, None]
        return pattern(samples.reshape(-1, 2), params).reshape(len(st), -1, 3).mean(axis=1)
