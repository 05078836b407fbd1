"""Text in the drawings: how wide a label is, and how any string is made safe to write into SVG.

Widths are DejaVu Sans's advance widths (the drawings' first font; version
2.37, read from its ``hmtx`` table, in thousandths of an em), regular and
bold, for printable ASCII and the few symbols the drawings use. A character
outside the table counts as :data:`UNKNOWN_EM` em, wider than any DejaVu Sans
glyph of the scripts a prim name is likely to use, so an estimate errs on the
wide side; :data:`WIDTH_MARGIN` covers hinting and the fall-back fonts
(Arial and Liberation Sans are narrower than DejaVu Sans). The vertical extent
of a line is DejaVu Sans's ascent and descent (``hhea``).
"""

from __future__ import annotations

import re
import unicodedata
from bisect import bisect_right
from itertools import accumulate
from dataclasses import dataclass

# Advance widths of " " (32) to "~" (126), in 1/1000 em.
_ASCII_REGULAR = (
    318, 401, 460, 838, 636, 950, 780, 275, 390, 390, 500, 838, 318, 361, 318, 337, 636, 636, 636, 636, 636, 636, 636,
    636, 636, 636, 337, 337, 838, 838, 838, 531, 1000, 684, 686, 698, 770, 632, 575, 775, 752, 295, 295, 656, 557, 863,
    748, 787, 603, 787, 695, 635, 611, 732, 684, 989, 685, 611, 685, 390, 337, 390, 838, 500, 500, 613, 635, 550, 635,
    615, 352, 635, 634, 278, 278, 579, 278, 974, 634, 612, 635, 635, 411, 521, 392, 634, 592, 818, 592, 592, 525, 636,
    337, 636, 838,
)
_ASCII_BOLD = (
    348, 456, 521, 838, 696, 1002, 872, 306, 457, 457, 523, 838, 380, 415, 380, 365, 696, 696, 696, 696, 696, 696, 696,
    696, 696, 696, 400, 400, 838, 838, 838, 580, 1000, 774, 762, 734, 830, 683, 683, 821, 837, 372, 372, 775, 637, 995,
    837, 850, 733, 850, 770, 720, 682, 812, 774, 1103, 771, 724, 725, 457, 365, 457, 838, 500, 500, 675, 716, 593, 716,
    678, 435, 716, 712, 343, 343, 665, 343, 1042, 712, 687, 716, 716, 493, 595, 478, 712, 652, 924, 645, 652, 582, 712,
    365, 712, 838,
)
_SYMBOLS_REGULAR = {"×": 838, "…": 1000, "✓": 838, "✗": 838, "·": 318, "→": 838, "—": 1000, "–": 500, "°": 500}
_SYMBOLS_BOLD = {"×": 838, "…": 1000, "✓": 838, "✗": 838, "·": 380, "→": 838, "—": 1000, "–": 500, "°": 500}
_WIDTHS = {
    False: {**{chr(32 + i): w / 1000 for i, w in enumerate(_ASCII_REGULAR)}, **{k: v / 1000 for k, v in _SYMBOLS_REGULAR.items()}},
    True: {**{chr(32 + i): w / 1000 for i, w in enumerate(_ASCII_BOLD)}, **{k: v / 1000 for k, v in _SYMBOLS_BOLD.items()}},
}
UNKNOWN_EM = 1.25
WIDTH_MARGIN = 1.06  # the estimate is this much wider than the sum of the advances
ASCENT_EM, DESCENT_EM = 0.93, 0.24  # DejaVu Sans's hhea ascender and descender, in em
ELLIPSIS = "…"


def text_width(text: str, size: float, bold: bool = False) -> float:
    """The width in SVG pixels of ``text`` set in DejaVu Sans at ``size`` pixels (an upper estimate)."""
    widths = _WIDTHS[bold]
    return WIDTH_MARGIN * size * sum(widths.get(ch, UNKNOWN_EM) for ch in text)


@dataclass(frozen=True)
class Box:
    """An axis-aligned box in SVG pixels: ``x0 <= x1`` left to right, ``y0 <= y1`` top to bottom."""

    x0: float
    y0: float
    x1: float
    y1: float

    def intersects(self, other: "Box") -> bool:
        return self.x0 < other.x1 and other.x0 < self.x1 and self.y0 < other.y1 and other.y0 < self.y1

    def inside(self, other: "Box") -> bool:
        return other.x0 <= self.x0 and self.x1 <= other.x1 and other.y0 <= self.y0 and self.y1 <= other.y1


def text_box(x: float, y: float, text: str, size: float, anchor: str = "start", bold: bool = False) -> Box:
    """The box a ``<text>`` at ``(x, y)`` (its baseline) with ``text-anchor`` ``anchor`` covers."""
    width = text_width(text, size, bold)
    left = {"start": x, "middle": x - width / 2, "end": x - width}[anchor]
    return Box(left, y - ASCENT_EM * size, left + width, y + DESCENT_EM * size)


def fit_text(text: str, width: float, size: float, bold: bool = False, keep: int = 0) -> str:
    """``text``, or its longest prefix followed by "…" that is at most ``width`` wide.

    The first ``keep`` characters are never cut (a label's fixed part); the
    result may then be wider than ``width``, which callers size for.
    """
    if text_width(text, size, bold) <= width:
        return text
    # A prefix's width grows with its length: the longest one that fits is found by bisection over the
    # running sum of the advances (text_width of text[:end] + "…" is WIDTH_MARGIN * size * that sum).
    widths = _WIDTHS[bold]
    advances = list(accumulate((widths.get(ch, UNKNOWN_EM) for ch in text), initial=0.0))
    room = width / (WIDTH_MARGIN * size) - widths[ELLIPSIS]
    end = bisect_right(advances, room, lo=keep, hi=len(text)) - 1
    return text[: max(end, keep)] + ELLIPSIS


def _escape(ch: str) -> str:
    code = ord(ch)
    return f"\\x{code:02x}" if code < 0x100 else f"\\u{code:04x}" if code < 0x10000 else f"\\U{code:08x}"


def _unprintable(ch: str) -> bool:
    # Controls (Cc) include tab and newline; surrogates (Cs) cannot be encoded; U+FFFE/U+FFFF are not characters.
    return unicodedata.category(ch) in ("Cc", "Cs") or (ord(ch) & 0xFFFE) == 0xFFFE


# What _unprintable finds, as one character class: controls (Cc: U+0000-U+001F, U+007F-U+009F), surrogates
# (Cs: U+D800-U+DFFF) and the non-characters U+xxFFFE and U+xxFFFF of every plane. A test checks it against
# _unprintable over all of Unicode. Most text has none, and one regular-expression search says so.
_UNPRINTABLE = re.compile(
    "[\x00-\x1f\x7f-\x9f\ud800-\udfff" + "".join(f"{chr(p * 0x10000 + 0xFFFE)}{chr(p * 0x10000 + 0xFFFF)}" for p in range(17)) + "]"
)


def printable(text: str) -> str:
    """``text`` with every control character, surrogate and non-character written as ``\\xNN``/``\\uNNNN``.

    For names read from a snapshot (prim paths, light paths, scene names),
    which are untrusted: the result is one line and is legal XML text.
    """
    text = str(text)
    return text if _UNPRINTABLE.search(text) is None else _UNPRINTABLE.sub(lambda m: _escape(m.group()), text)


def xml_safe(text: str) -> str:
    """``text`` with the characters XML 1.0 forbids escaped as :func:`printable` does; tab and newline kept.

    The last line of defence of every text and attribute the drawings write.
    """
    text = str(text)
    if _UNPRINTABLE.search(text) is None:
        return text
    return _UNPRINTABLE.sub(lambda m: m.group() if m.group() in "\t\n" else _escape(m.group()), text)
