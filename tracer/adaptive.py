"""Adaptive supersampling as in Whitted (1980): trace pixel corners, subdivide only where they disagree.

Pixel ``(x, y)`` is the square ``[x, x + 1] x [y, y + 1]`` in image
coordinates (pixels, from the top-left corner). Its four corners are traced
(a corner is shared by up to four pixels and traced once per tile). A square
whose corner radiances differ by more than the threshold (the largest
``max - min`` over the four corners, in any channel of linear RGB) is cut into
four: the five new points (the centre and the edge midpoints) are traced and
each quarter is judged in turn, down to :data:`MAX_LEVEL` cuts. A square
that is not cut contributes the mean of its corners, weighted by its area.

Everything is vectorized over the squares of a level; the points of a level
are deduplicated on an integer lattice (``2 ** MAX_LEVEL`` steps per pixel),
so a midpoint shared by two cut squares is traced once. A pixel's value
depends only on its own squares, added in a fixed order, so the image does
not depend on how the image is cut into tiles or workers.
"""

from __future__ import annotations

from typing import Callable

import numpy as np

MAX_LEVEL = 3
"""Most cuts of a pixel: a pixel is at most 8 x 8 squares (81 points)."""

RadianceAt = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""``radiance_at(x, y)``: linear RGB ``(N, 3)`` of primary rays through image positions ``x, y`` ``(N,)`` (pixels)."""


def adaptive_pixels(
    rows: range, columns: range, threshold: float, radiance_at: RadianceAt, max_level: int = MAX_LEVEL
) -> np.ndarray:
    """Linear RGB ``(len(rows), len(columns), 3)`` of pixels ``columns`` of ``rows``, adaptively supersampled.

    ``threshold`` > 0 is the largest corner difference (linear RGB, any
    channel) a square may have and still be left whole; ``radiance_at`` traces
    the points (one call for the corners, then one per level that cuts).
    """
    if not threshold > 0:
        raise ValueError(f"adaptive supersampling needs a threshold > 0, got {threshold!r}")
    scale = 1 << max_level  # lattice steps per pixel
    height, width = len(rows), len(columns)
    corner_y, corner_x = np.meshgrid(
        np.arange(rows.start, rows.stop + 1), np.arange(columns.start, columns.stop + 1), indexing="ij"
    )
    corner = radiance_at(corner_x.ravel().astype(np.float64), corner_y.ravel().astype(np.float64))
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
        spread = (values.max(axis=1) - values.min(axis=1)).max(axis=1)
        cut = spread > threshold if level < max_level else np.zeros(len(pixel), dtype=bool)
        whole = ~cut
        area = (size / scale) ** 2
        np.add.at(sums, pixel[whole], values[whole].mean(axis=1) * area)
        if not cut.any():
            break
        left, top, pixel, values = _quarters(left[cut], top[cut], pixel[cut], values[cut], size, scale, radiance_at)
        size //= 2
    return sums.reshape(height, width, 3)


def _quarters(left, top, pixel, values, size, scale, radiance_at):
    """The four quarters of each square (``left``, ``top``, ``pixel``: ``(N,)``; ``values`` ``(N, 4, 3)``), new points traced."""
    half = size // 2
    # The five new points of each square, in the 3 x 3 grid (column, row) of its quarters' corners.
    new_cells = ((1, 0), (0, 1), (1, 1), (2, 1), (1, 2))
    x = np.stack([left + c * half for c, _ in new_cells], axis=1).ravel()
    y = np.stack([top + r * half for _, r in new_cells], axis=1).ravel()
    key = x.astype(np.int64) * (np.int64(1) << 32) + y.astype(np.int64)
    unique, inverse = np.unique(key, return_inverse=True)
    traced = radiance_at((unique >> 32).astype(np.float64) / scale, (unique & 0xFFFFFFFF).astype(np.float64) / scale)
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
