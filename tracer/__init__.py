"""tracer: the NumPy wavefront ray tracer. Reads the scene IR only; never imports ``pxr``."""

from .image_io import read_image, write_image
from .render import RenderResult, render
from .scene import RenderScene, build_render_scene

__all__ = ["render", "RenderResult", "build_render_scene", "RenderScene", "write_image", "read_image"]
