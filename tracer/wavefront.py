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

from .intersect import csg_span_records, first_blockers, hit_materials, nearest_hits, surface_geometry
from .optics import dot, reflect, refract, schlick
from .raytree import PRIMARY, REFLECTED, REFRACTED, RayTreeRecorder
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


def trace(
    scene: RenderScene,
    origins: np.ndarray,
    directions: np.ndarray,
    stats: dict | None = None,
    recorder: RayTreeRecorder | None = None,
) -> np.ndarray:
    """Radiance ``(N, 3)`` (linear RGB) carried back along N primary rays.

    ``stats`` (optional) receives ray counts per kind (``primary``,
    ``reflected``, ``refracted``, ``shadow``), the number of total internal
    reflections, and seconds per kind and per generation. ``recorder``
    (optional) receives every ray, hit and shadow ray of the trace (the
    process simulation); recording changes no value that is computed.
    """
    stats = {} if stats is None else stats
    dtype = scene.dtype
    n = origins.shape[0]
    radiance = np.zeros((n, 3), dtype=dtype)
    sample = np.arange(n)
    weight = np.ones((n, 3), dtype=dtype)
    kind_counts = {"primary": n}
    textured = scene.textures is not None
    if textured:
        cone = np.full(n, scene.cone_width, dtype=dtype)  # ray-cone width at each ray's origin
    if recorder is not None:
        ids = recorder.new_ids(n)
        parent = np.full(n, -1)
        kind = np.full(n, PRIMARY)
        attenuation = np.ones(n)
    max_depth = scene.settings.max_depth
    for depth in range(1, max_depth + 1):
        started = time.perf_counter()
        for name, count in kind_counts.items():
            stats[name] = stats.get(name, 0) + count
        hits = nearest_hits(scene, origins, directions)
        _time_kinds(stats, kind_counts, time.perf_counter() - started)
        if recorder is not None:
            recorder.rays(
                ids=ids, root=sample, parent=parent, kind=kind, depth=np.full(len(ids), depth), origin=origins,
                direction=directions, weight=attenuation, t=hits.t, primitive=hits.primitive,
            )
        missed = ~hits.hit
        if np.any(missed):
            _accumulate(radiance, sample[missed], weight[missed] * scene.background[None, :])
        keep = np.nonzero(hits.hit)[0]
        if keep.size == 0:
            _time_generation(stats, depth, started)
            break
        o, d, w, s = origins[keep], directions[keep], weight[keep], sample[keep]
        hit_subset = hits.subset(keep)
        points, outward = surface_geometry(scene, o, d, hit_subset)
        cos_outward = dot(d, outward)
        entering = cos_outward < 0
        facing = np.where(entering[:, None], outward, -outward)
        material = hit_materials(scene, hit_subset)
        od = ks = kr = None
        if textured:
            widths = footprint_widths(scene, cone[keep], hit_subset.t)
            od, ks, kr = textured_coefficients(scene, material, hit_subset, points, outward, d, widths)
        shadow_log = [] if recorder is not None else None
        local = local_illumination(scene, points, facing, -d, material, o, stats, shadow_log, od, ks)
        _accumulate(radiance, s, w * local)
        last = depth == max_depth or not (scene.any_reflection or scene.any_refraction)
        secondary = None if last else secondary_weights(scene, material, d, facing, entering, kr)
        if recorder is not None:
            _record_hits(recorder, scene, ids[keep], points, outward, entering, material, local, secondary, shadow_log)
            for row, record in csg_span_records(scene, o, d, hit_subset).items():
                recorder.csg(int(ids[keep][row]), record)
        if last:
            _time_generation(stats, depth, started)
            break
        stats["total_internal_reflections"] = stats.get("total_internal_reflections", 0) + int(secondary.total_internal.sum())
        next_o, next_d, next_w, next_s, next_meta, next_cone = [], [], [], [], [], []
        kind_counts = {}
        for name, code, coefficient, direction, side in (
            ("reflected", REFLECTED, secondary.w_r, secondary.reflected, 1),
            ("refracted", REFRACTED, secondary.w_t, secondary.refracted, -1),
        ):
            spawn = np.nonzero(coefficient > 0)[0]
            if spawn.size == 0:
                continue
            next_o.append(offset_origins(points[spawn], facing[spawn], np.full(spawn.size, side, dtype), o[spawn], scene))
            next_d.append(direction[spawn])
            next_w.append(w[spawn] * coefficient[spawn, None])
            next_s.append(s[spawn])
            if textured:
                next_cone.append(widths[spawn])
            kind_counts[name] = int(spawn.size)
            if recorder is not None:
                next_meta.append((ids[keep][spawn], np.full(spawn.size, code), coefficient[spawn]))
        _time_generation(stats, depth, started)
        if not next_o:
            break
        origins = np.concatenate(next_o)
        directions = np.concatenate(next_d)
        weight = np.concatenate(next_w)
        sample = np.concatenate(next_s)
        if textured:
            cone = np.concatenate(next_cone)
        if recorder is not None:
            parent = np.concatenate([m[0] for m in next_meta])
            kind = np.concatenate([m[1] for m in next_meta])
            attenuation = np.concatenate([m[2] for m in next_meta])
            ids = recorder.new_ids(len(parent))
    return radiance


def _record_hits(recorder, scene, ids, points, outward, entering, material, local, secondary, shadow_log) -> None:
    """Hand one generation's hits and shadow rays to the recorder."""
    zeros = np.zeros(len(ids))
    recorder.hits(
        ids=ids, point=points, normal=outward, entering=entering, material=material, local=local,
        fresnel=zeros if secondary is None else secondary.fresnel,
        total_internal=np.zeros(len(ids), bool) if secondary is None else secondary.total_internal,
    )
    for entry in shadow_log:
        blocker, blocker_t = first_blockers(scene, entry["origin"], entry["direction"], entry["length"])
        recorder.shadows(
            ray=ids[entry["rows"]], light=np.full(len(entry["rows"]), entry["light"]), origin=entry["origin"],
            direction=entry["direction"], length=entry["length"], transmittance=entry["transmittance"],
            blocker=blocker, blocker_t=blocker_t,
        )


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
