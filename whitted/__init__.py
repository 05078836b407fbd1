"""whitted: a declarative scene compiler, recursive ray tracer and grader.

The pipeline flows one way::

    USD scene --compiler--> SceneIR (.npz) --tracer--> images and ray trees --grader

This package holds what every stage shares: the version, the scene IR (the
contract between compiler and tracer) and the command-line interface. It never
imports ``pxr``; only :mod:`compiler` does.
"""

__version__ = "0.1.0"
