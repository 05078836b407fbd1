"""Primitive kinds as modules, found through one registry.

Every module of this package that defines ``SHAPE`` (a
:class:`whitted.tracer.shapes.base.Shape`) is one primitive kind; the
registry :data:`SHAPES` maps the name of its IR table to it, in the order of
:data:`whitted.core.ir.PRIMITIVE_KINDS`, which is the order of the global
primitive ids. Adding a kind means adding its IR table, a compiler reader and
one module here; the generic code (nearest hits, shadows, surface geometry,
(u, v), materials, snapshots) loops over the registry.
"""

from __future__ import annotations

from whitted.core.ir import PRIMITIVE_KINDS

from ..registry import defined_in_package
from .base import Shape


def _discover() -> dict[str, Shape]:
    found: dict[str, Shape] = {}
    for module, shape in defined_in_package(__name__, __path__, "SHAPE"):
        if shape.table in found:
            raise ImportError(f"{module} and another shape module both serve the IR table {shape.table!r}")
        found[shape.table] = shape
    unknown = sorted(set(found) - set(PRIMITIVE_KINDS))
    if unknown:
        raise ImportError(f"shape modules serve tables the IR does not declare in PRIMITIVE_KINDS: {', '.join(unknown)}")
    missing = [kind for kind in PRIMITIVE_KINDS if kind not in found]
    if missing:
        raise ImportError(f"no shape module in {__name__} serves the IR primitive kinds {', '.join(missing)}")
    return {kind: found[kind] for kind in PRIMITIVE_KINDS}


SHAPES: dict[str, Shape] = _discover()
"""IR table name -> its :class:`Shape`, in :data:`whitted.core.ir.PRIMITIVE_KINDS` order."""

__all__ = ["SHAPES", "Shape"]
