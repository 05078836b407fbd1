"""Render settings: a ``UsdRenderSettings`` prim with ``WhittedRenderSettingsAPI``.

USD's own attributes give the resolution, pixel aspect ratio, aspect-ratio
conform policy and camera; the ``whitted:`` attributes of the API schema give
the rest. Which attribute carries which setting, and the values each may
hold, is the settings' declaration (:data:`whitted.core.ir.SETTINGS`); the
schema's fallbacks are the declared defaults (a test checks it). Without a
render settings prim every value is the schema's fallback and the resolution
is 640x480.
"""

from __future__ import annotations

from dataclasses import dataclass

from pxr import Usd, UsdRender

from whitted.core.ir.settings import BY_NAME, SCENE_SETTINGS, Settings

from .diagnostics import Collector, Diagnostic
from .stage import TIME
from .values import attribute, check_value, read

SETTINGS_API = "WhittedRenderSettingsAPI"
WIDTH, HEIGHT = BY_NAME["width"], BY_NAME["height"]  # USD's resolution
DEFAULT_RESOLUTION = (WIDTH.default, HEIGHT.default)
CONFORM_POLICIES = ("expandAperture", "cropAperture", "adjustApertureWidth", "adjustApertureHeight")
WHITTED_SETTINGS = tuple(s for s in SCENE_SETTINGS if s.usd is not None and s.usd.startswith("whitted:"))
"""The declared settings with an attribute of WhittedRenderSettingsAPI (``whitted:maxDepth``, ...)."""
USD_KINDS = {"int": "int", "real": "float", "colour": "color3", "choice": "token"}
"""How :func:`whitted.compiler.values.read` reads a setting of each kind."""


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
    """Read and check the render settings of ``stage``: each declared ``whitted:`` attribute, and USD's own."""
    definition = Usd.SchemaRegistry().FindAppliedAPIPrimDefinition(SETTINGS_API)
    values = {
        s.field: check_value(definition.GetAttributeFallbackValue(s.usd), USD_KINDS[s.kind])[1] for s in WHITTED_SETTINGS
    }
    prim = find_settings_prim(stage, collector)
    resolution = DEFAULT_RESOLUTION
    camera_path = None
    policy = "expandAperture"
    pixel_aspect = 1.0
    if prim is not None:
        for setting in WHITTED_SETTINGS:
            value = read(prim, setting.usd, USD_KINDS[setting.kind], collector, values[setting.field])
            if value is None:
                continue  # of the wrong type: reported by read
            if setting.accepts(value):
                values[setting.field] = value
            elif setting.kind == "choice":
                collector.error_at(prim, f"unknown token (allowed: {', '.join(setting.choices)})", setting.usd, value)
            else:
                collector.error_at(prim, f"must be {setting.rule}", setting.usd, value)
        settings = UsdRender.Settings(prim)
        resolution_attr = attribute(prim, "resolution", collector)
        if resolution_attr.HasAuthoredValue():
            resolution = tuple(int(v) for v in resolution_attr.Get(TIME))
            if resolution[0] <= 0 or resolution[1] <= 0:
                collector.error_at(prim, "resolution must be two integers > 0", "resolution", resolution)
                resolution = DEFAULT_RESOLUTION
            elif not (WIDTH.accepts(resolution[0]) and HEIGHT.accepts(resolution[1])):
                collector.error_at(prim, f"resolution must be at most {WIDTH.maximum}x{HEIGHT.maximum}", "resolution", resolution)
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
    settings = Settings(width=resolution[0], height=resolution[1], **values)
    return RenderSettingsPrim(settings, camera_path, policy, pixel_aspect)
