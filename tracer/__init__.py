"""whitted.tracer: the NumPy wavefront ray tracer. Reads the scene IR only; never imports ``pxr``.

Its public entry points are :func:`whitted.tracer.renderer.render` (a whole
image) and :mod:`whitted.tracer.probe` (the ray tree of a pixel or a ray).
"""

from .renderer import RenderResult, render
from .scene import RenderScene, build_render_scene

__all__ = ["render", "RenderResult", "build_render_scene", "RenderScene"]
