"""Local illumination with shadow rays (see ``docs/illumination.md``).

For a hit with facing normal N, view direction V (towards the ray's origin)
and material (ka, kd, Od, ks, n)::

    I_local = ka Ia Od + sum_l S_l Il_l (kd Od max(0, N.L) + ks max(0, R.V)^n)

where R is L mirrored about N and S_l the shadow factor of light l: the
transmittance of the segment from the point to the light (``opaque`` rule: 0
if anything is in the way; ``transmissive``: kt for every surface crossed).
"""

from __future__ import annotations

import time

import numpy as np

from .intersect import Leaving, segment_crossings
from .lights import LIGHTS
from .observers import NO_OBSERVER, ShadowRays, TraceObserver
from .optics import dot
from .rays import take_rows
from .scene import RenderScene


def offset_origins(points: np.ndarray, normals: np.ndarray, side: np.ndarray, error: np.ndarray) -> np.ndarray:
    """New ray origins ``(N, 3)``: ``points`` moved along ``side * normals`` by twice their error bound ``error`` ``(N,)``.

    ``error`` comes from each kind's ``point_error``: zero for kinds whose
    rays skip the surface they leave (spheres, ellipsoids, planes; see
    :class:`whitted.tracer.shapes.base.Leaving`), so those rays start exactly
    on the surface; a rounding-error bound for CSG solids, where a ray may
    meet its own solid again. The factor 2 also covers the rounding of the
    intersection arithmetic at the new origin.
    """
    return points + (2 * side * error)[:, None] * normals


def transmittance(
    scene: RenderScene, origins: np.ndarray, directions: np.ndarray, t_max: np.ndarray, leaving: Leaving | None = None
) -> np.ndarray:
    """Fraction of light that passes each segment ``o + t d``, ``0 < t < t_max``: ``(N,)``.

    ``opaque`` rule: 0 if any surface is crossed. ``transmissive`` rule: a
    factor kt for every surface crossed, so a glass sphere and a glass box
    made of planes (two surfaces each along a segment through them) dim the
    light alike. ``leaving`` names the surface each segment starts on.
    """
    passed = np.ones(origins.shape[0], dtype=scene.dtype)
    for crossings in segment_crossings(scene, origins, directions, t_max, leaving):
        if not scene.transmissive_shadows:
            passed = np.where(crossings.count.any(axis=1), 0, passed)
            continue
        kt = scene.materials.kt[crossings.material]
        passed = passed * np.prod(kt**crossings.count, axis=1)
    return passed


def local_illumination(
    scene: RenderScene,
    points: np.ndarray,
    normals: np.ndarray,
    view: np.ndarray,
    material: np.ndarray,
    leaving: Leaving | None = None,
    point_error: np.ndarray | None = None,
    od: np.ndarray | None = None,
    ks: np.ndarray | None = None,
    observer: TraceObserver = NO_OBSERVER,
    unlit: np.ndarray | None = None,
) -> np.ndarray:
    """Ambient, diffuse and specular light at each hit, shadows included: ``(N, 3)``.

    ``normals`` face the viewer (``N . V >= 0``); ``material`` indexes the
    material table; ``leaving`` names the surface of each hit (its global
    primitive id, and ``inward`` where ``normals`` face into the primitive)
    and ``point_error`` ``(N,)`` the hit points' error bound, for where the
    shadow rays start (:func:`offset_origins`); ``None`` for points on no
    surface. ``od`` and ``ks`` replace the material's
    values per hit where textures feed them. Each light's shadow rays go to
    ``observer.shadow_rays`` as they are traced (rows of the hits, origins,
    directions, lengths, and the transmittance used). ``unlit`` ``(N,)`` bool
    marks hits that are no surface (between two solids of one material,
    :func:`whitted.tracer.media.seamless`): they get no light at all.
    """
    m = scene.materials
    od = m.diffuse_color[material] if od is None else od
    color = m.ka[material][:, None] * scene.ambient[None, :] * od
    if unlit is not None:
        color[unlit] = 0
    lights = scene.lights
    if lights is None:
        return color
    kd_od = m.kd[material][:, None] * od
    ks = m.ks[material] if ks is None else ks
    exponent = m.specular_exponent[material]
    for light in range(len(lights.color)):
        kind = LIGHTS[int(lights.kind[light])]
        direction, distance = kind.towards(lights, light, points)
        n_dot_l = dot(normals, direction)
        lit = np.nonzero((n_dot_l > 0) if unlit is None else (n_dot_l > 0) & ~unlit)[0]
        if lit.size == 0:
            continue
        # The lit hits' rows, gathered once for the shadow rays and the terms below.
        at, normal, towards_light, nl = take_rows(points, lit), take_rows(normals, lit), take_rows(direction, lit), n_dot_l[lit]
        start = at if point_error is None else offset_origins(at, normal, 1, point_error[lit])
        starts_on = None if leaving is None else Leaving(leaving.primitive[lit], leaving.inward[lit])
        t_max = kind.shadow_length(lights, light, start, distance[lit])
        started = time.perf_counter()
        shadow = transmittance(scene, start, towards_light, t_max, starts_on)
        observer.shadow_rays(
            ShadowRays(
                rows=lit, light=light, origin=start, direction=towards_light, length=t_max, transmittance=shadow,
                leaving=starts_on,
            ),
            time.perf_counter() - started,
        )
        mirrored = 2 * nl[:, None] * normal - towards_light
        r_dot_v = np.maximum(dot(mirrored, take_rows(view, lit)), 0)
        highlight = ks[lit] * r_dot_v ** exponent[lit]
        contribution = take_rows(kd_od, lit) * nl[:, None] + highlight[:, None]
        arriving = kind.intensity(lights, light, at, towards_light)
        color[lit] += (shadow[:, None] * arriving) * contribution
    return color
