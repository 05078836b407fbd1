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


def ineffective_variants(path: str | Path, set_names: tuple[str, ...]) -> list[tuple[str, str]]:
    """``(variant set, sentence)`` for each attribute that the variants of a set author differently but that
    composes to the same value whichever variant is selected: a stronger opinion (one authored on the prim
    itself, outside the variant set) overrides every variant's, so selecting a variant changes nothing there.
    """
    stage = open_stage(path)
    found: list[tuple[str, str]] = []
    for set_name in set_names:
        authored: dict[str, dict[str, object]] = {}  # attribute path -> variant -> value authored in that variant
        for prim in stage.Traverse():
            if not prim.GetVariantSets().HasVariantSet(set_name):
                continue
            for spec in prim.GetPrimStack():
                variant_set = spec.variantSets.get(set_name)
                if variant_set is None:
                    continue
                for variant_name, variant in variant_set.variants.items():
                    for attribute_path, value in _authored_attributes(variant.primSpec):
                        authored.setdefault(attribute_path, {}).setdefault(variant_name, value)
        if not authored:
            continue
        names = sorted({v for values in authored.values() for v in values})
        composed: dict[str, dict[str, object]] = {}
        for variant_name in names:
            selected = open_stage(path, {set_name: variant_name})
            for attribute_path in authored:
                attribute = selected.GetAttributeAtPath(Sdf.Path(attribute_path))
                composed.setdefault(attribute_path, {})[variant_name] = attribute.Get(TIME) if attribute else None
        for attribute_path, values in sorted(authored.items()):
            differing = len({repr(v) for v in values.values()}) > 1
            results = composed[attribute_path]
            if differing and len({repr(v) for v in results.values()}) == 1:
                found.append((set_name, (
                    f"its variants author {attribute_path} differently, but every variant composes to "
                    f"{_shown(next(iter(results.values())))}: a stronger opinion (authored on the prim outside the variant "
                    "set, in this layer or a stronger one) overrides them; author it inside the variants only"
                )))
    return found


def _authored_attributes(spec, prefix=None):
    """``(stage path, value)`` of every attribute with a default value authored under prim spec ``spec``."""
    for attribute in spec.attributes:
        if attribute.HasDefaultValue():
            yield str(attribute.path.StripAllVariantSelections()), attribute.default
    for child in spec.nameChildren:
        yield from _authored_attributes(child)


__all__ = ["composed_files", "ineffective_variants", "variant_names"]


def _shown(value) -> str:
    """A composed value as a message shows it: a vector as ``(x, y, z)``."""
    try:
        return "(" + ", ".join(f"{float(c):g}" for c in value) + ")"
    except TypeError:
        return repr(value)
