"""tracer: the NumPy wavefront ray tracer. Reads the scene IR only; never imports ``pxr``.

Names are imported on first use, so a render worker that needs only the
wavefront does not pay for the image writers (and colour-science).
"""

import importlib

_EXPORTS = {
    "render": "renderer",
    "RenderResult": "renderer",
    "build_render_scene": "scene",
    "RenderScene": "scene",
    "write_image": "image_io",
    "read_image": "image_io",
}

__all__ = list(_EXPORTS)


def __getattr__(name: str):
    if name in _EXPORTS:
        return getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    raise AttributeError(f"module 'tracer' has no attribute {name!r}")
