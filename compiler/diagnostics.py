"""Collecting diagnostics while a stage compiles, with the layer of each opinion.

Compilation collects every problem of a scene before it stops (as pbrt does),
so an author fixes them all in one pass. Warnings (unsupported prims, skipped
features, unread attributes) go into the IR; errors raise :class:`CompileError`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from pxr import Usd, UsdGeom

from whitted.core.diagnostics import CompileError, Diagnostic

from .unread import ReadLog


def layer_of_prim(prim: Usd.Prim) -> str:
    """The file of the strongest layer that has an opinion on ``prim``."""
    stack = prim.GetPrimStack()
    return layer_name(stack[0].layer) if stack else ""


def layer_of_attribute(attribute: Usd.Attribute) -> str:
    """The file of the strongest opinion on ``attribute`` (or of its prim)."""
    stack = attribute.GetPropertyStack(Usd.TimeCode.EarliestTime())
    if stack:
        return layer_name(stack[0].layer)
    return layer_of_prim(attribute.GetPrim())


def layer_name(layer) -> str:
    """A layer as messages name it: its file's path, or its identifier when it has none (an anonymous layer)."""
    return layer.realPath or layer.identifier


@dataclass
class Collector:
    """Gathers errors and warnings while a scene compiles, and which attributes were read.

    It also carries the compile's one ``UsdGeom.XformCache`` (at whitted's
    time, the earliest), so that each prim's world transform is composed
    from its parent's cached one instead of from the root every time.
    """

    errors: list[Diagnostic] = field(default_factory=list)
    warnings: list[Diagnostic] = field(default_factory=list)
    reads: ReadLog = field(default_factory=ReadLog)
    transforms: UsdGeom.XformCache = field(default_factory=lambda: UsdGeom.XformCache(Usd.TimeCode.EarliestTime()))

    def error_at(self, prim: Usd.Prim, message: str, attribute: str = "", value: object = None) -> None:
        self.errors.append(self._at(prim, message, attribute, value))

    def warn_at(self, prim: Usd.Prim, message: str, attribute: str = "", value: object = None) -> None:
        self.warnings.append(self._at(prim, message, attribute, value))

    def _at(self, prim: Usd.Prim, message: str, attribute: str, value: object) -> Diagnostic:
        if attribute and prim.HasAttribute(attribute):
            layer = layer_of_attribute(prim.GetAttribute(attribute))
        else:
            layer = layer_of_prim(prim)
        return Diagnostic(message, layer, str(prim.GetPath()), attribute, value)

    def raise_if_errors(self) -> None:
        if self.errors:
            raise CompileError(self.errors)
