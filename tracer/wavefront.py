"""The recursive ray tracer as a wavefront: one generation of rays at a time.

Whitted's recursion ``I = I_local + w_r I_r + w_t I_t`` is unrolled: every
ray carries the product of the attenuations on its path from the eye (its
*weight*), adds ``weight * I_local`` (or ``weight * background`` if it
escapes) to the sample it descends from, and spawns the next generation with
``weight * w_r`` and ``weight * w_t``. Depth 1 is the primary generation; rays
are spawned only while ``depth < max_depth``. See ``docs/illumination.md``.

Energy at a dielectric (weights of the reflected and refracted rays):

* ``fresnel = none``: ``w_r = kr``, ``w_t = kt``;
* ``fresnel = schlick`` or ``dielectric``: ``w_r = kr + kt F``, ``w_t = kt (1 - F)``
  with F Schlick's approximation or the exact Fresnel equations;
* total internal reflection (any mode): ``w_r = kr + kt``, ``w_t = 0``;
  the transmitted share is reflected, not lost.

Adaptive depth control (Hall and Greenberg 1983): a reflected or refracted
ray is spawned only if its weight reaches ``settings.min_weight`` in some
channel, so a path ends when what it could add is negligible, whatever the
depth; ``settings.ray_budget`` bounds the rays traced per primary sample and
stops the trace with :class:`RayBudgetExceeded` (bad input, exit 2) instead
of running out of memory.

n1 and n2 come from the medium stack each ray carries (:mod:`whitted.tracer.media`).
A hit with the same material on both sides is no surface: the ray goes on as
a refracted ray of weight 1, unbent, with no local light.
"""

from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np

from .intersect import Leaving, hit_materials, nearest_hits, point_errors, surface_geometry
from whitted.core.ir import IRError

from .observers import NO_OBSERVER, Shading, TraceObserver
from . import media
from .optics import dielectric, dot, reflect, refract, schlick
from .rays import REFLECTED, REFRACTED, Rays, take_rows
from .scene import RenderScene
from .shading import local_illumination, offset_origins
from .surface import footprint_widths, textured_coefficients


def _accumulate(radiance: np.ndarray, sample: np.ndarray, values: np.ndarray) -> None:
    """``radiance[sample] += values`` ``(N, 3)`` with repeated samples summed: one bincount over (sample, channel).

    bincount sums in float64 whatever the dtype (its only accumulator); the
    sums are cast to ``radiance.dtype`` once, deliberately, before they are added.
    """
    channels = radiance.shape[1]
    flat = (sample[:, None] * channels + np.arange(channels)).ravel()
    sums = np.bincount(flat, weights=values.ravel(), minlength=radiance.size).reshape(radiance.shape)
    radiance += sums.astype(radiance.dtype, copy=False)


class Secondary(NamedTuple):
    """What leaves a hit besides shadow rays."""

    w_r: np.ndarray  # (N,) weight of the reflected ray
    w_t: np.ndarray  # (N,) weight of the refracted ray
    reflected: np.ndarray  # (N, 3) direction
    refracted: np.ndarray | None  # (N, 3) direction (zero under total internal reflection)
    fresnel: np.ndarray  # (N,) F: 0 without Fresnel, 1 under total internal reflection
    total_internal: np.ndarray  # (N,) bool, at a transmissive surface


class RayBudgetExceeded(IRError):
    """The ray trees of a trace grew past ``settings.ray_budget`` rays per primary sample."""


def budget_error(budget: int, max_depth: int, traced: int, samples: int, depth: int) -> RayBudgetExceeded:
    """The error of a trace whose ray trees reached ``traced`` rays for ``samples`` samples by ``depth``."""
    return RayBudgetExceeded(
        f"settings: the ray trees need more than the ray budget of {budget:,} rays per sample "
        f"({traced:,} rays for {samples:,} samples by depth {depth} of {max_depth}); "
        "raise the cut-off (--min-weight, whitted:minWeight), lower the depth (--depth) "
        "or raise the budget (--ray-budget, whitted:rayBudget; 0 = no limit)"
    )


def _check_budget(scene: RenderScene, traced: int, samples: int, depth: int) -> None:
    budget = scene.settings.ray_budget
    if budget and traced > budget * samples:
        raise budget_error(budget, scene.settings.max_depth, traced, samples, depth)


FRESNEL = {1: schlick, 2: dielectric}
"""Code in whitted.core.ir.FRESNEL_MODES -> F(cos_i, cos_t, n1, n2); code 0 (none) is F = 0."""


def secondary_weights(
    scene: RenderScene, material: np.ndarray, d: np.ndarray, normal: np.ndarray, entering, kr=None, n1=None, n2=None
) -> Secondary:
    """Weights and directions of the reflected and refracted rays at each hit.

    ``normal`` is the facing normal (``d . normal <= 0``); ``entering`` marks
    rays that cross into the material (outside -> inside). ``n1`` and ``n2``
    ``(N,)`` are the indices on the incident and the far side; by default
    vacuum outside the material (``n1 = 1`` entering, ``n2 = 1`` exiting).
    """
    m = scene.materials
    kr = m.kr[material] if kr is None else kr
    kt = m.kt[material]
    reflected = reflect(d, normal)
    if not scene.any_refraction:
        none = np.zeros_like(kr)
        return Secondary(kr, none, reflected, None, none, np.zeros(kr.shape, dtype=bool))
    ior = m.ior[material]
    n1 = np.where(entering, 1, ior) if n1 is None else n1
    n2 = np.where(entering, ior, 1) if n2 is None else n2
    refracted, total, cos_t = refract(d, normal, n1 / n2)
    mode = m.fresnel[material]
    fresnel = np.zeros_like(kt)
    cos_i = np.clip(-dot(d, normal), 0, 1)
    for code, reflectance in FRESNEL.items():
        rows = np.flatnonzero(mode == code)
        if rows.size:
            fresnel[rows] = reflectance(cos_i[rows], cos_t[rows], n1[rows], n2[rows])
    fresnel = np.where(total, 1, fresnel)
    w_r = kr + kt * fresnel
    w_t = kt * (1 - fresnel)
    return Secondary(w_r, w_t, reflected, refracted, fresnel, total & (kt > 0))


def radiance(scene: RenderScene, origins: np.ndarray, directions: np.ndarray, observer: TraceObserver = NO_OBSERVER) -> np.ndarray:
    """Radiance ``(N, 3)`` (linear RGB) carried back along N primary rays ``origins``/``directions`` ``(N, 3)``.

    ``observer`` is told every generation's rays, hits, shadow rays and
    timings (see :mod:`whitted.tracer.observers`): statistics and ray-tree
    recording are observers. Observing changes no value that is computed.
    """
    dtype = scene.dtype
    radiance = np.zeros((origins.shape[0], 3), dtype=dtype)
    rays = Rays.primary(origins, directions, scene.cone_width, dtype)
    next_id = rays.size
    coefficients = _surface_coefficients if scene.textures is None else textured_coefficients
    max_depth = scene.settings.max_depth
    min_weight = scene.settings.min_weight
    samples = rays.size
    traced = rays.size
    for depth in range(1, max_depth + 1):
        laps = _Laps()
        hits = nearest_hits(scene, rays.origin, rays.direction, Leaving(rays.leaving, rays.inward))
        observer.intersected(depth, rays, hits, laps.lap("intersect"))
        missed = np.flatnonzero(~hits.hit)
        if missed.size:
            _accumulate(radiance, rays.sample[missed], take_rows(rays.weight, missed) * scene.background[None, :])
        keep = np.nonzero(hits.hit)[0]
        if keep.size == 0:
            laps.lap("surface")
            laps.report(observer, depth)
            break
        hit_rays = rays.subset(keep)
        o, d, w = hit_rays.origin, hit_rays.direction, hit_rays.weight
        hit_subset = hits.subset(keep)
        points, outward = surface_geometry(scene, o, d, hit_subset)
        cos_outward = dot(d, outward)
        # A ray exactly tangent (d . N = 0) meets the surface from outside, as the rays beside it do:
        # counted as leaving, it would reflect into the solid and be trapped there.
        entering = cos_outward <= 0
        facing = np.where(entering[:, None], outward, -outward)
        material = hit_materials(scene, hit_subset)
        widths = footprint_widths(scene, hit_rays.cone, hit_subset.t)
        od, ks, kr = coefficients(scene, material, hit_subset, points, outward, d, widths)
        error = point_errors(scene, hit_subset, points)
        surface = Leaving(hit_subset.primitive, ~entering)  # shadow rays leave on the facing side
        through = None
        n1 = n2 = None
        if scene.any_refraction:
            n1, n2, through = media.interface(scene.materials.ior, hit_rays.media, material, entering)
            through = through if np.any(through) else None
        laps.lap("surface")
        local = local_illumination(
            scene, points, facing, -d, material, surface, error, od=od, ks=ks, observer=observer, unlit=through
        )
        _accumulate(radiance, hit_rays.sample, w * local)
        laps.lap("lighting")
        last = depth == max_depth or not (scene.any_reflection or scene.any_refraction)
        secondary = None if last else secondary_weights(scene, material, d, facing, entering, kr, n1, n2)
        if secondary is not None and through is not None:
            secondary = _seamless(secondary, through, d)
        observer.shaded(
            hit_rays, hit_subset,
            Shading(
                point=points, normal=outward, entering=entering, material=material, local=local,
                fresnel=None if last else secondary.fresnel, total_internal=None if last else secondary.total_internal,
            ),
        )
        laps.lap("secondary")
        if last:
            laps.report(observer, depth)
            break
        spawned = []
        for code, coefficient, direction, side in (
            (REFLECTED, secondary.w_r, secondary.reflected, 1),
            (REFRACTED, secondary.w_t, secondary.refracted, -1),
        ):
            spawn = np.nonzero((coefficient > 0) & ((w * coefficient[:, None]).max(axis=1) >= min_weight))[0]
            if spawn.size == 0:
                continue
            stacks = take_rows(hit_rays.media, spawn)
            if code == REFRACTED:
                stacks = media.refracted_media(stacks, material[spawn], entering[spawn])
            directions = take_rows(direction, spawn)
            spawned.append(
                Rays(
                    origin=offset_origins(
                        take_rows(points, spawn), take_rows(facing, spawn), np.full(spawn.size, side, dtype), error[spawn]
                    ),
                    direction=directions,
                    weight=take_rows(w, spawn) * coefficient[spawn, None],
                    sample=hit_rays.sample[spawn],
                    cone=widths[spawn],
                    id=np.arange(next_id, next_id + spawn.size),
                    parent=hit_rays.id[spawn],
                    kind=np.full(spawn.size, code),
                    attenuation=coefficient[spawn],
                    leaving=hit_subset.primitive[spawn],
                    inward=dot(directions, take_rows(outward, spawn)) < 0,
                    media=stacks,
                )
            )
            next_id += spawn.size
        if not spawned:
            laps.lap("spawn")
            laps.report(observer, depth)
            break
        traced += sum(part.size for part in spawned)
        _check_budget(scene, traced, samples, depth + 1)
        rays = Rays.concatenate(spawned)
        laps.lap("spawn")
        laps.report(observer, depth)
    return radiance


class _Laps:
    """Wall-clock seconds of one generation's phases (:data:`whitted.tracer.observers.PHASES`), one clock read per phase."""

    def __init__(self):
        self.seconds: dict[str, float] = {}
        self._started = self._last = time.perf_counter()

    def lap(self, phase: str) -> float:
        """End ``phase`` now; its seconds."""
        now = time.perf_counter()
        self.seconds[phase] = now - self._last
        self._last = now
        return self.seconds[phase]

    def report(self, observer: TraceObserver, depth: int) -> None:
        observer.phases_timed(depth, self.seconds)
        observer.generation_done(depth, self._last - self._started)


def _seamless(secondary: Secondary, through: np.ndarray, d: np.ndarray) -> Secondary:
    """``secondary`` where hits ``through`` (``(N,)`` bool) are no surface: the ray goes on, unbent, at weight 1."""
    keep = ~through
    return Secondary(
        w_r=np.where(keep, secondary.w_r, 0),
        w_t=np.where(keep, secondary.w_t, 1),
        reflected=secondary.reflected,
        refracted=np.where(keep[:, None], secondary.refracted, d),
        fresnel=np.where(keep, secondary.fresnel, 0),
        total_internal=secondary.total_internal & keep,
    )


def _surface_coefficients(scene, material, hits, points, normals, directions, widths):
    """``(od, ks, kr)`` of an untextured scene: ``None`` each, i.e. the material's own values.

    The stand-in for :func:`whitted.tracer.surface.textured_coefficients`
    (same arguments), chosen once per trace so the loop does not branch.
    """
    return None, None, None
