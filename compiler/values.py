"""Reading attribute values with their types checked.

USD lets an author give an attribute a type the schema did not intend (a
``string radius``, a ``float`` colour); such a value is reported like any
other bad value, with the layer, prim, attribute and value, instead of
failing later in arithmetic.

Every read goes through :func:`attribute` (or :func:`get` and :func:`read`,
which call it), so the compiler knows what it read and can report what the
scene authored that nothing read (:mod:`whitted.compiler.unread`).
"""

from __future__ import annotations

import math
from numbers import Integral, Real

from pxr import Usd

from .diagnostics import Collector
from .stage import TIME

_MISSING = object()


def _is_number(value) -> bool:
    # USD hands doubles and floats to Python as float: answered before the slower abstract-class check.
    return type(value) is float or (isinstance(value, Real) and not isinstance(value, bool))


def check_value(value, kind: str):
    """``(ok, value)`` for a raw value of ``kind``: float, int, bool, token, or colorN / floatN."""
    if kind == "float":
        return (_is_number(value) and math.isfinite(value)), (float(value) if _is_number(value) else value)
    if kind == "int":
        if isinstance(value, Integral) and not isinstance(value, bool):
            return True, int(value)
        return False, value
    if kind == "bool":
        return isinstance(value, (bool, Integral)), bool(value) if isinstance(value, (bool, Integral)) else value
    if kind == "token":
        return isinstance(value, str), str(value)
    size = int(kind[-1])  # color3, float2, float4
    try:
        items = tuple(value)
    except TypeError:
        return False, value
    ok = len(items) == size and all(_is_number(v) and math.isfinite(v) for v in items)
    return ok, tuple(float(v) for v in items) if ok else value


_EXPECTED = {
    "float": "a finite number", "int": "a whole number", "bool": "true or false", "token": "a token",
    "color3": "three finite numbers", "float2": "two finite numbers", "float4": "four finite numbers",
}


def attribute(prim: Usd.Prim, name: str, collector: Collector) -> Usd.Attribute:
    """``prim.GetAttribute(name)``, recorded as read (invalid if neither authored nor in a schema)."""
    collector.reads.read(prim, name)
    return prim.GetAttribute(name)


def get(prim: Usd.Prim, name: str, collector: Collector, default=None):
    """The raw value of ``name`` at whitted's time (the schema's fallback if unauthored), unchecked; recorded as read."""
    found = attribute(prim, name, collector)
    value = found.Get(TIME) if found else None
    return default if value is None else value


def read(prim: Usd.Prim, name: str, kind: str, collector: Collector, default=_MISSING):
    """The value of ``name`` on ``prim`` (at whitted's time), or ``default`` if unauthored and unset.

    A value of the wrong type or not finite is reported to ``collector`` and
    gives ``None``.
    """
    value = get(prim, name, collector)
    if value is None:
        return None if default is _MISSING else default
    ok, checked = check_value(value, kind)
    if not ok:
        shown = value if isinstance(value, (str, Real)) else tuple(value) if hasattr(value, "__len__") else value
        collector.error_at(prim, f"must be {_EXPECTED[kind]}", name, shown)
        return None
    return checked
