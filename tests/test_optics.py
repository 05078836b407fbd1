"""Reflection, refraction, total internal reflection and Fresnel weights."""

import numpy as np
import pytest

from whitted.tracer.optics import reflect, refract, schlick
from whitted.tracer.scene import build_render_scene
from whitted.tracer.wavefront import secondary_weights

from conftest import make_ir


def unit(*v):
    v = np.array([v], dtype=np.float64)
    return v / np.linalg.norm(v)


def test_reflect_45_degrees():
    r = reflect(unit(1, -1, 0), unit(0, 1, 0))
    np.testing.assert_allclose(r, unit(1, 1, 0))


def test_refract_into_glass_obeys_snell():
    d = unit(1, -1, 0)  # 45 degrees from the normal
    t, total, cos_t = refract(d, unit(0, 1, 0), np.array([1 / 1.5]))
    assert not total[0]
    sin_t = np.sin(np.radians(45)) / 1.5
    np.testing.assert_allclose(t[0], (sin_t, -np.sqrt(1 - sin_t**2), 0), atol=1e-12)
    assert cos_t[0] == pytest.approx(np.sqrt(1 - sin_t**2))


def test_normal_incidence_goes_straight_through():
    t, total, _ = refract(unit(0, -1, 0), unit(0, 1, 0), np.array([1 / 1.5]))
    np.testing.assert_allclose(t[0], (0, -1, 0))


CRITICAL = np.degrees(np.arcsin(1 / 1.5))  # 41.81 degrees for glass to air


@pytest.mark.parametrize("angle, expect_total", [(CRITICAL - 0.01, False), (CRITICAL + 1e-6, True), (60.0, True), (89.9, True)])
def test_total_internal_reflection_at_and_beyond_the_critical_angle(angle, expect_total):
    a = np.radians(angle)
    d = unit(np.sin(a), -np.cos(a), 0)  # inside glass, heading for the glass-air surface
    t, total, _ = refract(d, unit(0, 1, 0), np.array([1.5]))
    assert total[0] == expect_total
    if expect_total:
        np.testing.assert_array_equal(t[0], 0)
    else:
        assert t[0, 1] < 0 and abs(t[0, 0]) > abs(d[0, 0])  # bent away from the normal


def test_schlick_limits():
    one = np.ones(1)
    assert schlick(one, one, one, 1.5 * one)[0] == pytest.approx(0.04)  # normal incidence
    assert schlick(np.zeros(1), one, one, 1.5 * one)[0] == pytest.approx(1.0)  # grazing


def weights(fresnel, d, normal, entering, kr=0.1, kt=0.8):
    ir = make_ir(spheres=[((0, 0, 0), 1, 0)], materials=[dict(kr=kr, kt=kt, fresnel=fresnel)], max_depth=3)
    scene = build_render_scene(ir)
    out = secondary_weights(scene, np.zeros(1, np.int64), d, normal, np.array([entering]))
    return out.w_r[0], out.w_t[0]


def test_constant_weights_without_fresnel():
    assert weights(0, unit(1, -1, 0), unit(0, 1, 0), True) == pytest.approx((0.1, 0.8))


def test_schlick_splits_kt():
    w_r, w_t = weights(1, unit(0, -1, 0), unit(0, 1, 0), True)
    assert (w_r, w_t) == pytest.approx((0.1 + 0.8 * 0.04, 0.8 * 0.96))


@pytest.mark.parametrize("fresnel", [0, 1])
def test_total_internal_reflection_sends_kt_to_the_reflected_ray(fresnel):
    a = np.radians(60)
    w_r, w_t = weights(fresnel, unit(np.sin(a), -np.cos(a), 0), unit(0, 1, 0), False)
    assert (w_r, w_t) == pytest.approx((0.9, 0.0))
