"""whitted: a declarative scene compiler, recursive ray tracer and grader.

The pipeline flows one way::

    USD scene --compiler--> SceneIR (.npz) --tracer--> images and ray trees --> files --> grader

The installed package is this one name, with the stages below it:

* :mod:`whitted.core`: what every stage shares (the IR, the snapshot format,
  image and colour I/O, diagnostics, atomic files); it imports no stage;
* :mod:`whitted.compiler`: USD to IR, the only package that imports ``pxr``;
* :mod:`whitted.tracer`: IR to images and ray trees;
* :mod:`whitted.simulation`: the process simulation drawn from snapshots (SVG, PLY);
* :mod:`whitted.grader`: submissions against golden files (reads files only);
* :mod:`whitted.cli`: the ``whitted`` command, above all of them.
"""

__version__ = "0.1.0"
