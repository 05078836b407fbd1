"""whitted: a declarative scene compiler, recursive ray tracer and grader.

The pipeline flows one way::

    USD scene --compiler--> SceneIR (.npz) --tracer--> images and ray trees --> files --> grader

The public API (``docs/python-api.md``)::

    import whitted
    scene = whitted.load("scenes/whitted_1980.usda")     # USD (compiled now) or an IR file (.npz)
    image = whitted.render(scene, width=320, spp=4)      # render options by the command's names
    image.save("out.png")                                # .png (sRGB) or .exr (linear)
    tree = whitted.trace(scene, pixel=(160, 120), width=320)
    tree.save_svg("px.svg"); tree.save_ply("px.ply"); tree.save_json("px.tree.json")
    scene = whitted.SceneBuilder().sphere((0, 0, 0), 1.0).camera((0, 0, 5), (0, 0, 0)).build()

Importing ``whitted`` loads nothing but this file: the API's names resolve on
first use, and the tracer, the compiler (USD) and OpenImageIO load when a call
first needs them. Keeping NumPy out of ``import whitted`` is what lets the
``whitted`` command ask OpenBLAS for one thread before NumPy loads (OpenBLAS
reads that setting once; see ``whitted.cli``).

The installed package is this one name, with the stages below it:

* :mod:`whitted.core`: what every stage shares (the IR, the snapshot format,
  image and colour I/O, diagnostics, atomic files); it imports no stage;
* :mod:`whitted.compiler`: USD to IR, the only package that imports ``pxr``;
* :mod:`whitted.tracer`: IR to images and ray trees;
* :mod:`whitted.simulation`: the process simulation drawn from snapshots (SVG, PLY);
* :mod:`whitted.grader`: submissions against golden files (reads files only);
* :mod:`whitted.cli`: the ``whitted`` command, above all of them; beside it the
  public API (:mod:`whitted.api`, :mod:`whitted.builder`, :mod:`whitted.results`).
"""

from whitted.core.version import __version__  # the one declaration (no stage imports this file for it)

import importlib
from typing import TYPE_CHECKING

_API = {
    "load": "whitted.api",
    "render": "whitted.api",
    "trace": "whitted.api",
    "SceneBuilder": "whitted.builder",
    "Image": "whitted.results",
    "Trace": "whitted.results",
}

__all__ = [*_API, "__version__"]

if TYPE_CHECKING:
    from whitted.api import load, render, trace
    from whitted.builder import SceneBuilder
    from whitted.results import Image, Trace


def __getattr__(name: str):
    if name in _API:
        value = getattr(importlib.import_module(_API[name]), name)
        globals()[name] = value  # resolve once
        return value
    raise AttributeError(f"module 'whitted' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_API))
