"""What the wavefront reports while it traces: the observer interface.

:func:`whitted.tracer.wavefront.radiance` calls an observer at fixed points of
every generation, unconditionally; the default :class:`TraceObserver` does
nothing, so the physics has no branches for instrumentation. Render
statistics (:class:`whitted.tracer.stats.RenderStats`) and ray-tree recording
(:class:`whitted.tracer.raytree.RayTreeRecorder`) are observers. An observer
must not modify the arrays it is given: they are the ones the render goes on
computing with.

Per generation ``depth`` (1 for primary rays) the calls come in this order::

    intersected(depth, rays, hits, seconds)
    shadow_rays(shadows, seconds)        # once per light that lights some hit
    shaded(rays_that_hit, hits_of_those, shading)
    phases_timed(depth, seconds_by_phase)
    generation_done(depth, seconds)

A generation in which no ray hits anything gets only ``intersected``,
``phases_timed`` and ``generation_done``.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from .intersect import Hits
from .rays import Rays


PHASES = ("intersect", "surface", "lighting", "secondary", "spawn")
"""The phases of a generation, in order, as :meth:`TraceObserver.phases_timed` reports them:

* ``intersect``: the nearest hit of every ray;
* ``surface``: the escaped rays' background, hit points, normals, materials, textures, media;
* ``lighting``: local illumination, its shadow rays included, added to the samples;
* ``secondary``: the weights and directions of the reflected and refracted rays;
* ``spawn``: the next generation's rays built and joined.

A generation that ends early reports the phases it reached.
"""


class ShadowRays(NamedTuple):
    """The shadow rays from S hits of the current generation towards one light."""

    rows: np.ndarray  # (S,) int: rows of the hits, into the generation's rays that hit (as given to ``shaded``)
    light: int  # index into the scene's lights
    origin: np.ndarray  # (S, 3) hit points (offset off the surface where its kind needs it)
    direction: np.ndarray  # (S, 3) unit vectors towards the light
    length: np.ndarray  # (S,) distance to the light along the ray (+inf for a distant light)
    transmittance: np.ndarray  # (S,) the shadow factor used: 0 (blocked) to 1 (free)
    leaving: object = None  # whitted.tracer.shapes.base.Leaving: the surface each shadow ray starts on


class Shading(NamedTuple):
    """What happened at the H hits of one generation."""

    point: np.ndarray  # (H, 3) hit points, world space
    normal: np.ndarray  # (H, 3) outward unit normals
    entering: np.ndarray  # (H,) bool: the ray crosses into the material
    material: np.ndarray  # (H,) int: index into the material table
    local: np.ndarray  # (H, 3) local illumination (linear RGB), shadows included
    fresnel: np.ndarray | None  # (H,) F used for the secondary weights; None if no secondary rays are spawned
    total_internal: np.ndarray | None  # (H,) bool, at a transmissive surface; None like ``fresnel``


class TraceObserver:
    """Receives each generation of a trace; every method does nothing. Override the ones you need."""

    def intersected(self, depth: int, rays: Rays, hits: Hits, seconds: float) -> None:
        """Generation ``depth`` was intersected with the scene in ``seconds`` (wall clock).

        ``hits`` has one row per ray of ``rays``; ``hits.hit`` marks the rays
        that hit something (the others return the background).
        """

    def shadow_rays(self, shadows: ShadowRays, seconds: float) -> None:
        """Shadow rays towards one light were traced; finding their transmittance took ``seconds``."""

    def shaded(self, rays: Rays, hits: Hits, shading: Shading) -> None:
        """The rays of the generation that hit (in order), their hit records and what their hits gave."""

    def phases_timed(self, depth: int, seconds: dict[str, float]) -> None:
        """Wall-clock seconds of each phase of generation ``depth`` it reached (:data:`PHASES`), summing to its total."""

    def generation_done(self, depth: int, seconds: float) -> None:
        """Generation ``depth`` is finished (its secondary rays spawned) after ``seconds`` in all."""


NO_OBSERVER = TraceObserver()
"""The default observer: sees everything, keeps nothing."""
