"""Light kinds as modules, found through one registry.

Every module of this package that defines ``LIGHT`` (a
:class:`whitted.tracer.lights.base.LightKind`) is one light kind; the
registry :data:`LIGHTS` maps its IR code (``lights.kind``) to it. Adding a
kind means adding its code (and any columns) to the IR's light table, a
compiler reader and one module here.
"""

from __future__ import annotations

from whitted.core.ir import IRError

from ..registry import defined_in_package
from .base import LightKind


def _discover() -> dict[int, LightKind]:
    found: dict[int, LightKind] = {}
    for module, kind in defined_in_package(__name__, __path__, "LIGHT"):
        if kind.code in found:
            raise ImportError(f"{module} and {found[kind.code].name!r} both claim light kind code {kind.code}")
        found[kind.code] = kind
    return dict(sorted(found.items()))


LIGHTS: dict[int, LightKind] = _discover()
"""IR light kind code -> its :class:`LightKind`."""


def light_kind(code: int) -> LightKind:
    """The kind of IR code ``code``; :class:`whitted.core.ir.IRError` naming the known kinds if there is none."""
    try:
        return LIGHTS[int(code)]
    except KeyError:
        known = ", ".join(f"{c} {k.name}" for c, k in LIGHTS.items())
        raise IRError(f"lights.kind: {int(code)} is not a light kind whitted traces (known: {known})") from None


__all__ = ["LIGHTS", "LightKind", "light_kind"]
