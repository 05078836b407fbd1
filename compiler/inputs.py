"""What a scene is made of: the files its stage composes, and its variant sets.

A batch of renders (``whitted.batch``) must know which files a scene used,
to hash them and to render again only what changed; only the compiler may
open a USD stage, so these questions are answered here.
"""

from __future__ import annotations

from pathlib import Path

from pxr import Sdf, Usd

from .stage import TIME, open_stage


def composed_files(path: str | Path, variants: dict[str, str] | None = None) -> list[Path]:
    """Every file the scene at ``path`` (with ``variants`` selected) reads, resolved, sorted.

    The layers its composition used (sublayers, references, payloads, the
    variants' own arcs; not the session layer) and every asset an attribute
    names on a composed prim (image textures), as absolute paths. An asset
    that does not resolve is left out: compiling the scene reports it.
    """
    stage = open_stage(path, variants)
    files = {Path(layer.realPath).resolve() for layer in stage.GetUsedLayers() if not layer.anonymous and layer.realPath}
    for prim in Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies()):
        for attribute in prim.GetAttributes():
            if attribute.GetTypeName() not in (Sdf.ValueTypeNames.Asset, Sdf.ValueTypeNames.AssetArray):
                continue
            value = attribute.Get(TIME)
            assets = [] if value is None else [value] if isinstance(value, Sdf.AssetPath) else list(value)
            for asset in assets:
                resolved = getattr(asset, "resolvedPath", "")
                if resolved and Path(resolved).is_file():
                    files.add(Path(resolved).resolve())
    return sorted(files)


def variant_names(path: str | Path, set_name: str) -> list[str]:
    """The variants of variant set ``set_name`` on any prim of the scene at ``path``, in authored order.

    Raises ``ValueError`` when no prim has a variant set of that name.
    """
    stage = open_stage(path)
    names: list[str] = []
    found = False
    for prim in stage.Traverse():
        variant_sets = prim.GetVariantSets()
        if variant_sets.HasVariantSet(set_name):
            found = True
            names.extend(n for n in variant_sets.GetVariantSet(set_name).GetVariantNames() if n not in names)
    if not found:
        raise ValueError(f"no prim of {path} has a variant set named {set_name!r}")
    return names


__all__ = ["composed_files", "variant_names"]
