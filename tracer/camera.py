"""Primary rays: pixel samples on the view-plane window, from the eye.

Pixel ``(x, y)`` is column ``x`` from the left and row ``y`` from the top;
``(0, 0)`` is the top-left pixel. A sample at offset ``(sx, sy)`` in
``[0, 1)^2`` inside the pixel lies at::

    window_origin + (x + sx) / width * window_u + (y + sy) / height * window_v

With one sample per pixel the offset is the pixel centre ``(0.5, 0.5)``.
With ``spp`` samples the pixel is cut into an ``a x b`` grid (``a * b = spp``,
as square as ``spp`` allows) and each stratum gets one uniformly jittered
sample. The jitter of row ``y`` comes from a generator seeded with
``(seed, y)``, so an image does not depend on how rows are split into tiles
or workers.
"""

from __future__ import annotations

import math

import numpy as np

from .optics import normalize
from .scene import RenderScene


def strata(spp: int) -> tuple[int, int]:
    """``(columns, rows)`` of the stratification grid for ``spp`` samples."""
    columns = int(math.isqrt(spp))
    while spp % columns:
        columns -= 1
    return columns, spp // columns


def sample_offsets(seed: int, row: int, width: int, spp: int, columns: range | None = None) -> np.ndarray:
    """Sub-pixel offsets ``(len(columns), spp, 2)`` in ``[0, 1)`` for pixels ``columns`` of ``row`` (default: all ``width``).

    The offsets of a pixel do not depend on ``columns``: the row's generator
    is advanced past the pixels before ``columns.start`` (each takes ``2 spp``
    draws), so a part of a row gets exactly the values of the whole row.
    """
    columns = range(width) if columns is None else columns
    if spp == 1:
        return np.full((len(columns), 1, 2), 0.5)
    strata_columns, strata_rows = strata(spp)
    generator = np.random.default_rng([seed, row])
    generator.bit_generator.advance(columns.start * spp * 2)  # PCG64: one draw per float64
    jitter = generator.random((len(columns), spp, 2))
    index = np.arange(spp)
    cell = np.stack([index % strata_columns, index // strata_columns], axis=1)  # (spp, 2)
    return (cell[None] + jitter) / np.array([strata_columns, strata_rows])


def rays_through(scene: RenderScene, x: np.ndarray, y: np.ndarray):
    """Rays through continuous image positions ``x, y`` (pixels, from the top-left corner).

    Returns ``(origins, directions)``, each ``(N, 3)`` in the scene's dtype, in
    render space (world minus :attr:`RenderScene.origin_shift`: the eye is at
    the origin, so ``window - eye`` loses nothing to the eye's distance from
    the world's origin).
    """
    s = scene.settings
    fx = (np.asarray(x, dtype=scene.dtype) / s.width)[:, None]
    fy = (np.asarray(y, dtype=scene.dtype) / s.height)[:, None]
    on_window = scene.window_origin[None, :] + fx * scene.window_u[None, :] + fy * scene.window_v[None, :]
    if scene.orthographic:
        return on_window, np.broadcast_to(scene.camera_forward, on_window.shape).copy()
    origins = np.broadcast_to(scene.camera_eye, on_window.shape).copy()
    return origins, normalize(on_window - origins)


def row_samples(scene: RenderScene, rows: range, columns: range | None = None):
    """Primary rays for every sample of pixels ``columns`` (default: all) of every row of ``rows``, pixel-major.

    Returns ``(origins, directions)`` of shape ``(len(rows) * len(columns) * spp, 3)``.
    """
    return rays_through(scene, *sample_positions(scene, rows, columns))


def sample_positions(scene: RenderScene, rows: range, columns: range | None = None) -> tuple[np.ndarray, np.ndarray]:
    """``(x, y)`` float64 image positions of :func:`row_samples`' rays, pixel-major."""
    s = scene.settings
    columns = range(s.width) if columns is None else columns
    xs, ys = [], []
    for row in rows:
        offsets = sample_offsets(s.seed, row, s.width, s.samples_per_pixel, columns)
        xs.append((np.arange(columns.start, columns.stop)[:, None] + offsets[..., 0]).ravel())
        ys.append((row + offsets[..., 1]).ravel())
    return np.concatenate(xs), np.concatenate(ys)
