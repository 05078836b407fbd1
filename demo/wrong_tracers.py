"""Deliberately wrong tracers: whitted's own functions, patched one student bug at a time.

Each wrong function wraps the original it replaces (kept here at import) and
makes one mistake students make. :data:`BUGS` names the scene of the tree
tests, the function patched, the wrong one, and the concept and diagnosis code
the grader must report; :data:`IMAGE_BUGS` patches the image's encoding.
The tree tests apply a bug with pytest's ``monkeypatch`` (:func:`patch`), the
demo class generator (``demo/make_submissions.py``) with :func:`applied`;
so the tests and the demo class use the same bugs. The functions patched are
the NumPy engine's, so with every bug ``engine="auto"`` renders with NumPy
(:data:`ENGINE_PATCH`).
"""

from __future__ import annotations

import contextlib
import dataclasses
from unittest import mock

import numpy as np

from whitted.core import colours
from whitted.tracer import engines, optics, probe, raytree, shading, wavefront
from whitted.tracer.lights import point

_transmittance = shading.transmittance
_nearest_hits = wavefront.nearest_hits
_first_blockers = raytree.first_blockers
_refract = wavefront.refract
_secondary_weights = wavefront.secondary_weights
_trace = probe.radiance
_local_illumination = wavefront.local_illumination
_towards = point.PointLight.towards
_srgb_encode = colours.srgb_encode
_choose_engine = engines.choose_engine


def numpy_engine_only(scene, requested, samples):
    """The functions patched are the NumPy engine's: while a bug is applied, ``engine="auto"`` renders with NumPy,
    as the compiled engine (the right physics, in C++) would not show the bug."""
    return _choose_engine(scene, "numpy" if requested == "auto" else requested, samples)


ENGINE_PATCH = ("whitted.tracer.renderer.choose_engine", numpy_engine_only)
"""Applied with every bug (:func:`patch`, :func:`applied`)."""


def shadows_meet_their_own_surface(scene, origins, directions, t_max, leaving=None):
    """Shadow rays start on the surface and may meet it again at t ~ 0: no self-intersection handling."""
    return _transmittance(scene, origins, directions, t_max, None)


def blockers_of_a_tracer_without_self_intersection_handling(scene, origins, directions, t_max, leaving=None):
    """What that tracer's tree records as the blocker: its own surface, at t ~ 0."""
    return _first_blockers(scene, origins, directions, t_max, None)


def rays_meet_their_own_surface(scene, origins, directions, leaving=None):
    """Secondary rays start on the surface and may meet it again at t ~ 0."""
    return _nearest_hits(scene, origins, directions, None)


def exit_with_entry_ratio(d, n, eta):
    """Leaving a material, the entering ratio 1/ior is used: the ray bends towards the normal."""
    return _refract(d, n, np.where(eta > 1, 1 / eta, eta))


def _clipped_refraction(d, n, eta):
    cos_i = np.clip(-optics.dot(d, n), 0, 1)
    cos_t = np.sqrt(np.maximum(1 - eta * eta * (1 - cos_i * cos_i), 0))
    return optics.normalize(eta[:, None] * d + (eta * cos_i - cos_t)[:, None] * n)


def refracts_beyond_critical(scene, material, d, normal, entering, kr=None, n1=None, n2=None):
    """No total internal reflection: beyond the critical angle the ray is refracted anyway, with kt."""
    s = _secondary_weights(scene, material, d, normal, entering, kr, n1, n2)
    if s.refracted is None:
        return s
    m = scene.materials
    total = s.total_internal
    ior = m.ior[material]
    eta = (np.where(entering, 1, ior) if n1 is None else n1) / (np.where(entering, ior, 1) if n2 is None else n2)
    return s._replace(
        w_r=np.where(total, m.kr[material] if kr is None else kr, s.w_r),
        w_t=np.where(total, m.kt[material], s.w_t),
        refracted=np.where(total[:, None], _clipped_refraction(d, normal, eta), s.refracted),
        fresnel=np.where(total, 0, s.fresnel),
        total_internal=np.zeros_like(total),
    )


def reflection_weight_one(*args, **kwargs):
    """The reflected colour is added without kr."""
    s = _secondary_weights(*args, **kwargs)
    return s._replace(w_r=np.where(s.w_r > 0, 1.0, 0.0))


def depth_shifted(by):
    """The depth test off by ``by`` generations (a wrong ``probe.radiance``), never below 1.

    Even a tracer that stops one level short still casts its eye rays: at
    depth 1 the shallow one is right by accident.
    """

    def radiance(scene, *args, **kwargs):
        settings = scene.settings.replace(max_depth=max(1, scene.settings.max_depth + by))
        return _trace(dataclasses.replace(scene, settings=settings), *args, **kwargs)

    radiance.__name__ = f"depth_shifted_by_{by:+d}"
    return radiance


def first_light_only(scene, *args, **kwargs):
    """Every light but the first is forgotten."""
    lights = scene.lights
    first = dataclasses.replace(lights, **{f.name: getattr(lights, f.name)[:1] for f in dataclasses.fields(lights)})
    return _local_illumination(dataclasses.replace(scene, lights=first), *args, **kwargs)


def away_from_light(self, lights, light, points):
    """L = P - light instead of light - P."""
    direction, distance = _towards(self, lights, light, points)
    return -direction, distance


def no_shadows(scene, origins, directions, t_max, leaving=None):
    """No shadow test at all: every light reaches every point (transmittance 1)."""
    return np.ones(origins.shape[0], dtype=scene.dtype)


def srgb_twice(linear):
    """The sRGB curve applied to already encoded values: a washed-out image. Shape and range as ``srgb_encode``."""
    return _srgb_encode(_srgb_encode(linear))


def srgb_missing(linear):
    """Linear values written as if encoded (clipped to [0, 1]): a dark image."""
    return np.clip(np.asarray(linear, dtype=np.float64), 0.0, 1.0)


ALSO_PATCHED = {
    # A tracer's bug shows in its image and in the tree it writes: patch both places it acts.
    shadows_meet_their_own_surface: [("whitted.tracer.raytree.first_blockers", blockers_of_a_tracer_without_self_intersection_handling)],
}

BUGS = [
    # (scene of the tree tests, function patched, wrong function, concept, diagnosis code)
    ("whitted_1980", "whitted.tracer.shading.transmittance", shadows_meet_their_own_surface, "shadows", "self-intersection"),
    ("whitted_1980", "whitted.tracer.wavefront.nearest_hits", rays_meet_their_own_surface, "reflection", "self-intersection"),
    ("whitted_1980", "whitted.tracer.wavefront.refract", exit_with_entry_ratio, "refraction", "refraction-exit"),
    ("refraction", "whitted.tracer.wavefront.secondary_weights", refracts_beyond_critical, "refraction", "no-total-internal-reflection"),
    ("whitted_1980", "whitted.tracer.wavefront.secondary_weights", reflection_weight_one, "reflection", "reflection-unweighted"),
    ("whitted_1980", "whitted.tracer.probe.radiance", depth_shifted(+1), "depth", "depth-off-by-one"),
    ("refraction", "whitted.tracer.probe.radiance", depth_shifted(-1), "depth", "depth-off-by-one"),
    ("whitted_1980", "whitted.tracer.wavefront.local_illumination", first_light_only, "shadows", "missing-shadow-rays"),
    ("whitted_1980", "whitted.tracer.lights.point.PointLight.towards", away_from_light, "shadows", "light-direction"),
]

IMAGE_BUGS = [
    # (function patched, wrong function, concept, diagnosis code): the PNG encoder's curve
    ("whitted.core.image_io.srgb_encode", srgb_twice, "encoding", "encoding"),
    ("whitted.core.image_io.srgb_encode", srgb_missing, "encoding", "encoding"),
]


def patch(monkeypatch, target: str, wrong) -> None:
    """Apply one bug with pytest's ``monkeypatch`` (undone with the test or ``monkeypatch.undo()``)."""
    monkeypatch.setattr(target, wrong)
    for other_target, other in [*ALSO_PATCHED.get(wrong, []), ENGINE_PATCH]:
        monkeypatch.setattr(other_target, other)


@contextlib.contextmanager
def applied(target: str, wrong):
    """Apply one bug for the ``with`` block: ``target`` (a dotted name) replaced by ``wrong``, and its companions."""
    with contextlib.ExitStack() as stack:
        for name, function in [(target, wrong), *ALSO_PATCHED.get(wrong, []), ENGINE_PATCH]:
            stack.enter_context(mock.patch(name, function))
        yield
