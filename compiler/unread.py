"""Unread attributes: what the compiler read, and a warning for what it did not.

Like pbrt's "unused parameter" check, every reader records the attributes it
reads (through :mod:`whitted.compiler.values`), and one pass at the end of a
compile compares them with what the scene authored. A prim *whitted compiles*
is one from which a reader read an attribute of its own (a gprim, a CSG solid
or operand, a light, the camera, the render settings, a material, a shader);
attributes that USD evaluates on whitted's behalf (transforms, visibility,
the camera's lens) are recorded where whitted asks USD for them. The rule is
documented in ``docs/scene-format.md`` (Errors and warnings).

A reported attribute carries the nearest name the prim's schemas or its
reader know ("did you mean whitted:kd?").
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field
from fnmatch import fnmatchcase
from typing import TYPE_CHECKING

from pxr import Sdf, Sdr, Usd, UsdGeom, UsdShade

if TYPE_CHECKING:
    from .diagnostics import Collector

NAMESPACE = "whitted:"
WARNING = "unread attribute"

# Attributes USD's own machinery consumes for what whitted asks of it, on any prim:
# extents (bounds), UsdShade outputs (the ends of connections) and shader identification.
USD_CONSUMED = ("extent", "outputs:*", "info:*")

# whitted's schemas, for a whitted: attribute authored where its schema is not applied.
_WHITTED_SCHEMAS = (
    ("WhittedMaterialAPI", 'a Material with apiSchemas = ["WhittedMaterialAPI"]'),
    ("WhittedRenderSettingsAPI", 'a RenderSettings prim with apiSchemas = ["WhittedRenderSettingsAPI"]'),
    ("CsgBoolean", "a CsgBoolean prim"),
)
SUGGESTION_CUTOFF = 0.8  # difflib ratio; names share namespaces, so a lower cutoff suggests unrelated names


@dataclass
class ReadLog:
    """The attributes read during one compile, by prim path (an ``Sdf.Path``: hashed without making a string).

    ``compiled`` holds the prims whitted compiles, in the order first read:
    their every authored attribute must have been read.
    """

    names: dict[Sdf.Path, set[str]] = field(default_factory=dict)
    compiled: dict[Sdf.Path, Usd.Prim] = field(default_factory=dict)

    def read(self, prim: Usd.Prim, name: str) -> None:
        """A reader read attribute ``name`` of ``prim``: the prim is one whitted compiles."""
        path = prim.GetPath()
        self.names.setdefault(path, set()).add(name)
        self.compiled.setdefault(path, prim)

    def consumed(self, prim: Usd.Prim, *names: str) -> None:
        """USD evaluated ``names`` of ``prim`` for whitted (a transform, visibility); not a compile of the prim."""
        self.names.setdefault(prim.GetPath(), set()).update(names)


def report_unread(stage: Usd.Stage, collector: Collector) -> None:
    """Warn about every authored attribute that no reader read.

    On prims whitted compiles, every authored attribute is checked; on every
    other prim, the ``whitted:`` attributes that no schema of the prim defines
    (typos, or a whitted schema that is not applied). Abstract prims (classes)
    are skipped: their opinions are checked on the prims that inherit them.
    """
    log = collector.reads
    whitted_names = _whitted_schema_names()
    for prim in Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies()):
        path = prim.GetPath()
        compiled = path in log.compiled
        read = log.names.get(path, set())
        unread = [
            name
            for name in (attribute.GetName() for attribute in prim.GetAuthoredAttributes())
            if name not in read
            and (compiled or name.startswith(NAMESPACE))
            and not any(fnmatchcase(name, pattern) for pattern in USD_CONSUMED)
        ]
        if not unread:
            continue  # the common case: the schemas need not be looked at
        known = _known_names(prim)
        for name in unread:
            if compiled or name not in known:
                collector.warn_at(prim, _message(prim, name, read | known, whitted_names), name)


def _message(prim: Usd.Prim, name: str, candidates: set[str], whitted_names: dict[str, str]) -> str:
    if name.startswith("xformOp:"):
        return f"{WARNING}: it is not in xformOpOrder, so USD does not apply it"
    if name == "primvars:displayColor":
        return f"{WARNING}: the bound material gives the colour"
    if name in candidates:
        return f"{WARNING}: whitted ignores it on {_kind(prim)}"
    if name in whitted_names:
        return f"{WARNING}: {name} belongs on {whitted_names[name]}"
    pool = candidates | (set(whitted_names) if name.startswith(NAMESPACE) else set())
    nearest = difflib.get_close_matches(name, sorted(pool), n=1, cutoff=SUGGESTION_CUTOFF)
    return f"{WARNING}; did you mean {nearest[0]}?" if nearest else f"{WARNING}: whitted reads no attribute of this name here"


def _kind(prim: Usd.Prim) -> str:
    """``a Sphere prim``, ``a UsdPreviewSurface shader``: what the prim is, for a message."""
    shader_id = _shader_id(prim)
    if shader_id:
        return f"a {shader_id} shader"
    return f"a {prim.GetTypeName() or 'typeless'} prim"


def _known_names(prim: Usd.Prim) -> set[str]:
    """Attribute names the prim's schemas define (with applied APIs), and a shader's own inputs."""
    names = set(prim.GetPrimDefinition().GetPropertyNames())
    shader_id = _shader_id(prim)
    if shader_id:
        node = Sdr.Registry().GetShaderNodeByIdentifier(shader_id)
        if node:
            names.update(f"inputs:{n}" for n in node.GetShaderInputNames())
    if prim.IsA(UsdGeom.Xformable):
        names.add("xformOpOrder")
    return names


def _shader_id(prim: Usd.Prim) -> str:
    """The ``info:id`` of a shader prim, or "" for any other prim."""
    return str(UsdShade.Shader(prim).GetShaderId() or "") if prim.IsA(UsdShade.Shader) else ""


def _whitted_schema_names() -> dict[str, str]:
    """Each attribute of whitted's schemas -> where it belongs (in words)."""
    registry = Usd.SchemaRegistry()
    out: dict[str, str] = {}
    for schema, where in _WHITTED_SCHEMAS:
        definition = registry.FindAppliedAPIPrimDefinition(schema) or registry.FindConcretePrimDefinition(schema)
        for name in definition.GetPropertyNames() if definition else ():
            if name.startswith(NAMESPACE):
                out[name] = where
    return out
