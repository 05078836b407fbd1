"""Materials: UsdShade bindings to the IR's Whitted/Phong material table.

Three sources, in this order (see ``docs/scene-format.md``):

1. A ``Material`` with ``WhittedMaterialAPI``: the seed's coefficients, read as
   authored (fallbacks come from the schema itself).
2. A ``Material`` whose surface is a ``UsdPreviewSurface``: mapped to the
   nearest Whitted material (:func:`preview_surface_coefficients`).
3. No binding: the default material of the schema, coloured by the prim's
   ``primvars:displayColor`` when it has one.
"""

from __future__ import annotations

import math

import numpy as np
from pxr import Usd, UsdGeom, UsdShade

from whitted.core.ir import FRESNEL_MODES, Materials

from .diagnostics import Collector
from .stage import TIME
from .textures import TextureTable
from .values import attribute, check_value, read

MATERIAL_API = "WhittedMaterialAPI"
COEFFICIENTS = ("ka", "kd", "ks", "specularExponent", "kr", "kt", "ior")
_IR_NAMES = {"specularExponent": "specular_exponent"}


def schema_fallbacks() -> dict[str, object]:
    """The WhittedMaterialAPI fallbacks, read from the registered schema."""
    definition = Usd.SchemaRegistry().FindAppliedAPIPrimDefinition(MATERIAL_API)
    if definition is None:
        raise RuntimeError("the WhittedMaterialAPI schema is not registered; is the whitted plugin installed?")
    names = ("diffuseColor",) + COEFFICIENTS + ("fresnel",)
    return {name: definition.GetAttributeFallbackValue(f"whitted:{name}") for name in names}


def preview_surface_coefficients(inputs: dict[str, object]) -> dict[str, object]:
    """Map UsdPreviewSurface inputs to Whitted coefficients.

    Whitted's model has mirror reflection and ideal refraction but no glossy
    lobe, so: a smooth metal becomes a mirror (``kr = metallic * (1 -
    roughness)``), roughness becomes the Phong exponent of the highlight
    (``n = 2 / roughness**4 - 2``, the Blinn-Phong match of a Beckmann lobe),
    and ``1 - opacity`` becomes transmission with Schlick's Fresnel at the
    surface's ``ior``. metallic, roughness and opacity are clamped to [0, 1]
    (roughness to at least 0.02), as UsdPreviewSurface defines them.
    """
    metallic = min(max(float(inputs.get("metallic", 0.0)), 0.0), 1.0)
    roughness = min(max(float(inputs.get("roughness", 0.5)), 0.02), 1.0)
    opacity = min(max(float(inputs.get("opacity", 1.0)), 0.0), 1.0)
    kr = metallic * (1.0 - roughness)
    kt = (1.0 - opacity) * (1.0 - kr)
    return {
        "diffuseColor": tuple(float(c) for c in inputs.get("diffuseColor", (0.18, 0.18, 0.18))),
        "ka": 0.1,
        "kd": (1.0 - metallic) * opacity,
        "ks": 0.5 * (1.0 - roughness),
        "specularExponent": float(min(max(2.0 / roughness**4 - 2.0, 1.0), 10000.0)),
        "kr": kr,
        "kt": kt,
        "ior": float(inputs.get("ior", 1.5)),
        "fresnel": "schlick" if kt > 0 else "none",
    }


class MaterialTable:
    """Builds the IR material table, one row per distinct material used."""

    def __init__(self, collector: Collector):
        self._collector = collector
        self.textures = TextureTable(collector)
        self._fallbacks = schema_fallbacks()
        self._rows: list[dict[str, object]] = []
        self._names: list[str] = []
        self._index: dict[str, int] = {}

    def index_for(self, gprim: Usd.Prim) -> int:
        """The table row for the material bound to ``gprim`` (added on first use)."""
        material, _ = UsdShade.MaterialBindingAPI(gprim).ComputeBoundMaterial()
        if material:
            key = str(material.GetPath())
            if key not in self._index:
                self._add(key, self._read_material(material))
            return self._index[key]
        self._report_dangling_binding(gprim)
        self._collector.reads.read(gprim, "primvars:displayColor")  # read only when no material is bound
        color = _display_color(gprim)
        if color is None:
            key = "<default>"
            row = dict(self._fallbacks)
        else:
            key = "<default displayColor (%.4g, %.4g, %.4g)>" % color
            row = dict(self._fallbacks, diffuseColor=color)
        if key not in self._index:
            self._add(key, row)
        return self._index[key]

    def _report_dangling_binding(self, gprim: Usd.Prim) -> None:
        """A ``material:binding`` (on the gprim or an ancestor) that targets no Material is an error, not the default material."""
        prim = gprim
        while prim and prim.GetPath().pathElementCount > 0:
            relationship = UsdShade.MaterialBindingAPI(prim).GetDirectBindingRel()
            targets = relationship.GetTargets() if relationship else []
            if targets and not UsdShade.Material(prim.GetStage().GetPrimAtPath(targets[0])):
                self._collector.error_at(prim, "the binding targets no Material prim", "material:binding", str(targets[0]))
                return
            prim = prim.GetParent()

    def is_textured(self, row: int) -> bool:
        """Whether a texture feeds a coefficient of material ``row``."""
        return self.textures.is_textured(row)

    def _add(self, name: str, row: dict[str, object]) -> None:
        self._index[name] = len(self._rows)
        self._rows.append(row)
        self._names.append(name)

    def _read_material(self, material: UsdShade.Material) -> dict[str, object]:
        prim = material.GetPrim()
        self._collector.reads.read(prim, "outputs:surface")  # a bound material is compiled, whatever its kind
        if prim.HasAPI(MATERIAL_API):
            return self._read_whitted(prim)
        shader = material.ComputeSurfaceSource()[0]
        if shader and shader.GetShaderId() == "UsdPreviewSurface":
            return self._read_preview_surface(prim, shader)
        # Any whitted: attributes it has are reported as unread, with the schema they belong to.
        self._collector.warn_at(prim, f"material is neither {MATERIAL_API} nor UsdPreviewSurface; the default material is used")
        return dict(self._fallbacks)

    def _read_whitted(self, prim: Usd.Prim) -> dict[str, object]:
        row: dict[str, object] = {}
        index = len(self._rows)  # the row this material is about to take
        for slot, name in (("diffuse", "diffuseColor"), ("ks", "ks"), ("kr", "kr")):
            self.textures.connect(index, slot, prim, attribute(prim, f"whitted:{name}", self._collector))
        for name in ("diffuseColor",) + COEFFICIENTS + ("fresnel",):
            kind = "color3" if name == "diffuseColor" else "token" if name == "fresnel" else "float"
            value = read(prim, f"whitted:{name}", kind, self._collector, self._fallbacks[name])
            row[name] = self._fallbacks[name] if value is None else value
        self._validate(prim, row, {name: f"whitted:{name}" for name in row})
        return row

    def _read_preview_surface(self, material_prim: Usd.Prim, shader: UsdShade.Shader) -> dict[str, object]:
        inputs: dict[str, object] = {}
        diffuse = attribute(shader.GetPrim(), "inputs:diffuseColor", self._collector)
        if diffuse:
            self.textures.connect(len(self._rows), "diffuse", shader.GetPrim(), diffuse)
        for name in ("diffuseColor", "metallic", "roughness", "opacity", "ior"):
            value = read(shader.GetPrim(), f"inputs:{name}", "color3" if name == "diffuseColor" else "float", self._collector)
            if value is not None:
                inputs[name] = value
        row = preview_surface_coefficients(inputs)
        self._validate(shader.GetPrim(), row, {"diffuseColor": "inputs:diffuseColor", "ior": "inputs:ior", "kd": "inputs:metallic"})
        return row

    def _validate(self, prim: Usd.Prim, row: dict[str, object], checked: dict[str, str]) -> None:
        """Report every out-of-range value of one material.

        ``checked`` maps the row keys to check to the attribute that authored
        them, so a message names what the author wrote.
        """
        if "diffuseColor" in checked:
            color = row["diffuseColor"]
            if len(color) != 3 or not all(math.isfinite(c) and c >= 0 for c in color):
                self._collector.error_at(
                    prim, "diffuse colour must be three finite values >= 0", checked["diffuseColor"], tuple(color)
                )
        for name in COEFFICIENTS:
            if name not in checked:
                continue
            value = float(row[name])
            if not math.isfinite(value):
                self._collector.error_at(prim, "must be a finite number", checked[name], value)
            elif name == "ior" and value <= 0:
                self._collector.error_at(prim, "index of refraction must be > 0", checked[name], value)
            elif value < 0:
                self._collector.error_at(prim, "must be >= 0", checked[name], value)
        if "kr" in checked and "kt" in checked:
            kr, kt = float(row["kr"]), float(row["kt"])
            if kr + kt > 1 + 1e-6:
                self._collector.error_at(prim, f"kr + kt must be <= 1 (kr = {kr:g}, kt = {kt:g})", checked["kt"], kt)
        if "fresnel" in checked and str(row["fresnel"]) not in FRESNEL_MODES:
            self._collector.error_at(
                prim, f"unknown token (allowed: {', '.join(FRESNEL_MODES)})", checked["fresnel"], str(row["fresnel"])
            )

    def build(self) -> Materials:
        """The finished table (one default row if nothing was bound)."""
        if not self._rows:
            self._add("<default>", dict(self._fallbacks))

        def column(name: str) -> np.ndarray:
            return np.array([float(row[name]) for row in self._rows], dtype=np.float64)

        fresnel = [FRESNEL_MODES.index(str(r["fresnel"])) if str(r["fresnel"]) in FRESNEL_MODES else 0 for r in self._rows]
        return Materials(
            names=tuple(self._names),
            diffuse_color=np.array([[float(c) for c in row["diffuseColor"]] for row in self._rows], dtype=np.float64),
            fresnel=np.array(fresnel, dtype=np.int8),
            **{_IR_NAMES.get(name, name): column(name) for name in COEFFICIENTS},
        )


def _display_color(gprim: Usd.Prim) -> tuple[float, float, float] | None:
    """The first ``primvars:displayColor`` value, if authored and a valid colour (negatives clamp to 0)."""
    primvar = UsdGeom.PrimvarsAPI(gprim).GetPrimvar("displayColor")
    if not primvar or not primvar.HasAuthoredValue():
        return None
    value = primvar.Get(TIME)
    if value is None or len(value) == 0:
        return None
    ok, color = check_value(value[0], "color3")
    return tuple(max(c, 0.0) for c in color) if ok else None
