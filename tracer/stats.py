"""Render statistics as an observer of the wavefront: ray counts and where the time went.

:class:`RenderStats` fills the dict that :attr:`whitted.tracer.RenderResult.stats`
holds (``RenderResult.summary()`` and the benchmarks read it):

* ``primary``, ``reflected``, ``refracted``, ``shadow``: rays traced of each
  kind (a kind appears once a ray of it is traced);
* ``total_internal_reflections``: hits at a transmissive surface under total
  internal reflection, counted at generations that spawn secondary rays;
* ``seconds_by_kind``: seconds per ray kind; a generation's intersection time
  is split over its kinds by ray count (reflected and refracted rays share
  one intersection call at the same cost per ray), shadow rays get the time
  of their transmittance;
* ``seconds_per_generation``: ``{depth: seconds}``, the whole generation;
* ``seconds_by_phase``: where the generations' time went, summed over them:
  ``intersect``, ``surface``, ``shading`` (local illumination without its
  shadow rays), ``shadow`` (the shadow rays' transmittance), ``secondary``
  and ``spawn`` (see :data:`whitted.tracer.observers.PHASES`); they add up to
  the sum of ``seconds_per_generation``. A few clock reads per generation:
  nothing measurable.
"""

from __future__ import annotations

import numpy as np

from .intersect import Hits
from .observers import PHASES, Shading, ShadowRays, TraceObserver
from .rays import RAY_KINDS, Rays


class RenderStats(TraceObserver):
    """Counts and times every generation it observes into :attr:`values` (a plain dict)."""

    def __init__(self):
        self.values: dict = {}
        self._shadow_seconds = 0.0  # of the current generation

    def intersected(self, depth: int, rays: Rays, hits: Hits, seconds: float) -> None:
        counts = np.bincount(rays.kind, minlength=len(RAY_KINDS))
        present = {name: int(counts[code]) for code, name in enumerate(RAY_KINDS) if counts[code] > 0}
        total = sum(present.values())
        by_kind = self.values.setdefault("seconds_by_kind", {})
        for name, count in present.items():
            self.values[name] = self.values.get(name, 0) + count
            by_kind[name] = by_kind.get(name, 0.0) + seconds * count / total

    def shadow_rays(self, shadows: ShadowRays, seconds: float) -> None:
        by_kind = self.values.setdefault("seconds_by_kind", {})
        by_kind["shadow"] = by_kind.get("shadow", 0.0) + seconds
        self._shadow_seconds += seconds
        self.values["shadow"] = self.values.get("shadow", 0) + int(shadows.rows.size)

    def shaded(self, rays: Rays, hits: Hits, shading: Shading) -> None:
        if shading.total_internal is not None:
            key = "total_internal_reflections"
            self.values[key] = self.values.get(key, 0) + int(shading.total_internal.sum())

    def phases_timed(self, depth: int, seconds: dict[str, float]) -> None:
        by_phase = self.values.setdefault("seconds_by_phase", {})
        for phase in PHASES:
            if phase not in seconds:
                continue
            if phase == "lighting":  # its shadow rays are a phase of their own
                by_phase["shading"] = by_phase.get("shading", 0.0) + seconds[phase] - self._shadow_seconds
                by_phase["shadow"] = by_phase.get("shadow", 0.0) + self._shadow_seconds
            else:
                by_phase[phase] = by_phase.get(phase, 0.0) + seconds[phase]
        self._shadow_seconds = 0.0

    def generation_done(self, depth: int, seconds: float) -> None:
        per_generation = self.values.setdefault("seconds_per_generation", {})
        per_generation[depth] = per_generation.get(depth, 0.0) + seconds


def merge_stats(total: dict, part: dict) -> None:
    """Add the statistics ``part`` (of one tile) into ``total``, nested dicts key by key."""
    for key, value in part.items():
        if isinstance(value, dict):
            merged = total.setdefault(key, {})
            for k, v in value.items():
                merged[k] = merged.get(k, 0) + v
        else:
            total[key] = total.get(key, 0) + value
