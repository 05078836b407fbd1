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

import numpy as np

from .intersect import nearest_hits, surface_geometry
from .optics import dot, reflect, refract, schlick
from .scene import RenderScene
from .shading import local_illumination, offset_origins


def _accumulate(radiance: np.ndarray, sample: np.ndarray, values: np.ndarray) -> None:
    """``radiance[sample] += values`` with repeated indices summed (bincount, per channel)."""
    for channel in range(3):
        radiance[:, channel] += np.bincount(sample, weights=values[:, channel], minlength=radiance.shape[0]).astype(
            radiance.dtype, copy=False
        )


def secondary_weights(scene: RenderScene, material: np.ndarray, d: np.ndarray, normal: np.ndarray, entering):
    """Weights and directions of the reflected and refracted rays at each hit.

    ``normal`` is the facing normal (``d . normal <= 0``); ``entering`` marks
    rays that cross into the material (outside -> inside). Returns
    ``(w_r, w_t, reflected, refracted, total)``, ``total`` marking total
    internal reflection at a transmissive surface.
    """
    m = scene.materials
    kr = m.kr[material]
    kt = m.kt[material]
    reflected = reflect(d, normal)
    if not scene.any_refraction:
        return kr, np.zeros_like(kt), reflected, None, np.zeros(kr.shape, dtype=bool)
    ior = m.ior[material]
    n1 = np.where(entering, 1, ior)
    n2 = np.where(entering, ior, 1)
    refracted, total, cos_t = refract(d, normal, n1 / n2)
    fresnel = schlick(np.clip(-dot(d, normal), 0, 1), cos_t, n1, n2)
    fresnel = np.where(m.schlick[material], fresnel, 0)
    fresnel = np.where(total, 1, fresnel)
    w_r = kr + kt * fresnel
    w_t = kt * (1 - fresnel)
    return w_r, w_t, reflected, refracted, total & (kt > 0)


def trace(scene: RenderScene, origins: np.ndarray, directions: np.ndarray, stats: dict | None = None) -> np.ndarray:
    """Radiance ``(N, 3)`` (linear RGB) carried back along N primary rays.

    ``stats`` (optional) receives ray counts per kind (``primary``,
    ``reflected``, ``refracted``, ``shadow``), the number of total internal
    reflections, and seconds per kind and per generation.
    """
    stats = {} if stats is None else stats
    dtype = scene.dtype
    n = origins.shape[0]
    radiance = np.zeros((n, 3), dtype=dtype)
    sample = np.arange(n)
    weight = np.ones((n, 3), dtype=dtype)
    kind_counts = {"primary": n}
    max_depth = scene.settings.max_depth
    for depth in range(1, max_depth + 1):
        started = time.perf_counter()
        for kind, count in kind_counts.items():
            stats[kind] = stats.get(kind, 0) + count
        hits = nearest_hits(scene, origins, directions)
        _time_kinds(stats, kind_counts, time.perf_counter() - started)
        missed = ~hits.hit
        if np.any(missed):
            _accumulate(radiance, sample[missed], weight[missed] * scene.background[None, :])
        keep = np.nonzero(hits.hit)[0]
        if keep.size == 0:
            _time_generation(stats, depth, started)
            break
        o, d, w, s = origins[keep], directions[keep], weight[keep], sample[keep]
        hit_subset = type(hits)(hits.t[keep], hits.primitive[keep])
        points, outward = surface_geometry(scene, o, d, hit_subset)
        cos_outward = dot(d, outward)
        entering = cos_outward < 0
        facing = np.where(entering[:, None], outward, -outward)
        material = scene.primitive_material[hit_subset.primitive]
        local = local_illumination(scene, points, facing, -d, material, o, stats)
        _accumulate(radiance, s, w * local)
        if depth == max_depth or not (scene.any_reflection or scene.any_refraction):
            _time_generation(stats, depth, started)
            break
        w_r, w_t, reflected, refracted, total = secondary_weights(scene, material, d, facing, entering)
        stats["total_internal_reflections"] = stats.get("total_internal_reflections", 0) + int(total.sum())
        next_o, next_d, next_w, next_s = [], [], [], []
        kind_counts = {}
        spawn_r = np.nonzero(w_r > 0)[0]
        if spawn_r.size:
            next_o.append(offset_origins(points[spawn_r], facing[spawn_r], np.ones(spawn_r.size, dtype), o[spawn_r], scene))
            next_d.append(reflected[spawn_r])
            next_w.append(w[spawn_r] * w_r[spawn_r, None])
            next_s.append(s[spawn_r])
            kind_counts["reflected"] = int(spawn_r.size)
        spawn_t = np.nonzero(w_t > 0)[0]
        if spawn_t.size:
            next_o.append(
                offset_origins(points[spawn_t], facing[spawn_t], -np.ones(spawn_t.size, dtype), o[spawn_t], scene)
            )
            next_d.append(refracted[spawn_t])
            next_w.append(w[spawn_t] * w_t[spawn_t, None])
            next_s.append(s[spawn_t])
            kind_counts["refracted"] = int(spawn_t.size)
        _time_generation(stats, depth, started)
        if not next_o:
            break
        origins = np.concatenate(next_o)
        directions = np.concatenate(next_d)
        weight = np.concatenate(next_w)
        sample = np.concatenate(next_s)
    return radiance


def _time_kinds(stats: dict, kind_counts: dict, seconds: float) -> None:
    """Split the intersection time of one generation over its ray kinds by ray count.

    Reflected and refracted rays of a generation share one intersection call
    with the same cost per ray, so the split by count is exact up to noise.
    """
    total = sum(kind_counts.values())
    by_kind = stats.setdefault("seconds_by_kind", {})
    for kind, count in kind_counts.items():
        by_kind[kind] = by_kind.get(kind, 0.0) + seconds * count / total


def _time_generation(stats: dict, depth: int, started: float) -> None:
    seconds = stats.setdefault("seconds_per_generation", {})
    seconds[depth] = seconds.get(depth, 0.0) + time.perf_counter() - started
