"""The generated column table of ``docs/ir.md``, from the table declarations."""

from __future__ import annotations

from .columns import Column, MetaValue, declarations, enum_text, shape_text, target_text
from .tables import TABLES

COLUMNS_DOC_BEGIN = "<!-- columns: generated from whitted/core/ir/ by `python tools/ir_doc.py`; do not edit by hand -->"
COLUMNS_DOC_END = "<!-- end of generated columns -->"


def columns_markdown() -> str:
    """The row groups and a Markdown table of every IR column, from the declarations (for ``docs/ir.md``)."""
    lines = ["Row counts (the letters in the shapes):", ""]
    for name, table_class in TABLES.items():
        groups = "; ".join(f"{symbol}, {rows.doc}" for symbol, rows in table_class.ROWS.items())
        lines.append(f"* `{name}`: {groups or 'fixed shapes'}")
    lines += ["", "| key | shape | dtype | meaning |", "|---|---|---|---|"]
    for name, table_class in TABLES.items():
        for field_name, spec in declarations(table_class).items():
            if isinstance(spec, Column):
                shape, dtype = shape_text(spec.shape), spec.dtype.str[1:]
            else:
                shape, dtype = (f"({spec.rows},)" if spec.rows else "()"), "str"
            cells = (f"`{name}.{field_name}`", shape, dtype, _meaning_text(spec))
            lines.append("| " + " | ".join(cell.replace("|", "\\|") for cell in cells) + " |")
    return "\n".join(lines) + "\n"


def splice_columns_doc(text: str) -> str:
    """``text`` (the Markdown of ``docs/ir.md``) with its generated column block replaced by :func:`columns_markdown`."""
    begin, end = text.find(COLUMNS_DOC_BEGIN), text.find(COLUMNS_DOC_END)
    if begin < 0 or end < begin:
        raise ValueError(f"the text lacks the markers {COLUMNS_DOC_BEGIN!r} ... {COLUMNS_DOC_END!r}")
    head = text[: begin + len(COLUMNS_DOC_BEGIN)]
    return head + "\n" + columns_markdown() + text[end:]


def _meaning_text(spec: Column | MetaValue) -> str:
    parts = [spec.doc]
    if spec.enum is not None:
        if isinstance(spec, Column):
            parts.append(f"code: {enum_text(spec.enum, quoted=True)}")
        else:
            parts.append("one of " + ", ".join(f"`{name}`" for name in spec.enum))
    if isinstance(spec, Column):
        if spec.at_least is not None:
            parts.append(f"≥ {spec.at_least:g}")
        if spec.greater_than is not None:
            parts.append(f"> {spec.greater_than:g}")
        if spec.refers_to is not None:
            parts.append(target_text(spec.refers_to, quoted=True) + (f", or {spec.none} for none" if spec.none is not None else ""))
    else:
        stored = f"stored in `meta` at `{'.'.join(spec.path)}`"
        parts.append(stored + (", may be empty" if spec.may_be_empty else ""))
    return "; ".join(parts)
