"""Image metrics of a submitted image against the golden one, NumPy first, with explicit types and ranges.

Every metric takes two ``(H, W, 3)`` float64 arrays of **sRGB-encoded values
in [0, 1]** (what a PNG holds, divided by its largest code) of the same shape;
:func:`normalise` turns a decoded file into that form:

* ``uint8`` codes are divided by 255, ``uint16`` codes by 65535 (never
  OpenImageIO's implicit conversion); a PNG is sRGB-encoded, whether or not
  it carries colour-space information (an untagged PNG is taken as sRGB);
* ``float32`` (an EXR) is linear light: it is encoded with the sRGB curve of
  :mod:`whitted.core.colours` after clipping to [0, 1];
* a grey image (one channel, or grey + alpha) is compared as R = G = B;
* alpha is split off and reported on its own (:attr:`Normalised.alpha`),
  never fed into a metric;
* NaN and infinite values are counted per pixel (:attr:`Normalised.nonfinite`)
  and set to 0 for the metrics, so each shows as a failing pixel; the rubric
  treats any of them as a finding.

A size mismatch is a finding (:func:`compare` returns no metrics), never a crop
or a resize.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from whitted.core.colours import srgb_decode, srgb_encode


@dataclass(frozen=True)
class Normalised:
    """An image ready for the metrics.

    ``srgb``: ``(H, W, 3)`` float64 sRGB-encoded in [0, 1]; ``alpha``: ``(H, W)``
    float64 in [0, 1] or ``None``; ``nonfinite``: how many pixels had a NaN or
    infinite channel; ``notes``: what was done to read it (grey, alpha, ...).
    """

    srgb: np.ndarray
    alpha: np.ndarray | None
    nonfinite: int
    notes: tuple[str, ...]

    @property
    def shape(self) -> tuple[int, int]:
        return self.srgb.shape[:2]


def normalise(pixels: np.ndarray, channel_names: tuple[str, ...] = (), *, linear: bool) -> Normalised:
    """``pixels`` ``(H, W, C)`` (C = 1 to 4; uint8, uint16 or float) as :class:`Normalised`.

    ``linear`` says the values are linear light (an EXR); otherwise they are
    sRGB-encoded (a PNG). ``channel_names`` (``R, G, B, A``, ``Y, A``...) only
    decide which channel is alpha: the last of 2 or 4 channels unless named.
    """
    pixels = np.asarray(pixels)
    if pixels.ndim != 3 or not 1 <= pixels.shape[2] <= 4:
        raise ValueError(f"pixels must be (height, width, 1 to 4), got {pixels.shape}")
    if pixels.dtype == np.uint8:
        values = pixels.astype(np.float64) / 255.0
    elif pixels.dtype == np.uint16:
        values = pixels.astype(np.float64) / 65535.0
    elif np.issubdtype(pixels.dtype, np.floating):
        values = pixels.astype(np.float64)
    else:
        raise ValueError(f"pixel type {pixels.dtype} is not uint8, uint16 or float")
    channels = values.shape[2]
    notes = []
    alpha = None
    has_alpha = channels in (2, 4) or (channel_names and channel_names[-1].upper() == "A")
    if has_alpha:
        alpha = values[:, :, -1]
        values = values[:, :, :-1]
        notes.append("alpha compared separately (it is not part of the colour metrics)")
    if values.shape[2] == 1:
        values = np.repeat(values, 3, axis=2)
        notes.append("a grey image: compared as R = G = B")
    elif values.shape[2] != 3:
        raise ValueError(f"{channels} channels: expected grey, grey + alpha, RGB or RGBA")
    bad = ~np.isfinite(values).all(axis=2)
    if alpha is not None:
        bad |= ~np.isfinite(alpha)
        alpha = np.clip(np.nan_to_num(alpha, nan=0.0, posinf=1.0, neginf=0.0), 0.0, 1.0)
    nonfinite = int(bad.sum())
    values = np.where(bad[:, :, None], 0.0, values)
    srgb = srgb_encode(values) if linear else np.clip(values, 0.0, 1.0)
    return Normalised(srgb, alpha, nonfinite, tuple(notes))


# --------------------------------------------------------------------------- metrics


def srgb_to_lab(srgb: np.ndarray) -> np.ndarray:
    """sRGB-encoded ``(..., 3)`` in [0, 1] -> CIE Lab ``(..., 3)``, L on the 0-100 scale, D65, float64.

    colour-science decodes the sRGB curve (``apply_cctf_decoding=True``: its
    default treats encoded values as linear) and converts under the sRGB
    white point.
    """
    with warnings.catch_warnings():
        # colour-science warns on import that SciPy is absent; nothing used here needs it.
        warnings.simplefilter("ignore")
        import colour

        space = colour.RGB_COLOURSPACES["sRGB"]
        xyz = colour.RGB_to_XYZ(np.asarray(srgb, np.float64), space, apply_cctf_decoding=True)
        return np.asarray(colour.XYZ_to_Lab(xyz, space.whitepoint), dtype=np.float64)


def delta_e2000(lab_a: np.ndarray, lab_b: np.ndarray) -> np.ndarray:
    """Per-pixel CIEDE2000 of two Lab images (0-100 scale): ``(H, W)``.

    Only the pixels whose Lab values differ are handed to colour-science: the
    difference of two equal colours is exactly 0, and a submission is mostly
    equal to its golden where it is right (the background, a matte wall).
    """
    lab_a, lab_b = np.asarray(lab_a, np.float64), np.asarray(lab_b, np.float64)
    if lab_a.shape != lab_b.shape:
        raise ValueError(f"Lab arrays must have one shape, got {lab_a.shape} and {lab_b.shape}")
    differ = np.any(lab_a != lab_b, axis=-1)
    count = int(np.count_nonzero(differ))
    if count == 0:
        return np.zeros(differ.shape)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        import colour

        if count == differ.size:  # an 8-bit image against a float golden differs everywhere: no gathering
            return np.asarray(colour.delta_E(lab_a, lab_b, method="CIE 2000"), dtype=np.float64)
        out = np.zeros(differ.shape)
        out[differ] = colour.delta_E(lab_a[differ], lab_b[differ], method="CIE 2000")
        return out


def ciede2000(reference: np.ndarray, test: np.ndarray) -> np.ndarray:
    """Per-pixel CIEDE2000 ``(H, W)`` of two sRGB-encoded images in [0, 1] (:func:`srgb_to_lab` of each).

    A difference of about 1 is just noticeable.
    """
    _same_shape(reference, test)
    return delta_e2000(srgb_to_lab(reference), srgb_to_lab(test))


def flip(reference: np.ndarray, test: np.ndarray) -> tuple[float, np.ndarray]:
    """LDR FLIP of two sRGB-encoded images in [0, 1]: ``(mean, per-pixel map (H, W))``, both in [0, 1].

    NVIDIA's ``flip-evaluator`` on float32 RGB (never RGBA, never uint8:
    both give wrong numbers silently) with its default viewing conditions
    (67 pixels per degree).
    """
    import flip_evaluator

    _same_shape(reference, test)
    ref, tst = (np.ascontiguousarray(np.clip(x, 0.0, 1.0), dtype=np.float32) for x in (reference, test))
    error_map, mean, _ = flip_evaluator.evaluate(ref, tst, "LDR", inputsRGB=True, applyMagma=False)
    return float(mean), np.asarray(error_map, dtype=np.float64).reshape(reference.shape[:2])


SMOOTHING_RADIUS = 3
"""Half-width in pixels of the box filter of :func:`smoothed_ciede2000` (7 x 7 pixels)."""


def box_filter(image: np.ndarray, radius: int) -> np.ndarray:
    """Mean over the ``(2 radius + 1)^2`` square around each pixel, edges repeated: ``(H, W, C)`` float64."""
    size = 2 * radius + 1
    padded = np.pad(np.asarray(image, np.float64), ((radius, radius), (radius, radius), (0, 0)), mode="edge")
    sums = np.pad(padded.cumsum(axis=0).cumsum(axis=1), ((1, 0), (1, 0), (0, 0)))
    window = sums[size:, size:] - sums[:-size, size:] - sums[size:, :-size] + sums[:-size, :-size]
    return window / (size * size)


def smoothed_ciede2000(reference: np.ndarray, test: np.ndarray, radius: int = SMOOTHING_RADIUS) -> np.ndarray:
    """Per-pixel CIEDE2000 ``(H, W)`` after a box filter of both images in linear light.

    Anti-aliasing (another spp, another jitter seed) changes pixels along
    edges, a pixel or two wide, and averaging in linear light (as a camera's
    pixels do) all but removes it; a missing shadow or highlight is a region
    and stays. The grader's calibration (docs/grading.md) rests on this.
    """
    _same_shape(reference, test)
    return ciede2000(smoothed(reference, radius), smoothed(test, radius))


def smoothed(srgb: np.ndarray, radius: int = SMOOTHING_RADIUS) -> np.ndarray:
    """An sRGB-encoded image box-filtered in linear light and encoded again (see :func:`smoothed_ciede2000`)."""
    return srgb_encode(box_filter(srgb_decode(np.asarray(srgb, np.float64)), radius))


def _high_pass(lightness: np.ndarray) -> np.ndarray:
    """``L - mean of its 3 x 3 neighbourhood``: what a pixel adds to its neighbours (0 on any linear gradient)."""
    return lightness - box_filter(lightness[..., None], 1)[..., 0]


def _max_filter(values: np.ndarray, radius: int) -> np.ndarray:
    """The largest value within ``radius`` pixels (a square), edges repeated; separable, ``(H, W)``."""
    out = np.asarray(values, np.float64)
    for axis in (0, 1):
        padded = np.pad(out, [(radius, radius) if a == axis else (0, 0) for a in (0, 1)], mode="edge")
        out = np.max([np.take(padded, range(k, k + out.shape[axis]), axis=axis) for k in range(2 * radius + 1)], axis=0)
    return out


SPECKLE_DARKER = 4.0
"""L* (0-100) by which a pixel must be darker than its neighbours, beyond what the golden's are, to be a speckle."""
SMOOTH_HIGH_PASS = 3.0
"""L*: the golden is smooth around a pixel when no pixel within 2 of it differs from its own neighbours by more."""
SPECKLE_MATCHING_NEIGHBOURS = 3
"""A speckle is acne when at least this many pixels of its 3 x 3 neighbourhood match the golden (within 1 L*):
acne darkens some pixels of a surface that is otherwise right, where a wrong refraction scrambles a whole region."""
SPECKLE_SHARE_OF_DARKER = 0.2
"""Speckles are acne only when they are at least this share of the pixels darker than the golden on smooth
surfaces: a missing or reversed light darkens whole regions, whose edges alone look like speckles."""
DETAIL_CONTRAST = 6.0
"""L*: the local contrast (standard deviation over 3 x 3 pixels) above which the golden shows detail."""


def structure(reference_lightness: np.ndarray, test_lightness: np.ndarray) -> dict:
    """What the test image's structure adds to or takes from the golden's, from L* ``(H, W)`` (0-100) of each.

    Returns ``speckle_share``: the share of pixels that are dark speckles (darker than their neighbours by
    :data:`SPECKLE_DARKER` L* more than the golden's pixel is, and darker than the golden) where the golden is
    smooth (no high-pass value over :data:`SMOOTH_HIGH_PASS` within 2 pixels), among neighbours that match the
    golden (:data:`SPECKLE_MATCHING_NEIGHBOURS`), counted only when they are at
    least :data:`SPECKLE_SHARE_OF_DARKER` of the darker pixels there: the pattern of surface acne, which
    anti-aliasing, another precision, another sampling or another self-intersection strategy never shows (a
    texture's edges are not smooth, so another texture filter does not count either); ``speckle_pixel``: the
    (x, y) of the median speckle, or None; ``lost_detail``: the share of pixels where the golden shows detail
    (local contrast over :data:`DETAIL_CONTRAST` L*) and the test image less than a quarter of it: a missing
    texture, a missing shadow's edge.
    """
    reference_lightness, test_lightness = np.asarray(reference_lightness, np.float64), np.asarray(test_lightness, np.float64)
    golden_pass, test_pass = _high_pass(reference_lightness), _high_pass(test_lightness)
    smooth = _max_filter(np.abs(golden_pass), 2) < SMOOTH_HIGH_PASS
    darker = smooth & (test_lightness - reference_lightness < -SPECKLE_DARKER / 2)
    matching = box_filter((np.abs(test_lightness - reference_lightness) < 1.0).astype(np.float64)[..., None], 1)[..., 0] * 9
    speckles = darker & (test_pass - golden_pass < -SPECKLE_DARKER) & (matching >= SPECKLE_MATCHING_NEIGHBOURS - 0.5)
    count = int(speckles.sum())
    acne = count > 0 and count >= SPECKLE_SHARE_OF_DARKER * int(darker.sum())
    rows, cols = np.nonzero(speckles)
    middle = len(rows) // 2
    contrast = [np.sqrt(np.maximum(box_filter((x * x)[..., None], 1)[..., 0] - box_filter(x[..., None], 1)[..., 0] ** 2, 0))
                for x in (reference_lightness, test_lightness)]
    lost = (contrast[0] > DETAIL_CONTRAST) & (contrast[1] < 0.25 * contrast[0])
    return {
        "speckle_share": count / speckles.size if acne else 0.0,
        "speckle_pixel": (int(cols[middle]), int(rows[middle])) if acne else None,
        "lost_detail": float(lost.mean()),
    }


def psnr(reference: np.ndarray, test: np.ndarray) -> float:
    """Peak signal-to-noise ratio in dB of sRGB-encoded values in [0, 1] (peak 1); ``inf`` for identical images."""
    _same_shape(reference, test)
    mse = float(np.mean((np.asarray(reference, np.float64) - np.asarray(test, np.float64)) ** 2))
    return float("inf") if mse == 0 else float(10.0 * np.log10(1.0 / mse))


def share_over(reference: np.ndarray, test: np.ndarray, threshold: float) -> float:
    """The share of pixels (0 to 1) with any channel differing by more than ``threshold``, as idiff counts failures.

    Differences are of sRGB-encoded values in [0, 1] (``threshold`` 1/255 is one 8-bit level).
    """
    _same_shape(reference, test)
    over = (np.abs(np.asarray(reference, np.float64) - np.asarray(test, np.float64)) > threshold).any(axis=2)
    return float(over.mean())


def mean_levels(reference: np.ndarray, test: np.ndarray) -> float:
    """Mean absolute difference in 8-bit levels (0 to 255) over all pixels and channels."""
    _same_shape(reference, test)
    return float(np.mean(np.abs(np.asarray(reference, np.float64) - np.asarray(test, np.float64))) * 255.0)


def _same_shape(reference: np.ndarray, test: np.ndarray) -> None:
    if reference.shape != test.shape or reference.ndim != 3 or reference.shape[2] != 3:
        raise ValueError(f"images must both be (H, W, 3) of one size, got {reference.shape} and {test.shape}")


# --------------------------------------------------------------------------- one comparison


@dataclass(frozen=True)
class Comparison:
    """The metrics of one submitted image against its golden one.

    ``size_mismatch`` holds ``(golden (W, H), submitted (W, H))`` when the
    sizes differ (then every metric is ``None``). ``encoding`` is the best
    explanation of the image among "as written", "sRGB applied twice" and
    "sRGB not applied" (see :func:`encoding_hypotheses`), with the mean dE2000
    of each in ``encoding_scores`` (only "as written" for an image within
    :data:`ENCODING_CHECK_ABOVE` of the golden).
    """

    size_mismatch: tuple[tuple[int, int], tuple[int, int]] | None = None
    ciede2000_mean: float | None = None
    ciede2000_p99: float | None = None
    smoothed_p99: float | None = None
    flip_mean: float | None = None
    psnr: float | None = None
    share_over: float | None = None
    mean_levels: float | None = None
    speckle_share: float | None = None
    lost_detail: float | None = None
    speckle_pixel: tuple[int, int] | None = None
    alpha_max_error: float = 0.0
    nonfinite: int = 0
    encoding: str = "as-written"
    encoding_scores: dict | None = None
    notes: tuple[str, ...] = ()
    delta: np.ndarray | None = field(default=None, repr=False, compare=False)
    """The per-pixel CIEDE2000 ``(H, W)`` behind the metrics (for the report's heat-map)."""

    def metrics(self) -> dict:
        """The numbers, JSON-ready (an infinite PSNR, identical images, as ``None``)."""
        out = {
            "ciede2000_mean": self.ciede2000_mean,
            "ciede2000_p99": self.ciede2000_p99,
            "smoothed_p99": self.smoothed_p99,
            "flip_mean": self.flip_mean,
            "psnr": self.psnr if self.psnr is None or np.isfinite(self.psnr) else None,
            "share_over": self.share_over,
            "mean_levels": self.mean_levels,
            "speckle_share": self.speckle_share,
            "lost_detail": self.lost_detail,
            "alpha_max_error": self.alpha_max_error,
            "nonfinite_pixels": self.nonfinite,
        }
        return {k: (round(v, 6) if isinstance(v, float) else v) for k, v in out.items()}


ENCODING_HYPOTHESES = {
    "as-written": lambda srgb: srgb,
    "srgb-twice": srgb_decode,  # decoding once undoes the extra encoding
    "srgb-missing": srgb_encode,  # linear values written as codes: encoding them once repairs them
}
"""How a submitted image (sRGB-encoded in [0, 1]) is repaired under each explanation of its encoding."""


ENCODING_CHECK_ABOVE = 1.0
"""Mean CIEDE2000 under which an image is taken as encoded right without trying the other explanations.

Both encoding errors measured on whitted's renders are over 8 (docs/grading.md); skipping the check
for close images saves two colour conversions per case."""


def encoding_hypotheses(golden, submitted: np.ndarray, as_written: float | None = None) -> dict[str, float]:
    """Mean CIEDE2000 to ``golden`` (an sRGB array or a :class:`Reference`) of ``submitted`` repaired under
    each :data:`ENCODING_HYPOTHESES`. ``as_written``, when known, is the first one (not computed again).
    """
    golden_lab = golden.lab if isinstance(golden, Reference) else srgb_to_lab(golden)
    scores = {}
    for name, repair in ENCODING_HYPOTHESES.items():
        if name == "as-written" and as_written is not None:
            scores[name] = float(as_written)
        else:
            scores[name] = float(delta_e2000(golden_lab, srgb_to_lab(repair(submitted))).mean())
    return scores


@dataclass(frozen=True)
class Reference:
    """A golden image with what every comparison against it needs, computed once: its sRGB values
    ``(H, W, 3)``, their Lab and the Lab of the :func:`smoothed` image."""

    srgb: np.ndarray
    lab: np.ndarray
    smoothed_srgb: np.ndarray
    smoothed_lab: np.ndarray

    @property
    def shape(self) -> tuple[int, int]:
        return self.srgb.shape[:2]


def reference(golden: Normalised) -> Reference:
    """The :class:`Reference` of a normalised golden image."""
    blurred = smoothed(golden.srgb)
    return Reference(golden.srgb, srgb_to_lab(golden.srgb), blurred, srgb_to_lab(blurred))


def lab_beside(srgb: np.ndarray, known_srgb: np.ndarray, known_lab: np.ndarray) -> np.ndarray:
    """:func:`srgb_to_lab` of ``srgb`` ``(H, W, 3)``, converting only the pixels that differ from ``known_srgb``
    (whose Lab, ``known_lab``, is taken as it is: the conversion is per pixel)."""
    differ = np.any(srgb != known_srgb, axis=-1)
    count = int(np.count_nonzero(differ))
    if count == differ.size:
        return srgb_to_lab(srgb)
    lab = np.array(known_lab, dtype=np.float64)
    if count:
        lab[differ] = srgb_to_lab(srgb[differ])
    return lab


def compare(golden: Normalised | Reference, submitted: Normalised, *, pixel_threshold: float) -> Comparison:
    """Every metric of ``submitted`` against ``golden`` (``pixel_threshold`` for :func:`share_over`)."""
    if golden.shape != submitted.shape:
        (gh, gw), (sh, sw) = golden.shape, submitted.shape
        return Comparison(size_mismatch=((gw, gh), (sw, sh)), nonfinite=submitted.nonfinite, notes=submitted.notes)
    golden = golden if isinstance(golden, Reference) else reference(golden)
    ref, test = golden.srgb, submitted.srgb
    test_lab = lab_beside(test, ref, golden.lab)
    smoothed_lab = lab_beside(smoothed(test), golden.smoothed_srgb, golden.smoothed_lab)
    # The per-pixel and the smoothed CIEDE2000 in one call (colour-science's cost is per call as much as per pixel).
    both = delta_e2000(np.concatenate([golden.lab, golden.smoothed_lab]), np.concatenate([test_lab, smoothed_lab]))
    delta, smoothed_delta = both[: len(golden.lab)], both[len(golden.lab):]
    shape = structure(golden.lab[..., 0], test_lab[..., 0])
    # FLIP of an image and itself is 0 (no colour and no feature difference): spare its filters.
    flip_mean = 0.0 if np.array_equal(ref, test) else flip(ref, test)[0]
    alpha_error = 0.0 if submitted.alpha is None else float(np.max(np.abs(1.0 - submitted.alpha)))
    mean_delta = float(delta.mean())
    scores = encoding_hypotheses(golden, test, mean_delta) if mean_delta > ENCODING_CHECK_ABOVE else {"as-written": mean_delta}
    return Comparison(
        ciede2000_mean=mean_delta,
        ciede2000_p99=float(np.percentile(delta, 99)),
        smoothed_p99=float(np.percentile(smoothed_delta, 99)),
        flip_mean=flip_mean,
        psnr=psnr(ref, test),
        share_over=share_over(ref, test, pixel_threshold),
        mean_levels=mean_levels(ref, test),
        speckle_share=shape["speckle_share"],
        lost_detail=shape["lost_detail"],
        speckle_pixel=shape["speckle_pixel"],
        alpha_max_error=alpha_error,
        nonfinite=submitted.nonfinite,
        encoding=min(scores, key=lambda name: (scores[name], name != "as-written")),
        encoding_scores={k: round(v, 6) for k, v in scores.items()},
        notes=submitted.notes,
        delta=delta,
    )
