"""Render settings: a ``UsdRenderSettings`` prim with ``WhittedRenderSettingsAPI``.

USD's own attributes give the resolution, pixel aspect ratio, aspect-ratio
conform policy and camera; the ``whitted:`` attributes of the API schema give
the rest. Without a render settings prim every value is the schema's fallback
and the resolution is 640x480.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from pxr import Usd, UsdRender

from whitted.core.ir import SHADOW_RULES, Settings

from .diagnostics import Collector, Diagnostic
from .stage import TIME
from .values import attribute, read

SETTINGS_API = "WhittedRenderSettingsAPI"
DEFAULT_RESOLUTION = (640, 480)
MAX_PIXELS = 16384 * 16384  # as whitted.core.ir.validate_settings: checked here to name the prim
CONFORM_POLICIES = ("expandAperture", "cropAperture", "adjustApertureWidth", "adjustApertureHeight")
_WHITTED_ATTRIBUTES = {
    "max_depth": "whitted:maxDepth",
    "samples_per_pixel": "whitted:samplesPerPixel",
    "seed": "whitted:seed",
    "background": "whitted:backgroundColor",
    "ambient": "whitted:ambientLight",
    "shadow_rule": "whitted:shadowRule",
    "min_weight": "whitted:minWeight",
    "ray_budget": "whitted:rayBudget",
}


@dataclass(frozen=True)
class RenderSettingsPrim:
    """What the compiler needs from the render settings prim."""

    settings: Settings
    camera_path: str | None  # the ``camera`` relationship's target, if any
    conform_policy: str
    pixel_aspect: float


def find_settings_prim(stage: Usd.Stage, collector: Collector) -> Usd.Prim | None:
    """The stage's render settings: the one named in stage metadata, or the only one."""
    chosen = UsdRender.Settings.GetStageRenderSettings(stage)
    if chosen:
        return chosen.GetPrim()
    named = stage.GetMetadata("renderSettingsPrimPath")
    if named:
        collector.errors.append(Diagnostic(
            f"the stage metadata renderSettingsPrimPath = {named!r} names no RenderSettings prim",
            stage.GetRootLayer().realPath or stage.GetRootLayer().identifier,
        ))
        return None
    found = [prim for prim in stage.Traverse() if prim.IsA(UsdRender.Settings)]
    if len(found) > 1:
        collector.warn_at(
            found[0],
            f"{len(found)} RenderSettings prims and no renderSettingsPrimPath in the stage metadata; using this one",
        )
    return found[0] if found else None


def read_settings(stage: Usd.Stage, collector: Collector) -> RenderSettingsPrim:
    """Read and check the render settings of ``stage``."""
    definition = Usd.SchemaRegistry().FindAppliedAPIPrimDefinition(SETTINGS_API)
    values = {field: definition.GetAttributeFallbackValue(attr) for field, attr in _WHITTED_ATTRIBUTES.items()}
    prim = find_settings_prim(stage, collector)
    resolution = DEFAULT_RESOLUTION
    camera_path = None
    policy = "expandAperture"
    pixel_aspect = 1.0
    if prim is not None:
        kinds = {
            "max_depth": "int", "samples_per_pixel": "int", "seed": "int", "background": "color3", "ambient": "color3",
            "shadow_rule": "token", "min_weight": "float", "ray_budget": "int",
        }
        typed_ok = True
        for field, attr_name in _WHITTED_ATTRIBUTES.items():
            value = read(prim, attr_name, kinds[field], collector, values[field])
            if value is None:
                typed_ok = False
            else:
                values[field] = value
        if typed_ok:
            _check_whitted_values(prim, values, collector)
        settings = UsdRender.Settings(prim)
        resolution_attr = attribute(prim, "resolution", collector)
        if resolution_attr.HasAuthoredValue():
            resolution = tuple(int(v) for v in resolution_attr.Get(TIME))
            if resolution[0] <= 0 or resolution[1] <= 0:
                collector.error_at(prim, "resolution must be two integers > 0", "resolution", resolution)
                resolution = DEFAULT_RESOLUTION
            elif resolution[0] * resolution[1] > MAX_PIXELS:
                collector.error_at(prim, "resolution must be at most 16384x16384 pixels in all", "resolution", resolution)
                resolution = DEFAULT_RESOLUTION
        policy = str(attribute(prim, "aspectRatioConformPolicy", collector).Get(TIME))
        if policy not in CONFORM_POLICIES:
            collector.warn_at(
                prim, f"aspect-ratio policy {policy!r} is not supported; using expandAperture", "aspectRatioConformPolicy"
            )
            policy = "expandAperture"
        pixel_aspect = read(prim, "pixelAspectRatio", "float", collector, 1.0)
        if pixel_aspect is None or pixel_aspect <= 0:
            collector.error_at(prim, "must be a finite number > 0", "pixelAspectRatio", pixel_aspect)
            pixel_aspect = 1.0
        targets = settings.GetCameraRel().GetForwardedTargets()
        if targets:
            camera_path = str(targets[0])
    settings = Settings(
        width=resolution[0],
        height=resolution[1],
        max_depth=int(values["max_depth"]),
        samples_per_pixel=int(values["samples_per_pixel"]),
        seed=int(values["seed"]),
        background=tuple(float(c) for c in values["background"]),
        ambient=tuple(float(c) for c in values["ambient"]),
        shadow_rule=str(values["shadow_rule"]) if str(values["shadow_rule"]) in SHADOW_RULES else "opaque",
        min_weight=float(values["min_weight"]) if 0 <= float(values["min_weight"]) < 1 else Settings.min_weight,
        ray_budget=int(values["ray_budget"]) if int(values["ray_budget"]) >= 0 else Settings.ray_budget,
    )
    return RenderSettingsPrim(settings, camera_path, policy, pixel_aspect)


def _check_whitted_values(prim: Usd.Prim, values: dict, collector: Collector) -> None:
    ranges = {"max_depth": (1, 64), "samples_per_pixel": (1, 4096), "seed": (0, 2**63 - 1)}
    for field, (low, high) in ranges.items():
        if not low <= int(values[field]) <= high:
            collector.error_at(
                prim, f"must be an integer from {low} to {high}", _WHITTED_ATTRIBUTES[field], values[field]
            )
    for field in ("background", "ambient"):
        color = tuple(values[field])
        if not all(math.isfinite(c) and c >= 0 for c in color):
            collector.error_at(prim, "colour must be three finite values >= 0", _WHITTED_ATTRIBUTES[field], color)
    if not 0 <= float(values["min_weight"]) < 1:
        collector.error_at(prim, "must be a number from 0 to below 1", _WHITTED_ATTRIBUTES["min_weight"], values["min_weight"])
    if int(values["ray_budget"]) < 0:
        collector.error_at(prim, "must be a whole number >= 0 (0 = no limit)", _WHITTED_ATTRIBUTES["ray_budget"], values["ray_budget"])
    if str(values["shadow_rule"]) not in SHADOW_RULES:
        collector.error_at(
            prim,
            f"unknown token (allowed: {', '.join(SHADOW_RULES)})",
            _WHITTED_ATTRIBUTES["shadow_rule"],
            str(values["shadow_rule"]),
        )
