"""A scene checked by USD's own validators (what ``usdchecker`` runs).

Every validator USD's plugins register (``UsdValidation``: composition,
schema types, shaders against their Sdr definitions, material bindings,
stage metadata, ...) runs over the stage; whitted's schemas and its
procedural shaders' definitions are registered first, by this package.
"""

from __future__ import annotations

from pathlib import Path

from pxr import Usd, UsdValidation

from .diagnostics import Diagnostic, layer_name, layer_of_attribute, layer_of_prim
from .shader_definitions import register_shader_definitions
from .stage import open_stage


def usd_validation_errors(stage_or_path: Usd.Stage | str | Path) -> list[Diagnostic]:
    """The errors USD's validators find in a stage (or the scene file at a path), one per site.

    Each diagnostic's message starts with the validator's name (and the error's,
    as ``usdShadeValidators:ShaderSdrCompliance.MissingShaderIdInRegistry``);
    ``prim`` and ``attribute`` name the offending prim and property, ``layer``
    the file of their strongest opinion. Warnings and notes of the validators
    are not returned. A path is opened as the compiler opens it (composition
    errors raise :class:`CompileError`).
    """
    stage = stage_or_path if isinstance(stage_or_path, Usd.Stage) else open_stage(stage_or_path)
    register_shader_definitions()
    validators = UsdValidation.ValidationRegistry().GetOrLoadAllValidators()
    errors = UsdValidation.ValidationContext(validators).Validate(stage)
    diagnostics = []
    for error in errors:
        if error.GetType() != UsdValidation.ValidationErrorType.Error:
            continue
        message = f"USD validation {error.GetIdentifier()}: {error.GetMessage()}"
        sites = [site for site in error.GetSites() if site.IsValid()]
        if not sites:
            diagnostics.append(Diagnostic(message, layer_name(stage.GetRootLayer())))
        for site in sites:
            diagnostics.append(_at_site(stage, site, message))
    # The validators run in parallel: sort, so that a report reads the same every time.
    return sorted(diagnostics, key=lambda d: (d.layer, d.prim, d.attribute, d.message))


def _at_site(stage: Usd.Stage, site, message: str) -> Diagnostic:
    if site.IsProperty():
        prop = site.GetProperty()
        prim = prop.GetPrim()
        layer = layer_of_attribute(prop) if isinstance(prop, Usd.Attribute) else layer_of_prim(prim)
        return Diagnostic(message, layer, str(prim.GetPath()), prop.GetName())
    if site.IsPrim() and not site.GetPrim().IsPseudoRoot():
        prim = site.GetPrim()
        return Diagnostic(message, layer_of_prim(prim), str(prim.GetPath()))
    layer = site.GetLayer()
    return Diagnostic(message, layer_name(layer) if layer else layer_name(stage.GetRootLayer()))


__all__ = ["usd_validation_errors"]
