"""The Python API: load a scene, render it, trace a pixel or a ray.

The same pipeline as the ``whitted`` command, called from Python::

    scene = whitted.load("scenes/whitted_1980.usda")
    image = whitted.render(scene, width=320, spp=4)
    tree = whitted.trace(scene, pixel=(160, 120), width=320)

Render options have the command's names and meanings (``--spp`` is ``spp``,
``--shadow-rule`` is ``shadow_rule``), both declared once in
:data:`whitted.core.ir.SETTINGS`; ``None`` keeps the scene's value.
The tracer, the compiler (USD) and OpenImageIO are imported only when a call
needs them.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Sequence

import numpy as np

from whitted.core.ir import SceneIR
from whitted.options import SETTING_FIELDS, settings_changes
from whitted.results import Image, Trace


def load(path: str | os.PathLike, variants: dict[str, str] | None = None) -> SceneIR:
    """The scene IR of a USD file (``.usd``, ``.usda``, ``.usdc``, ``.usdz``, compiled now) or of an IR file (``.npz``).

    ``variants`` maps a USD variant set to the variant to select (``--variant
    SET=NAME``). The compiler's warnings are issued as Python warnings and
    kept in ``scene.warnings``. Raises ``ValueError`` for a file of another
    kind, :class:`whitted.core.diagnostics.CompileError` for a USD scene
    with errors (every error in ``diagnostics``) and
    :class:`whitted.core.ir.IRError` (a ``ValueError``) for a bad IR file.
    """
    from whitted.scene_files import load_scene

    if not isinstance(path, (str, os.PathLike)):
        raise TypeError(f"path must be a file name, got {type(path).__name__}")
    if variants is not None and (
        not isinstance(variants, dict) or not all(isinstance(k, str) and isinstance(v, str) for k, v in variants.items())
    ):
        raise TypeError(f"variants must map variant-set names to variant names (str to str), got {variants!r}")
    scene = load_scene(os.fspath(path), variants)  # SceneFileError is a ValueError
    for message in scene.warnings:
        warnings.warn(message, stacklevel=2)
    return scene


def render(
    scene: SceneIR | str | os.PathLike,
    *,
    width: int | None = None,
    height: int | None = None,
    spp: int | None = None,
    depth: int | None = None,
    seed: int | None = None,
    shadow_rule: str | None = None,
    background: Sequence[float] | None = None,
    ambient: Sequence[float] | None = None,
    texture_filter: str | None = None,
    min_weight: float | None = None,
    ray_budget: int | None = None,
    adaptive_threshold: float | None = None,
    precision: str = "float64",
    workers: int = 1,
    progress: bool = False,
    bvh: bool | None = None,
    engine: str = "auto",
) -> Image:
    """Render ``scene`` (a SceneIR, or a file for :func:`load`) with its settings, overridden by the options.

    ``width`` or ``height`` alone keeps the aspect ratio; ``spp`` samples per
    pixel; ``depth`` the recursion depth (1 = no reflection or refraction);
    ``background`` and ``ambient`` linear RGB; ``min_weight`` the weight below
    which no reflected or refracted ray is spawned and ``ray_budget`` the most
    rays per sample (see ``docs/stability.md``); ``adaptive_threshold`` > 0
    supersamples adaptively (``docs/performance.md``; needs ``spp=1``); ``precision`` ``"float64"``
    or ``"float32"``; ``workers`` processes (the image is the same for any
    number); ``progress`` shows a progress bar on stderr; ``bvh`` ``True`` or
    ``False`` forces the BVH on or off (default: on from 16 primitives; the
    image is the same either way); ``engine`` ``"auto"``, ``"numpy"`` or
    ``"compiled"`` renders with the NumPy wavefront or the compiled engine
    (default: the compiled one where it traces the scene and the image has
    at least 4,096 samples; the image is the same bytes, ``stats["engine"]``
    says which; ``"compiled"`` raises ``ValueError`` where it cannot run). Non-finite pixels
    (never expected) are set to 0 with a ``RuntimeWarning``.
    """
    options = _settings_given(locals())
    from whitted.tracer import render as render_scene

    scene = _with_options(scene, options)
    if isinstance(workers, bool) or not isinstance(workers, int):
        raise TypeError(f"workers must be an integer, got {workers!r}")
    if bvh is not None and not isinstance(bvh, bool):
        raise TypeError(f"bvh must be True, False or None, got {bvh!r}")
    if engine not in ("auto", "numpy", "compiled"):
        raise ValueError(f"engine must be 'auto', 'numpy' or 'compiled', got {engine!r}")
    result = render_scene(scene, precision=precision, workers=workers, progress=bool(progress), accelerate=bvh, engine=engine)
    for message in result.warnings:
        warnings.warn(message, RuntimeWarning, stacklevel=2)
    return Image(result.image, result.stats, result.seconds, result.warnings, scene, precision)


def trace(
    scene: SceneIR | str | os.PathLike,
    *,
    pixel: tuple[int, int] | None = None,
    ray: tuple[Sequence[float], Sequence[float]] | None = None,
    image: Image | None = None,
    width: int | None = None,
    height: int | None = None,
    spp: int | None = None,
    depth: int | None = None,
    seed: int | None = None,
    shadow_rule: str | None = None,
    background: Sequence[float] | None = None,
    ambient: Sequence[float] | None = None,
    texture_filter: str | None = None,
    min_weight: float | None = None,
    ray_budget: int | None = None,
    adaptive_threshold: float | None = None,
    precision: str = "float64",
) -> Trace:
    """The ray tree of one ``pixel`` ``(x, y)`` (``(0, 0)`` is the top-left) or one ``ray`` ``(origin, direction)``.

    Traced by the renderer's own code with the same options as :func:`render`
    (a pixel's tree returns the pixel's colour). ``image``, a render of the
    same size, appears in the SVG's third panel.
    """
    options = _settings_given(locals())
    from whitted.tracer.probe import probe_pixels, probe_ray

    if (pixel is None) == (ray is None):
        raise TypeError("trace() takes exactly one of pixel=(x, y) or ray=(origin, direction)")
    scene = _with_options(scene, options)
    if pixel is not None:
        x, y = _pixel(pixel)
        (probe,) = probe_pixels(scene, [(x, y)], precision)
    else:
        origin, direction = _ray(ray)
        probe = probe_ray(scene, origin, direction, precision)
    return Trace(scene, probe, image)


def _settings_given(arguments: dict) -> dict:
    """The render settings among a call's ``arguments`` (its ``locals()`` on entry), by their declared names.

    :func:`render` and :func:`trace` spell their settings out as keywords, for
    readers and for ``help()``; ``tests/test_settings.py`` checks that they are
    exactly the declared ones (:data:`whitted.core.ir.SETTINGS`).
    """
    return {name: value for name, value in arguments.items() if name in SETTING_FIELDS}


def _with_options(scene, options: dict) -> SceneIR:
    """``scene`` (loaded first when it is a file name) with the render options applied."""
    if isinstance(scene, (str, os.PathLike)):
        scene = load(scene)
    elif not isinstance(scene, SceneIR):
        raise TypeError(f"scene must be a SceneIR (from whitted.load or SceneBuilder) or a file name, got {type(scene).__name__}")
    return scene.with_settings(**settings_changes(**options))


def _pixel(pixel) -> tuple[int, int]:
    try:
        x, y = pixel
    except (TypeError, ValueError):
        raise TypeError(f"pixel must be (x, y), got {pixel!r}") from None
    if any(isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, np.integer)) for v in (x, y)):
        raise TypeError(f"pixel must be two integers (x, y), got {pixel!r}")
    return int(x), int(y)


def _ray(ray) -> tuple[np.ndarray, np.ndarray]:
    try:
        origin, direction = (np.asarray(v, dtype=np.float64) for v in ray)
    except (TypeError, ValueError):
        raise TypeError(f"ray must be (origin, direction), two 3-vectors, got {ray!r}") from None
    if origin.shape != (3,) or direction.shape != (3,):
        raise TypeError(f"ray must be (origin, direction), two 3-vectors, got {ray!r}")
    return origin, direction
