"""Cached reference images of the benchmarks: traced once per scene content, settings and tracer code.

A 256-spp reference takes about a minute; it changes only when the scene's
IR (every array and setting, the size included), the precision or the
tracer's code changes. :func:`reference_key` hashes exactly those: the IR's
fields walked in declaration order (arrays by dtype, shape and bytes) and
the source of every module of the tracer package (``whitted.tracer``), with
the package version. The image is kept as ``KEY.npy`` (linear RGB, float64).
"""

from __future__ import annotations

import dataclasses
import hashlib
from pathlib import Path
from typing import Callable

import numpy as np

PRECISION = "float64"


def _feed(digest, value) -> None:
    """Add ``value`` (an IR dataclass, array, tuple, dict or scalar) to ``digest``, unambiguously."""
    if dataclasses.is_dataclass(value):
        digest.update(f"<{type(value).__name__}>".encode())
        for field in dataclasses.fields(value):
            digest.update(field.name.encode())
            _feed(digest, getattr(value, field.name))
    elif isinstance(value, np.ndarray):
        digest.update(f"array {value.dtype.str} {value.shape}".encode())
        digest.update(np.ascontiguousarray(value).tobytes())
    elif isinstance(value, (tuple, list)):
        digest.update(f"seq {len(value)}".encode())
        for item in value:
            _feed(digest, item)
    elif isinstance(value, dict):
        digest.update(f"map {len(value)}".encode())
        for key in sorted(value, key=repr):
            _feed(digest, key)
            _feed(digest, value[key])
    else:
        digest.update(f"{type(value).__name__} {value!r}".encode())


def code_version() -> str:
    """SHA-256 of the tracer package's source files (sorted by path) and the package version."""
    import whitted.tracer
    from whitted.core.version import __version__

    digest = hashlib.sha256(__version__.encode())
    root = Path(whitted.tracer.__file__).parent
    for path in sorted(root.rglob("*.py")):
        digest.update(path.relative_to(root).as_posix().encode())
        digest.update(path.read_bytes())
    return digest.hexdigest()


def reference_key(ir) -> str:
    """The cache key of the reference render of ``ir`` (its settings are the reference's): hex SHA-256."""
    digest = hashlib.sha256(PRECISION.encode())
    _feed(digest, ir)
    digest.update(code_version().encode())
    return digest.hexdigest()


def cached_reference(ir, cache: Path | None, render_image: Callable) -> tuple[np.ndarray, bool]:
    """``(image, from_cache)``: the cached reference of ``ir``, or ``render_image(ir)`` (then cached).

    ``cache`` ``None`` renders every time. A cached file that cannot be read
    (cut short, say) is rendered again and replaced.
    """
    if cache is None:
        return np.asarray(render_image(ir), dtype=np.float64), False
    from whitted.core.files import atomic_path

    s = ir.settings
    path = Path(cache) / f"{reference_key(ir)}.npy"
    try:
        image = np.load(path, allow_pickle=False)
        if image.shape == (s.height, s.width, 3) and image.dtype == np.float64:
            return image, True
    except (OSError, ValueError, EOFError):
        pass
    image = np.asarray(render_image(ir), dtype=np.float64)
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp, open(tmp, "wb") as out:
        np.save(out, image, allow_pickle=False)
    return image, False
