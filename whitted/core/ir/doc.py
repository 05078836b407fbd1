"""The generated tables of the docs: the IR's columns (``docs/ir.md``) and the render settings (``docs/python-api.md``).

Each is made from its declaration (the table dataclasses, :data:`.settings.SETTINGS`)
and spliced between two marker comments of its page; ``python tools/ir_doc.py``
rewrites both, and a test fails while a page differs.
"""

from __future__ import annotations

from .columns import Column, MetaValue, declarations, enum_text, shape_text, target_text
from .settings import SETTINGS, Setting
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
    return _splice(text, COLUMNS_DOC_BEGIN, COLUMNS_DOC_END, columns_markdown())


SETTINGS_DOC_BEGIN = "<!-- settings: generated from whitted/core/ir/settings.py by `python tools/ir_doc.py`; do not edit by hand -->"
SETTINGS_DOC_END = "<!-- end of generated settings -->"


def settings_markdown() -> str:
    """A Markdown table of every render setting, from its declaration (for ``docs/python-api.md``)."""
    lines = [
        "| option | command line | `assignment.toml` | USD (`RenderSettings` prim) | IR (`meta.settings`) | values | default | meaning |",
        "|---|---|---|---|---|---|---|---|",
    ]
    for setting in SETTINGS:
        metavar = "R G B" if setting.kind == "colour" else setting.metavar
        usd = "`resolution` (USD's own)" if setting.usd == "resolution" else f"`{setting.usd}`" if setting.usd else "—"
        cells = (
            f"`{setting.name}`",
            f"`{setting.flag}{' ' + metavar if metavar else ''}`",
            "yes" if setting.toml else "—",
            usd,
            f"`{setting.field}`" if setting.field else "— (not kept in the scene)",
            setting.rule,
            _default_text(setting),
            setting.help,
        )
        lines.append("| " + " | ".join(cell.replace("|", "\\|") for cell in cells) + " |")
    return "\n".join(lines) + "\n"


def splice_settings_doc(text: str) -> str:
    """``text`` (the Markdown of ``docs/python-api.md``) with its generated settings block replaced by :func:`settings_markdown`."""
    return _splice(text, SETTINGS_DOC_BEGIN, SETTINGS_DOC_END, settings_markdown())


GENERATED_DOCS = {"docs/ir.md": splice_columns_doc, "docs/python-api.md": splice_settings_doc}
"""Each page with a generated block (relative to the repository) -> the function that regenerates it."""


def _splice(text: str, begin_marker: str, end_marker: str, body: str) -> str:
    begin, end = text.find(begin_marker), text.find(end_marker)
    if begin < 0 or end < begin:
        raise ValueError(f"the text lacks the markers {begin_marker!r} ... {end_marker!r}")
    return text[: begin + len(begin_marker)] + "\n" + body + text[end:]


def _default_text(setting: Setting) -> str:
    value = setting.default
    if setting.kind == "colour":
        text = "(" + ", ".join(f"{c:g}" for c in value) + ")"
    elif setting.kind == "real":
        text = f"{value:g}"
    else:
        text = str(value) if value != "" else '""'
    return f"`{text}`"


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
