"""The recursive ray tracer as a wavefront: one generation of rays at a time.

Whitted's recursion ``I = I_local + w_r I_r + w_t I_t`` is unrolled: every
ray carries the product of the attenuations on its path from the eye (its
*weight*), adds ``weight * I_local`` (or ``weight * background`` if it
escapes) to the sample it descends from, and spawns the next generation with
``weight * w_r`` and ``weight * w_t``. Depth 1 is the primary generation; rays
are spawned only while ``depth < max_depth``. See ``docs/illumination.md``.

Energy at a dielectric (weights of the reflected and refracted rays):

* ``fresnel = none``: ``w_r = kr``, ``w_t = kt``;
* ``fresnel = schlick``: ``w_r = kr + kt F``, ``w_t = kt (1 - F)``;
* total internal reflection (either mode): ``w_r = kr + kt``, ``w_t = 0``;
  the transmitted share is reflected, not lost.
"""

from __future__ import annotations

import time
from typing import NamedTuple

import numpy as np

from .intersect import Leaving, hit_materials, nearest_hits, point_errors, surface_geometry
from .observers import NO_OBSERVER, Shading, TraceObserver
from .optics import dot, reflect, refract, schlick
from .rays import REFLECTED, REFRACTED, Rays
from .scene import RenderScene
from .shading import local_illumination, offset_origins
from .surface import footprint_widths, textured_coefficients


def _accumulate(radiance: np.ndarray, sample: np.ndarray, values: np.ndarray) -> None:
    """``radiance[sample] += values`` with repeated indices summed (bincount, per channel)."""
    for channel in range(3):
        radiance[:, channel] += np.bincount(sample, weights=values[:, channel], minlength=radiance.shape[0]).astype(
            radiance.dtype, copy=False
        )


class Secondary(NamedTuple):
    """What leaves a hit besides shadow rays."""

    w_r: np.ndarray  # (N,) weight of the reflected ray
    w_t: np.ndarray  # (N,) weight of the refracted ray
    reflected: np.ndarray  # (N, 3) direction
    refracted: np.ndarray | None  # (N, 3) direction (zero under total internal reflection)
    fresnel: np.ndarray  # (N,) F: 0 without Fresnel, 1 under total internal reflection
    total_internal: np.ndarray  # (N,) bool, at a transmissive surface


def secondary_weights(scene: RenderScene, material: np.ndarray, d: np.ndarray, normal: np.ndarray, entering, kr=None) -> Secondary:
    """Weights and directions of the reflected and refracted rays at each hit.

    ``normal`` is the facing normal (``d . normal <= 0``); ``entering`` marks
    rays that cross into the material (outside -> inside).
    """
    m = scene.materials
    kr = m.kr[material] if kr is None else kr
    kt = m.kt[material]
    reflected = reflect(d, normal)
    if not scene.any_refraction:
        none = np.zeros_like(kr)
        return Secondary(kr, none, reflected, None, none, np.zeros(kr.shape, dtype=bool))
    ior = m.ior[material]
    n1 = np.where(entering, 1, ior)
    n2 = np.where(entering, ior, 1)
    refracted, total, cos_t = refract(d, normal, n1 / n2)
    fresnel = schlick(np.clip(-dot(d, normal), 0, 1), cos_t, n1, n2)
    fresnel = np.where(m.schlick[material], fresnel, 0)
    fresnel = np.where(total, 1, fresnel)
    w_r = kr + kt * fresnel
    w_t = kt * (1 - fresnel)
    return Secondary(w_r, w_t, reflected, refracted, fresnel, total & (kt > 0))


def trace(scene: RenderScene, origins: np.ndarray, directions: np.ndarray, observer: TraceObserver = NO_OBSERVER) -> np.ndarray:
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
    for depth in range(1, max_depth + 1):
        started = time.perf_counter()
        hits = nearest_hits(scene, rays.origin, rays.direction, Leaving(rays.leaving, rays.inward))
        observer.intersected(depth, rays, hits, time.perf_counter() - started)
        missed = ~hits.hit
        if np.any(missed):
            _accumulate(radiance, rays.sample[missed], rays.weight[missed] * scene.background[None, :])
        keep = np.nonzero(hits.hit)[0]
        if keep.size == 0:
            observer.generation_done(depth, time.perf_counter() - started)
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
        local = local_illumination(scene, points, facing, -d, material, surface, error, od=od, ks=ks, observer=observer)
        _accumulate(radiance, hit_rays.sample, w * local)
        last = depth == max_depth or not (scene.any_reflection or scene.any_refraction)
        secondary = None if last else secondary_weights(scene, material, d, facing, entering, kr)
        observer.shaded(
            hit_rays, hit_subset,
            Shading(
                point=points, normal=outward, entering=entering, material=material, local=local,
                fresnel=None if last else secondary.fresnel, total_internal=None if last else secondary.total_internal,
            ),
        )
        if last:
            observer.generation_done(depth, time.perf_counter() - started)
            break
        spawned = []
        for code, coefficient, direction, side in (
            (REFLECTED, secondary.w_r, secondary.reflected, 1),
            (REFRACTED, secondary.w_t, secondary.refracted, -1),
        ):
            spawn = np.nonzero(coefficient > 0)[0]
            if spawn.size == 0:
                continue
            directions = direction[spawn]
            spawned.append(
                Rays(
                    origin=offset_origins(points[spawn], facing[spawn], np.full(spawn.size, side, dtype), error[spawn]),
                    direction=directions,
                    weight=w[spawn] * coefficient[spawn, None],
                    sample=hit_rays.sample[spawn],
                    cone=widths[spawn],
                    id=np.arange(next_id, next_id + spawn.size),
                    parent=hit_rays.id[spawn],
                    kind=np.full(spawn.size, code),
                    attenuation=coefficient[spawn],
                    leaving=hit_subset.primitive[spawn],
                    inward=dot(directions, outward[spawn]) < 0,
                )
            )
            next_id += spawn.size
        observer.generation_done(depth, time.perf_counter() - started)
        if not spawned:
            break
        rays = Rays.concatenate(spawned)
    return radiance


def _surface_coefficients(scene, material, hits, points, normals, directions, widths):
    """``(od, ks, kr)`` of an untextured scene: ``None`` each, i.e. the material's own values.

    The stand-in for :func:`whitted.tracer.surface.textured_coefficients`
    (same arguments), chosen once per trace so the loop does not branch.
    """
    return None, None, None
