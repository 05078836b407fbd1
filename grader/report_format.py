"""How the report shows numbers: one function for scores, one for shares, one colour scale.

Every score on the report's pages (and in the command's class table) goes
through :func:`score_text`: at most two decimals, cut rather than rounded, so
a score short of full credit never shows as full credit (89.996 shows
``89.99``, not ``90``). ``grades.csv``, ``feedback.json`` and ``results.json``
keep the numbers as graded (the CSV to four decimals).

The colour scale of the class matrix runs from white (full points) through
pale yellow (just short of full) to a dark red-brown (none), its lightness
falling all the way, so that it reads without telling hues apart; every cell
also prints its number.
"""

from __future__ import annotations

import math

SCALE = ((1.0, (255, 247, 188)), (0.85, (254, 227, 145)), (0.6, (254, 153, 41)), (0.3, (204, 76, 2)), (0.0, (102, 37, 6)))
"""(share of the points, sRGB colour) stops, from just short of full to none (ColorBrewer's YlOrBr, whose
lightness falls monotonically)."""
FULL_COLOUR = "#ffffff"
"""A cell at full points: white, lighter than any stop, so that any lost point tints its cell and the eye goes there."""


def _cut(value: float, decimals: int) -> float:
    scale = 10 ** decimals
    return math.floor(round(float(value) * scale, 6)) / scale


def score_text(value: float) -> str:
    """A score as the pages show it: cut (not rounded) to two decimals, trailing zeros dropped (``87.79``, ``8.5``, ``10``)."""
    if value is None or not math.isfinite(value):
        return "-"
    text = f"{_cut(value, 2):.2f}".rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text


def percent_text(share: float) -> str:
    """A share in [0, 1] as a whole percentage, cut like :func:`score_text` (0.996 is ``99%``, never ``100%``)."""
    if share is None or not math.isfinite(share):
        return "-"
    return f"{_cut(share * 100, 0):.0f}%"


def share_colour(share: float) -> tuple[str, str]:
    """``(background, text colour)`` of a cell holding ``share`` of its points (1 full, 0 none)."""
    share = min(max(float(share), 0.0), 1.0) if math.isfinite(share) else 0.0
    if share >= 1.0 - 1e-9:
        return FULL_COLOUR, "#1a1a1a"
    for (high, top), (low, bottom) in zip(SCALE, SCALE[1:]):
        if low <= share <= high:
            t = (share - low) / (high - low) if high > low else 0.0
            rgb = tuple(round(b + (a - b) * t) for a, b in zip(top, bottom))
            break
    # Text in white on the dark end: WCAG's relative luminance decides.
    luminance = sum(w * _linear(c / 255) for w, c in zip((0.2126, 0.7152, 0.0722), rgb))
    return "#{:02x}{:02x}{:02x}".format(*rgb), "#ffffff" if luminance < 0.18 else "#1a1a1a"


def _linear(c: float) -> float:
    return c / 12.92 if c <= 0.04045 else ((c + 0.055) / 1.055) ** 2.4
