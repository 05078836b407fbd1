"""Render settings by the command line's names, for the Python API.

``whitted.render(scene, spp=4)`` and ``SceneBuilder.settings(spp=4)`` take the
names of the ``whitted`` command's options; this module maps them to the
fields of :class:`whitted.core.ir.Settings` and checks their types, both from
the declaration of every setting (:data:`whitted.core.ir.SETTINGS`). Ranges
are checked where every scene is checked, by
:func:`whitted.core.ir.validate_settings`.
"""

from __future__ import annotations

import numbers

from whitted.core.ir.settings import SCENE_SETTINGS, Setting

SETTING_FIELDS = {s.name: s.field for s in SCENE_SETTINGS}
"""Option name (as on the command line, ``--shadow-rule`` -> ``shadow_rule``) -> Settings field."""

_BY_NAME = {s.name: s for s in SCENE_SETTINGS}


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
            value = _checked(_BY_NAME[name], value)
        changes[SETTING_FIELDS[name]] = value
    return changes


def _checked(setting: Setting, value):
    name = setting.name
    if setting.kind == "int":
        if isinstance(value, bool) or not isinstance(value, numbers.Integral):
            raise TypeError(f"{name} must be an integer, got {value!r}")
        return int(value)
    if setting.kind == "real":
        if isinstance(value, bool) or not isinstance(value, numbers.Real):
            raise TypeError(f"{name} must be a number, got {value!r}")
        return float(value)
    if setting.kind == "colour":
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
