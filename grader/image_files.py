"""Decoding a submitted image (PNG or EXR bytes) as untrusted data, header first.

The bytes must start with their format's signature (a ``.png`` that is an EXR,
or anything else OpenImageIO could open, is refused). They are written to a
private temporary folder under a fixed name (never the student's), the header
is read with OpenImageIO, and the size is checked against :data:`MAX_PIXELS`
before a single pixel is decoded: a PNG that declares 100000 x 100000 pixels
is refused without allocating them.

Pixels come back in their stored type and encoding (``uint8``, ``uint16`` or
``float32``), unconverted: :func:`whitted.grader.image_metrics.normalise` makes the
conversion explicit.
"""

from __future__ import annotations

import re
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np

MAX_PIXELS = 4096 * 4096
"""Largest image decoded (width x height): 16.8 million pixels, 200 MB as float32 RGB; goldens are far smaller."""
MAX_CHANNELS = 4
SIGNATURES = {".png": b"\x89PNG\r\n\x1a\n", ".exr": b"\x76\x2f\x31\x01"}


class ImageFileError(ValueError):
    """A submitted image that cannot be graded; the message says why in words."""


@dataclass(frozen=True)
class DecodedImage:
    """An image as stored: ``pixels`` ``(H, W, C)`` in the file's type, its channel names and colour space.

    ``color_space`` is the file's ``oiio:ColorSpace`` ("" when the file says nothing; see
    :func:`whitted.grader.image_metrics.normalise` for what that means).
    """

    pixels: np.ndarray
    channel_names: tuple[str, ...]
    color_space: str
    kind: str  # "png" or "exr"


def decode_image(data: bytes, suffix: str) -> DecodedImage:
    """Decode PNG or EXR ``data`` (``suffix`` ``".png"`` or ``".exr"``); raise :class:`ImageFileError` in words."""
    import OpenImageIO as oiio

    suffix = suffix.lower()
    if suffix not in SIGNATURES:
        raise ImageFileError(f"not an image whitted grades (expected {' or '.join(SIGNATURES)})")
    if not data:
        raise ImageFileError("the file is empty")
    if not data.startswith(SIGNATURES[suffix]):
        raise ImageFileError(f"not a {suffix[1:].upper()} file (its first bytes are not a {suffix[1:].upper()} signature)")
    with tempfile.TemporaryDirectory(prefix="whitted-grade-") as folder:
        path = Path(folder) / f"image{suffix}"
        path.write_bytes(data)
        image = oiio.ImageInput.open(str(path))
        if image is None:
            raise ImageFileError(f"cannot read the {suffix[1:].upper()} header: {_clean(oiio.geterror())}")
        try:
            spec = image.spec()
            width, height, channels = spec.width, spec.height, spec.nchannels
            if width <= 0 or height <= 0 or width * height > MAX_PIXELS:
                raise ImageFileError(
                    f"declares {width} x {height} pixels; the limit is {MAX_PIXELS} pixels (refused before decoding)"
                )
            if not 1 <= channels <= MAX_CHANNELS:
                raise ImageFileError(f"has {channels} channels; grey, grey+alpha, RGB or RGBA expected")
            stored = _stored_type(spec.format, oiio)
            pixels = image.read_image(0, 0, 0, channels, stored)
            error = image.geterror()
            names = tuple(spec.channelnames)
            color_space = str(spec.getattribute("oiio:ColorSpace") or "")
        finally:
            image.close()
    if pixels is None or error:
        raise ImageFileError(f"corrupt or truncated: {_clean(error) or 'pixels could not be decoded'}")
    pixels = np.asarray(pixels)
    if pixels.ndim == 2:
        pixels = pixels[:, :, None]
    if pixels.shape != (height, width, channels):
        raise ImageFileError(f"decoded to shape {pixels.shape}, not the declared {height} x {width} x {channels}")
    return DecodedImage(pixels, names, color_space, suffix[1:])


def _stored_type(fmt, oiio):
    """The numeric type to decode into: the file's own for 8 and 16 bits, float32 for anything else."""
    if fmt == oiio.UINT8:
        return oiio.UINT8
    if fmt == oiio.UINT16:
        return oiio.UINT16
    return oiio.FLOAT


def _clean(message: str) -> str:
    """OpenImageIO's message without the private temporary path (a student's line names their file only)."""
    text = " ".join(str(message).split())
    text = re.sub(r"\(?[^\s()]*whitted-grade-[^\s()/]*/image\.(?:png|exr)\)?:?", "", text)
    return " ".join(text.split())[:300]
