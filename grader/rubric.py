"""The rubric: from image metrics to full, partial or no image credit, and the ``encoding`` diagnosis.

A rubric is a table (``[rubric]`` of ``assignment.toml``, copied into the
golden manifest, or a TOML file given with ``--rubric``) whose keys override
:data:`DEFAULTS`; docs/grading.md gives the reason for every default number.
Bounds under ``full`` and ``partial`` are upper bounds for every metric but
``psnr`` (a lower bound); a metric left out of a level (or set to ``false``)
does not decide that level.
"""

from __future__ import annotations

import copy
import difflib
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from .image_metrics import Comparison

HIGHER_IS_BETTER = frozenset({"psnr"})
METRICS = ("ciede2000_mean", "ciede2000_p99", "smoothed_p99", "flip_mean", "psnr", "share_over", "mean_levels", "speckle_share", "lost_detail")

DEFAULTS: dict = {
    "pixel_threshold": 0.02,
    "partial_credit": 0.5,
    "image_weight": 0.5,
    "alpha_tolerance": 1 / 255,
    "encoding_ratio": 0.5,
    "full": {"ciede2000_mean": 2.5, "smoothed_p99": 7.0, "flip_mean": 0.1, "psnr": 24.0, "share_over": 0.4,
             "speckle_share": 0.0005, "lost_detail": 0.005},
    "partial": {"ciede2000_mean": 6.0, "flip_mean": 0.3, "psnr": 20.0},
}
"""The default rubric (docs/grading.md, "Image credit", says why each number)."""

LEVELS = ("full", "partial")


class RubricError(ValueError):
    """A rubric table with an unknown key or a value of the wrong kind."""


@dataclass(frozen=True)
class Rubric:
    """A validated rubric (see :data:`DEFAULTS` for the keys)."""

    pixel_threshold: float
    partial_credit: float
    image_weight: float
    alpha_tolerance: float
    encoding_ratio: float
    full: dict
    partial: dict

    def as_dict(self) -> dict:
        return {
            "pixel_threshold": self.pixel_threshold, "partial_credit": self.partial_credit,
            "image_weight": self.image_weight, "alpha_tolerance": self.alpha_tolerance,
            "encoding_ratio": self.encoding_ratio, "full": dict(self.full), "partial": dict(self.partial),
        }


def make_rubric(*overrides: dict | None, source: str = "rubric") -> Rubric:
    """:data:`DEFAULTS` overridden by each table of ``overrides`` in turn (later wins), validated."""
    merged = copy.deepcopy(DEFAULTS)
    for table in overrides:
        if not table:
            continue
        if not isinstance(table, dict):
            raise RubricError(f"{source}: must be a table, got {type(table).__name__}")
        for key, value in table.items():
            if key not in DEFAULTS:
                raise RubricError(f"{source}: unknown key {key!r}{_nearest(key, DEFAULTS)}")
            if key in LEVELS:
                if not isinstance(value, dict):
                    raise RubricError(f"{source}.{key}: must be a table of metric bounds")
                for metric, bound in value.items():
                    if metric not in METRICS:
                        raise RubricError(f"{source}.{key}: unknown metric {metric!r}{_nearest(metric, METRICS)}")
                    if bound is False:
                        merged[key].pop(metric, None)
                    else:
                        merged[key][metric] = _number(bound, f"{source}.{key}.{metric}", low=0.0)
            else:
                merged[key] = _number(value, f"{source}.{key}", low=0.0, high=1.0 if key != "alpha_tolerance" else None)
    return Rubric(**merged)


def load_rubric_file(path: str | Path) -> dict:
    """The rubric table of a TOML file: its ``[rubric]`` table, or the whole file when it has none."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError) as exc:
        raise RubricError(f"{path}: cannot read: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise RubricError(f"{path}: not TOML: {exc}") from None
    return data.get("rubric", data)


def _number(value, where: str, *, low: float, high: float | None = None) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or value != value:
        raise RubricError(f"{where}: must be a number, got {value!r}")
    if value < low or (high is not None and value > high):
        span = f"between {low} and {high}" if high is not None else f"at least {low}"
        raise RubricError(f"{where}: must be {span}, got {value}")
    return float(value)


def _nearest(name: str, choices) -> str:
    close = difflib.get_close_matches(name, list(choices), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


# --------------------------------------------------------------------------- judging one image


@dataclass
class ImageGrade:
    """The image's verdict: ``credit`` in [0, 1] at ``level`` (``full``, ``partial``, ``none``), the reasons in words.

    ``encoding_credit`` is the credit of the ``encoding`` concept (1, or 0 with a
    diagnosis; None when there was no image to judge it from); ``diagnoses`` are
    ``{"concept", "code", "message", "evidence"}``.
    """

    credit: float
    level: str
    reasons: list[str] = field(default_factory=list)
    encoding_credit: float | None = None
    diagnoses: list[dict] = field(default_factory=list)


def no_image(reason: str) -> ImageGrade:
    """No image credit, for ``reason``; the encoding is not judged (nothing to judge it from)."""
    return ImageGrade(0.0, "none", [reason], None, [])


def judge_image(comparison: Comparison, rubric: Rubric) -> ImageGrade:
    """Full, partial or no credit for ``comparison`` under ``rubric``, and the encoding diagnosis."""
    if comparison.size_mismatch:
        (gw, gh), (sw, sh) = comparison.size_mismatch
        return no_image(f"the image is {sw} x {sh} pixels; the golden is {gw} x {gh} (never cropped or resized)")
    metrics = comparison.metrics()
    metrics["psnr"] = comparison.psnr  # inf for identical images: compares as it should
    reasons = []
    level = "none"
    for name in LEVELS:
        failed = [_failure(metric, metrics[metric], bound) for metric, bound in getattr(rubric, name).items()]
        failed = [f for f in failed if f]
        if not failed:
            level = name
            break
        if name == "full":
            reasons.append("not full credit: " + "; ".join(failed))
    if comparison.nonfinite and level == "full":
        level = "partial"
    if comparison.nonfinite:
        reasons.append(f"{comparison.nonfinite} pixels are NaN or infinite (compared as black; at most partial credit)")
    if comparison.alpha_max_error > rubric.alpha_tolerance and level == "full":
        level = "partial"
        reasons.append(f"the alpha channel is not opaque (off by up to {comparison.alpha_max_error:.3g}; at most partial credit)")
    reasons.extend(comparison.notes)
    credit = {"full": 1.0, "partial": rubric.partial_credit, "none": 0.0}[level]
    diagnoses = _encoding_diagnoses(comparison, rubric) + _acne_diagnoses(comparison, rubric)
    return ImageGrade(credit, level, reasons, 0.0 if diagnoses else 1.0, diagnoses)


def _acne_diagnoses(comparison: Comparison, rubric: Rubric) -> list[dict]:
    """A ``surface-acne`` diagnosis when the image's dark speckles on smooth surfaces pass the full-credit bound."""
    bound = rubric.full.get("speckle_share")
    share = comparison.speckle_share
    if bound is None or share is None or share <= bound:
        return []
    x, y = comparison.speckle_pixel
    return [{
        "concept": "image",
        "code": "surface-acne",
        "message": f"Your image has dark speckles on surfaces that the golden image shows smooth ({share:.2%} of its pixels, "
        f"e.g. around pixel ({x}, {y})): surface acne. A shadow ray (or a reflected or refracted one) meets the very surface "
        "it starts from because of rounding; start new rays a small distance off the surface (along the normal, scaled to "
        "the scene) or skip the surface they leave.",
        "evidence": {"speckle_share": round(share, 6), "pixel": [x, y]},
    }]


def _failure(metric: str, value, bound: float) -> str | None:
    if value is None:
        return f"{metric} unavailable"
    if metric in HIGHER_IS_BETTER:
        return None if value >= bound else f"{metric} {value:.3g} under {bound:g}"
    return None if value <= bound else f"{metric} {value:.3g} over {bound:g}"


ENCODING_MESSAGES = {
    "srgb-twice": "the image looks sRGB-encoded twice: it matches the golden once the extra encoding is undone "
    "(encode linear values once, when writing the file)",
    "srgb-missing": "the image looks written without the sRGB encoding (linear values stored as codes): it matches the "
    "golden once encoded (apply the sRGB curve once when writing an 8-bit PNG; an EXR holds linear values)",
}


def _encoding_diagnoses(comparison: Comparison, rubric: Rubric) -> list[dict]:
    """An ``encoding`` diagnosis when another encoding explains the image far better than the one written."""
    scores = comparison.encoding_scores or {}
    best = comparison.encoding
    as_written = scores.get("as-written")
    if best == "as-written" or as_written is None:
        return []
    if as_written <= rubric.full.get("ciede2000_mean", DEFAULTS["full"]["ciede2000_mean"]):
        return []  # close enough as written: the image is right
    if scores[best] > rubric.encoding_ratio * as_written:
        return []  # no clear winner: a wrong image, not a wrong encoding
    if scores[best] > rubric.partial.get("ciede2000_mean", DEFAULTS["partial"]["ciede2000_mean"]):
        return []  # repaired, the image is still far from the golden: another error (a dark image, not an encoding)
    return [{
        "concept": "encoding",
        "code": "encoding",
        "message": ENCODING_MESSAGES[best],
        "evidence": {"explanation": best, "ciede2000_mean": {k: round(v, 4) for k, v in scores.items()}},
    }]
