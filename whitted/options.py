"""Render settings by the command line's names, for the Python API.

``whitted.render(scene, spp=4)`` and ``SceneBuilder.settings(spp=4)`` take the
names of the ``whitted`` command's options; this module maps them to the
fields of :class:`whitted.core.ir.Settings` and checks their types. Ranges
are checked where every scene is checked, by
:func:`whitted.core.ir.validate_settings`.
"""

from __future__ import annotations

import numbers

SETTING_FIELDS = {
    "width": "width",
    "height": "height",
    "spp": "samples_per_pixel",
    "depth": "max_depth",
    "seed": "seed",
    "shadow_rule": "shadow_rule",
    "background": "background",
    "ambient": "ambient",
    "texture_filter": "texture_filter",
    "min_weight": "min_weight",
    "ray_budget": "ray_budget",
    "adaptive_threshold": "adaptive_threshold",
}
"""Option name (as on the command line, ``--shadow-rule`` -> ``shadow_rule``) -> Settings field."""

_INTEGERS = ("width", "height", "spp", "depth", "seed", "ray_budget")
_REALS = ("min_weight", "adaptive_threshold")
_COLOURS = ("background", "ambient")


def settings_changes(**options) -> dict:
    """The :meth:`whitted.core.ir.SceneIR.with_settings` keywords for ``options``.

    ``None`` means "keep the scene's value" and is passed on as ``None``.
    Integers must be ``int`` (not ``bool`` or ``float``), colours three real
    numbers (linear RGB), the rest strings; anything else raises
    ``TypeError``. An unknown name raises ``TypeError`` as a bad keyword does.
    """
    changes: dict = {}
    for name, value in options.items():
        if name not in SETTING_FIELDS:
            raise TypeError(f"unknown render option {name!r}; the options are {', '.join(SETTING_FIELDS)}")
        if value is not None:
            value = _checked(name, value)
        changes[SETTING_FIELDS[name]] = value
    return changes


def _checked(name: str, value):
    if name in _INTEGERS:
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            raise TypeError(f"{name} must be an integer, got {value!r}")
        return int(value)
    if name in _REALS:
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise TypeError(f"{name} must be a number, got {value!r}")
        return float(value)
    if name in _COLOURS:
        try:
            rgb = tuple(value)
        except TypeError:
            raise TypeError(f"{name} must be three numbers (linear R, G, B), got {value!r}") from None
        if len(rgb) != 3 or any(isinstance(c, bool) or not isinstance(c, numbers.Real) for c in rgb):
            raise TypeError(f"{name} must be three numbers (linear R, G, B), got {value!r}")
        return tuple(float(c) for c in rgb)
    if not isinstance(value, str):
        raise TypeError(f"{name} must be a string, got {value!r}")
    return value
