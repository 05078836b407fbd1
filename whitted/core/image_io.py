"""Writing images through OpenImageIO, atomically.

* ``.png``: sRGB-encoded (the IEC 61966-2-1 curve of :mod:`whitted.core.colours`) after clipping
  to [0, 1], quantized to 8 or 16 bits, tagged ``oiio:ColorSpace = sRGB``.
* ``.exr``: linear float32, tagged ``lin_rec709``.

The scene, the settings and the whitted version go into the metadata
(``ImageDescription``, ``whitted:settings``, ``Software``); nothing that
varies between runs does (no ``DateTime``), so the same image gives the same
bytes.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import OpenImageIO as oiio

from .version import __version__
from whitted.core.colours import srgb_encode
from whitted.core.files import atomic_path

FORMATS = (".png", ".exr")


def encode_srgb(linear: np.ndarray, bits: int = 8) -> np.ndarray:
    """Linear RGB -> sRGB-encoded unsigned integers of ``bits`` (8 or 16)."""
    if bits not in (8, 16):
        raise ValueError(f"PNG bit depth must be 8 or 16, got {bits}")
    encoded = srgb_encode(linear)
    top = 2**bits - 1
    return np.round(encoded * top).astype(np.uint8 if bits == 8 else np.uint16)


def write_image(path: str | os.PathLike, linear: np.ndarray, *, bits: int = 8, metadata: dict | None = None) -> Path:
    """Write ``linear`` (``(H, W, 3)`` linear RGB) to ``path``; the extension picks the format.

    The file appears complete or not at all (written beside, then renamed).
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in FORMATS:
        raise ValueError(f"{path}: output must end in {' or '.join(FORMATS)}")
    linear = np.asarray(linear)
    if linear.ndim != 3 or linear.shape[2] != 3:
        raise ValueError(f"image must be (height, width, 3), got {linear.shape}")
    if not np.all(np.isfinite(linear)):
        raise ValueError("image has NaN or infinite pixels; refusing to write it")
    height, width, _ = linear.shape
    if suffix == ".png":
        pixels = encode_srgb(linear, bits)
        spec = oiio.ImageSpec(width, height, 3, oiio.UINT8 if bits == 8 else oiio.UINT16)
        spec.attribute("oiio:ColorSpace", "sRGB")
    else:
        pixels = np.ascontiguousarray(linear, dtype=np.float32)
        spec = oiio.ImageSpec(width, height, 3, oiio.FLOAT)
        spec.attribute("oiio:ColorSpace", "lin_rec709")
        spec.attribute("compression", "zip")
    spec.attribute("Software", f"whitted {__version__}")
    # OpenImageIO stamps EXR files with the time of writing; left out, the same image gives
    # the same bytes on every run (goldens are compared by their hashes).
    spec.attribute("DateTime", "")
    for key, value in (metadata or {}).items():
        spec.attribute(key, value if isinstance(value, str) else json.dumps(value, sort_keys=True))
    with atomic_path(path) as tmp:
        out = oiio.ImageOutput.create(str(tmp))
        if out is None or not out.open(str(tmp), spec):
            raise OSError(f"{path}: cannot open for writing: {oiio.geterror()}")
        ok = out.write_image(pixels)
        out.close()
        if not ok:
            raise OSError(f"{path}: write failed: {out.geterror() or oiio.geterror()}")
    return path


def read_image(path: str | os.PathLike) -> tuple[np.ndarray, dict]:
    """Read an image as float32 ``(H, W, C)`` in its stored encoding, with its metadata."""
    path = Path(path)
    image = oiio.ImageInput.open(str(path))
    if image is None:
        raise OSError(f"{path}: cannot read image: {oiio.geterror()}")
    try:
        spec = image.spec()
        pixels = image.read_image(oiio.FLOAT)
        metadata = {attr.name: attr.value for attr in spec.extra_attribs}
    finally:
        image.close()
    return np.asarray(pixels, dtype=np.float32), metadata
