"""The column-declaration machinery: how an IR table dataclass declares its fields.

Every array field of a table is a :func:`column` (shape, dtype, meaning,
allowed values, what it indexes) and every other field a :func:`meta_value`
(kept in the file's JSON metadata). Validation, the file layout and the
column table of ``docs/ir.md`` read these declarations through
:func:`declarations` and :func:`columns_of`.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from .vocabulary import PRIM_PATHS


@dataclass(frozen=True)
class Column:
    """The declaration of one IR array: how it is stored, what it means, which values it may hold.

    ``shape`` gives each axis: an int is a fixed length; a str (``"M"``, ``"K"``)
    names a row count, and all columns of a table that share it have the same
    length (a *row group*, described in the table's ``ROWS``).
    """

    shape: tuple[int | str, ...]
    dtype: np.dtype
    doc: str
    enum: tuple[str, ...] | None = None  # the value is an index into this tuple of names
    refers_to: str | None = None  # a table name, "table.ROWS" (e.g. "csg.K") or PRIM_PATHS
    none: int | None = None  # the value that refers to nothing (e.g. -1), allowed besides the rows
    at_least: float | None = None  # every element >= this
    greater_than: float | None = None  # every element > this

    @property
    def rows(self) -> str | None:
        """The name of the row count of the first axis, or ``None`` for a fixed shape."""
        return self.shape[0] if self.shape and isinstance(self.shape[0], str) else None


@dataclass(frozen=True)
class MetaValue:
    """The declaration of a non-array field, kept in the IR file's JSON metadata at ``path``.

    With ``rows`` it is a tuple of strings, one per row of that row group;
    otherwise a string, one of ``enum`` when given.
    """

    path: tuple[str, ...]
    doc: str
    rows: str | None = None
    enum: tuple[str, ...] | None = None
    may_be_empty: bool = False  # a rows-valued field may also be () (names not recorded)


@dataclass(frozen=True)
class Rows:
    """A row group of a table: what one row is, and whether the group may have no rows."""

    doc: str
    may_be_empty: bool = False


def column(shape: tuple, dtype, doc: str, **checks) -> dataclasses.Field:
    """A dataclass field declared as an IR array (see :class:`Column` for ``checks``)."""
    return dataclasses.field(metadata={"ir": Column(tuple(shape), np.dtype(dtype), doc, **checks)})


def meta_value(path: tuple[str, ...], doc: str, **options) -> dataclasses.Field:
    """A dataclass field declared as a metadata value (see :class:`MetaValue`); ``default`` is passed on."""
    default = options.pop("default", dataclasses.MISSING)
    return dataclasses.field(default=default, metadata={"ir": MetaValue(tuple(path), doc, **options)})


def declarations(table_class) -> dict[str, Column | MetaValue]:
    """Every field of an IR table class (or instance) with its declaration, in field order."""
    return {f.name: f.metadata["ir"] for f in dataclasses.fields(table_class)}


def columns_of(table_class) -> dict[str, Column]:
    """The array columns of an IR table class (or instance), in field order: what ``save`` writes."""
    return {name: d for name, d in declarations(table_class).items() if isinstance(d, Column)}


def cast_table(table, float_dtype):
    """A copy of ``table`` with every floating-point column cast to ``float_dtype``, C-contiguous.

    Integer columns and metadata values are kept as they are; a column already
    of that dtype and contiguous is not copied. For the tracer, which renders
    in float64 or float32: ``cast_table(scene.spheres, np.float32).center``.
    """
    float_dtype = np.dtype(float_dtype)
    if float_dtype.kind != "f":
        raise ValueError(f"cast_table needs a floating-point dtype, got {float_dtype}")
    cast = {
        name: np.ascontiguousarray(getattr(table, name), dtype=float_dtype)
        for name, spec in columns_of(table).items()
        if spec.dtype.kind == "f"
    }
    return dataclasses.replace(table, **cast)


# --------------------------------------------------------------------------- text (messages and docs/ir.md)


def shape_text(shape: tuple) -> str:
    return "(" + ", ".join(map(str, shape)) + ("," if len(shape) == 1 else "") + ")"


def enum_text(names: tuple[str, ...], quoted: bool = False) -> str:
    return ", ".join(f"{code} `{name}`" if quoted else f"{code} {name}" for code, name in enumerate(names))


def target_text(refers_to: str, quoted: bool = False) -> str:
    """What an index column points at: for messages ``rows of materials``, for the doc ``row of `materials```."""
    table, _, symbol = refers_to.partition(".")
    if quoted:
        return "index into `prim_paths`" if refers_to == PRIM_PATHS else f"{symbol + ' ' if symbol else ''}row of `{table}`"
    return "prim paths" if refers_to == PRIM_PATHS else f"{symbol + ' ' if symbol else ''}rows of {table}"
