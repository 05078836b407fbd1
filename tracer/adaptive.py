"""Adaptive supersampling as in Whitted (1980): trace pixel corners, subdivide only where they disagree.

Pixel ``(x, y)`` is the square ``[x, x + 1] x [y, y + 1]`` in image
coordinates (pixels, from the top-left corner). Its four corners are traced
(a corner is shared by up to four pixels and traced once per tile). A square
whose corners differ by more than the threshold is cut into four. The
difference is judged on the sRGB-encoded values (linear RGB clipped to
[0, 1] and encoded, as the image is written and its error measured): the
largest ``max - min`` over the four corners in any channel. (In linear RGB a
difference of 0.05 between two bright corners is invisible and one between two
dark corners is glaring; Mitchell 1987 makes the same point with a contrast
ratio. The encoded values put the threshold on the scale of the output's
codes: 0.02 is about 5 of 255.) Such a square is cut: the five new points
(the centre and the edge midpoints) are traced and each quarter is judged in
turn, down to :data:`MAX_LEVEL` cuts. A square
that is not cut contributes the mean of its corners, weighted by its area.

Everything is vectorized over the squares of a level; the points of a level
are deduplicated on an integer lattice (``2 ** MAX_LEVEL`` steps per pixel),
so a midpoint shared by two cut squares is traced once. A pixel's value
depends only on its own squares, added in a fixed order, so the image does
not depend on how the image is cut into tiles or workers; for the same
reason :func:`pixel_points` (the probe's view of one pixel) traces exactly
the points the render traced for that pixel, and says what each weighs.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from whitted.core.colours import srgb_encode

MAX_LEVEL = 3
"""Most cuts of a pixel: a pixel is at most 8 x 8 squares (81 points)."""

MAX_POINTS = ((1 << MAX_LEVEL) + 1) ** 2
"""Most points traced for one pixel."""

CHUNK_POINTS = 4096
"""At most this many points go through ``radiance_at`` together: a level's working set is bounded whatever the
number of cut pixels, so a tile can be large (few tile edges, whose corners both tiles trace). Measured at 160 x 120,
threshold 0.05: runs of 4096 with 2-spp tiles render about 10% faster than runs of 16384 with 16-spp tiles
(whitted_1980 and refraction, interleaved)."""

RadianceAt = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""``radiance_at(x, y)``: linear RGB ``(N, 3)`` of primary rays through image positions ``x, y`` ``(N,)`` (pixels)."""


def adaptive_pixels(
    rows: range, columns: range, threshold: float, radiance_at: RadianceAt, max_level: int = MAX_LEVEL,
    leaves: list | None = None,
) -> np.ndarray:
    """Linear RGB ``(len(rows), len(columns), 3)`` of pixels ``columns`` of ``rows``, adaptively supersampled.

    ``threshold`` > 0 is the largest corner difference (sRGB-encoded, any
    channel, :func:`corner_spread`) a square may have and still be left whole; ``radiance_at`` traces
    the points (one call for the corners, then one per level that cuts, each
    split into runs of at most :data:`CHUNK_POINTS`).
    A ``leaves`` list receives, per level, the squares left whole:
    ``(left, top, size, pixel)``, lattice positions and size (``2 ** max_level``
    steps per pixel) and the index of the pixel (row-major in the block).
    """
    if not threshold > 0:
        raise ValueError(f"adaptive supersampling needs a threshold > 0, got {threshold!r}")
    scale = 1 << max_level  # lattice steps per pixel
    height, width = len(rows), len(columns)
    corner_y, corner_x = np.meshgrid(
        np.arange(rows.start, rows.stop + 1), np.arange(columns.start, columns.stop + 1), indexing="ij"
    )
    corner = _in_chunks(radiance_at, corner_x.ravel().astype(np.float64), corner_y.ravel().astype(np.float64))
    corner = corner.reshape(height + 1, width + 1, 3)
    # Squares: lattice position of the top-left corner, the pixel they belong to, and the corner radiances
    # (N, 4, 3) ordered top-left, top-right, bottom-left, bottom-right.
    pixel_y, pixel_x = np.meshgrid(np.arange(height), np.arange(width), indexing="ij")
    pixel = (pixel_y * width + pixel_x).ravel()
    left = (columns.start + pixel_x.ravel()) * scale
    top = (rows.start + pixel_y.ravel()) * scale
    values = np.stack(
        [corner[:-1, :-1], corner[:-1, 1:], corner[1:, :-1], corner[1:, 1:]], axis=2
    ).reshape(height * width, 4, 3)
    sums = np.zeros((height * width, 3), dtype=corner.dtype)
    size = scale
    for level in range(max_level + 1):
        cut = corner_spread(values) > threshold if level < max_level else np.zeros(len(pixel), dtype=bool)
        whole = ~cut
        area = (size / scale) ** 2
        np.add.at(sums, pixel[whole], values[whole].mean(axis=1) * area)
        if leaves is not None:
            leaves.append((left[whole], top[whole], size, pixel[whole]))
        if not cut.any():
            break
        left, top, pixel, values = _quarters(left[cut], top[cut], pixel[cut], values[cut], size, scale, radiance_at)
        size //= 2
    return sums.reshape(height, width, 3)


@dataclass(frozen=True)
class PixelPoints:
    """The points adaptive supersampling traced for one pixel, and what each contributes to it."""

    x: np.ndarray  # (N,) float64 image position (pixels from the left edge)
    y: np.ndarray  # (N,) float64 image position (pixels from the top edge)
    weight: np.ndarray  # (N,) float64 share of the pixel's value; sums to 1 (the value is sum(weight * radiance))
    level: np.ndarray  # (N,) int: 0 for a corner, L for a point traced at the L-th cut
    value: np.ndarray  # (3,) linear RGB: the pixel as the render computes it


def pixel_points(x: int, y: int, threshold: float, radiance_at: RadianceAt, max_level: int = MAX_LEVEL) -> PixelPoints:
    """The points traced for pixel ``(x, y)``, ordered by level, then row, then column (its 4 corners first).

    A pixel's squares depend on its own points only, so the points, their
    weights and the value are the render's for that pixel, whatever tile it
    was in. A point's weight is the sum over the whole squares it is a corner
    of: a quarter of the square's area (in pixels).
    """
    leaves: list = []
    value = adaptive_pixels(range(y, y + 1), range(x, x + 1), threshold, radiance_at, max_level, leaves)[0, 0]
    scale = 1 << max_level
    corners = [(left + dx * size, top + dy * size, np.full(len(left), (size / scale) ** 2 / 4))
               for left, top, size, _ in leaves for dx in (0, 1) for dy in (0, 1)]
    lattice_x = np.concatenate([c[0] for c in corners]).astype(np.int64)
    lattice_y = np.concatenate([c[1] for c in corners]).astype(np.int64)
    shares = np.concatenate([c[2] for c in corners])
    points, inverse = np.unique(np.stack([lattice_x, lattice_y], axis=1), axis=0, return_inverse=True)
    weight = np.bincount(inverse.ravel(), weights=shares, minlength=len(points))
    level = _lattice_levels(points, max_level)
    order = np.lexsort((points[:, 0], points[:, 1], level))
    return PixelPoints(points[order, 0] / scale, points[order, 1] / scale, weight[order], level[order], value)


def _lattice_levels(points: np.ndarray, max_level: int) -> np.ndarray:
    """The cut at which each lattice point ``(M, 2)`` is first traced: 0 on the pixel grid, else the first level whose grid holds it."""
    level = np.full(len(points), max_level, dtype=np.int64)
    for cut in range(max_level - 1, -1, -1):  # coarsest last, so it wins
        on_grid = (points % (1 << (max_level - cut)) == 0).all(axis=1)
        level[on_grid] = cut
    return level


def corner_spread(values: np.ndarray) -> np.ndarray:
    """Largest ``max - min`` over the corners of each square, any channel, sRGB-encoded: ``(N,)`` from linear ``(N, 4, 3)``."""
    encoded = srgb_encode(values)
    return (encoded.max(axis=1) - encoded.min(axis=1)).max(axis=1)


def _in_chunks(radiance_at: RadianceAt, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """``radiance_at(x, y)`` in runs of at most :data:`CHUNK_POINTS` points (a ray's radiance does not depend on its run)."""
    if len(x) <= CHUNK_POINTS:
        return radiance_at(x, y)
    return np.concatenate([radiance_at(x[i : i + CHUNK_POINTS], y[i : i + CHUNK_POINTS]) for i in range(0, len(x), CHUNK_POINTS)])


def _quarters(left, top, pixel, values, size, scale, radiance_at):
    """The four quarters of each square (``left``, ``top``, ``pixel``: ``(N,)``; ``values`` ``(N, 4, 3)``), new points traced."""
    half = size // 2
    # The five new points of each square, in the 3 x 3 grid (column, row) of its quarters' corners.
    new_cells = ((1, 0), (0, 1), (1, 1), (2, 1), (1, 2))
    x = np.stack([left + c * half for c, _ in new_cells], axis=1).ravel()
    y = np.stack([top + r * half for _, r in new_cells], axis=1).ravel()
    key = x.astype(np.int64) * (np.int64(1) << 32) + y.astype(np.int64)
    unique, inverse = np.unique(key, return_inverse=True)
    traced = _in_chunks(radiance_at, (unique >> 32).astype(np.float64) / scale, (unique & 0xFFFFFFFF).astype(np.float64) / scale)
    new = traced[inverse.ravel()].reshape(len(left), 5, 3)
    grid = np.empty((len(left), 3, 3, 3), dtype=values.dtype)  # (square, row, column, rgb)
    grid[:, 0, 0], grid[:, 0, 2], grid[:, 2, 0], grid[:, 2, 2] = values[:, 0], values[:, 1], values[:, 2], values[:, 3]
    for index, (c, r) in enumerate(new_cells):
        grid[:, r, c] = new[:, index]
    quarters = ((0, 0), (1, 0), (0, 1), (1, 1))  # (column, row) of each quarter's top-left cell
    quarter_values = np.stack(
        [np.stack([grid[:, r, c], grid[:, r, c + 1], grid[:, r + 1, c], grid[:, r + 1, c + 1]], axis=1) for c, r in quarters],
        axis=1,
    ).reshape(-1, 4, 3)
    quarter_left = np.stack([left + c * half for c, _ in quarters], axis=1).ravel()
    quarter_top = np.stack([top + r * half for _, r in quarters], axis=1).ravel()
    return quarter_left, quarter_top, np.repeat(pixel, 4), quarter_values
