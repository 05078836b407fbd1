"""Probing: the ray tree of a pixel, or of any ray, traced by the render's own code.

A pixel probe traces exactly the samples the renderer traced for that pixel
(same sub-pixel offsets, same seed) through :func:`whitted.tracer.wavefront.radiance`
with a recorder observing it, so the tree's returned colour is the pixel's colour.
Under adaptive supersampling (``settings.adaptive_threshold`` > 0) the samples
are the points the adaptive render traced for that pixel, its corners and the
points of its cuts (:func:`whitted.tracer.adaptive.pixel_points`), one tree
each, with their image positions, weights and cut levels in
:attr:`Probe.sample_points`; the pixel's colour is their weighted sum.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from whitted.core.ir import SceneIR

from .adaptive import PixelPoints, pixel_points
from .camera import rays_through, sample_offsets
from .raytree import RayTree, RayTreeRecorder
from .scene import RenderScene, build_render_scene
from .wavefront import radiance


@dataclass(frozen=True)
class Probe:
    """The trace of one pixel (all its samples) or of one arbitrary ray."""

    label: str  # "px320_240" or "ray"
    pixel: tuple[int, int] | None  # (x, y), x from the left, y from the top
    tree: RayTree  # one root per sample
    color: np.ndarray  # (3,) linear RGB: the pixel's value (the mean of the roots' colours, or their weighted sum)
    sample_points: PixelPoints | None = None  # adaptive supersampling: where each root's ray went through, and its weight


def _probe(scene: RenderScene, label: str, pixel, origins: np.ndarray, directions: np.ndarray, points: PixelPoints | None = None) -> Probe:
    recorder = RayTreeRecorder(scene)
    radiance(scene, origins, directions, recorder)  # as a render does: NumPy's warnings go to the caller
    tree = recorder.build()
    color = tree.color[tree.roots()].mean(axis=0) if points is None else points.value
    return Probe(label, pixel, tree, color, points)


def adaptive_points(scene: RenderScene, x: int, y: int) -> PixelPoints:
    """The points the adaptive render traced for pixel ``(x, y)`` (traced here for their radiance, without trees)."""
    s = scene.settings
    return pixel_points(x, y, s.adaptive_threshold, lambda px, py: radiance(scene, *rays_through(scene, px, py)))


def probe_pixels(ir: SceneIR, pixels, precision: str = "float64", scene: RenderScene | None = None) -> list[Probe]:
    """Probe each ``(x, y)`` pixel; ``(0, 0)`` is the top-left pixel.

    Raises ``ValueError`` for a pixel outside the image.
    """
    scene = scene or build_render_scene(ir, precision)
    s = scene.settings
    probes = []
    for x, y in pixels:
        if not (0 <= x < s.width and 0 <= y < s.height):
            raise ValueError(f"pixel ({x}, {y}) is outside the {s.width}x{s.height} image")
        if s.adaptive_threshold > 0:
            points = adaptive_points(scene, x, y)
            origins, directions = rays_through(scene, points.x, points.y)
        else:
            points = None
            offsets = sample_offsets(s.seed, y, s.width, s.samples_per_pixel, range(x, x + 1))[0]
            origins, directions = rays_through(scene, x + offsets[:, 0], y + offsets[:, 1])
        probes.append(_probe(scene, f"px{x}_{y}", (int(x), int(y)), origins, directions, points))
    return probes


def probe_ray(ir: SceneIR, origin, direction, precision: str = "float64", scene: RenderScene | None = None) -> Probe:
    """Probe one ray from ``origin`` along ``direction`` (world space; normalized here)."""
    scene = scene or build_render_scene(ir, precision)
    if not np.all(np.isfinite(np.asarray(origin, dtype=np.float64))):
        raise ValueError(f"the ray origin must be finite, got {tuple(origin)}")
    d = np.asarray(direction, dtype=np.float64)
    length = np.linalg.norm(d)
    if not np.isfinite(length) or length == 0:
        raise ValueError(f"the ray direction must be a finite non-zero vector, got {tuple(direction)}")
    o = (np.asarray(origin, dtype=np.float64) - scene.origin_shift).astype(scene.dtype)[None, :]
    return _probe(scene, "ray", None, o, (d / length).astype(scene.dtype)[None, :])
