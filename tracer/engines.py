"""Which engine renders an image: the NumPy wavefront (the reference) or the compiled one (the same bytes, faster).

``engine="auto"`` (``--engine auto``, the default) takes the compiled engine
(:mod:`whitted.tracer.compiled`) when it is built and passes its check
against this NumPy, traces every feature of the scene, the scene's numbers
stay clear of floating point's limits
(:func:`whitted.tracer.compiled.beyond_range`: NumPy warns where the
arithmetic overflows, the compiled engine does not), and the image has at
least :data:`AUTO_MIN_SAMPLES` primary samples; otherwise NumPy. A small
image, like a probe (which always traces with NumPy, for its ray tree), loads
nothing of the compiled engine: the choice reads the scene first and the
library last. ``"compiled"`` insists, and fails with the reason where it
cannot run; ``"numpy"`` never loads it.
"""

from __future__ import annotations

from typing import NamedTuple

ENGINES = ("auto", "numpy", "compiled")

AUTO_MIN_SAMPLES = 4096
"""From this many primary samples (one tile, :data:`whitted.tracer.renderer.TILE_SAMPLES`) ``auto`` takes the compiled
engine. Loading it costs a few milliseconds (the library, its check against NumPy, the scene packed once); below
this an image is mostly start-up, and a tiny one, such as the 8x6 start-up benchmark's, stays NumPy's."""


class EngineChoice(NamedTuple):
    name: str  # "numpy" or "compiled"
    reason: str  # why, for the render's stats and --engine compiled's error


class EngineUnavailable(ValueError):
    """``engine="compiled"`` was asked for where it cannot run (the message says why)."""


def choose_engine(scene, requested: str, samples: int) -> EngineChoice:
    """The engine for rendering ``samples`` primary samples of the render scene ``scene``."""
    if requested not in ENGINES:
        raise ValueError(f"engine must be one of {', '.join(ENGINES)}, got {requested!r}")
    if requested == "numpy":
        return EngineChoice("numpy", "asked for")
    if requested == "auto" and samples < AUTO_MIN_SAMPLES:
        return EngineChoice("numpy", f"fewer than {AUTO_MIN_SAMPLES:,} samples")
    from . import compiled

    problems = compiled.unsupported(scene)
    if problems:
        why = f"the compiled engine does not trace {', '.join(problems)}"
    else:  # asked for, the compiled engine renders extreme numbers too: the same bits, without NumPy's warnings
        why = (requested == "auto" and compiled.beyond_range(scene)) or compiled.unavailable()
    if why:
        if requested == "compiled":
            raise EngineUnavailable(f"--engine compiled: {why}")
        return EngineChoice("numpy", why)
    return EngineChoice("compiled", "asked for" if requested == "compiled" else f"at least {AUTO_MIN_SAMPLES:,} samples")
