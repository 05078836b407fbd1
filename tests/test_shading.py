"""The local illumination formula and the two shadow rules, against hand-computed values."""

import numpy as np
import pytest

from whitted.tracer.scene import build_render_scene
from whitted.tracer.shading import local_illumination, transmittance

from conftest import make_ir


def shade(ir, point, normal, view):
    scene = build_render_scene(ir, camera_relative=False)
    p = np.array([point], dtype=np.float64)
    n = np.array([normal], dtype=np.float64)
    v = np.array([view], dtype=np.float64) / np.linalg.norm(view)
    return local_illumination(scene, p, n, v, np.zeros(1, np.int64))[0]


MATERIAL = dict(diffuse_color=(0.5, 0.25, 1.0), ka=0.2, kd=0.6, ks=0.3, specular_exponent=10.0)


def test_ambient_diffuse_and_specular_terms():
    light_dir = np.array([0.0, 1.0, 1.0]) / np.sqrt(2)
    ir = make_ir(
        planes=[((0, 0, 0), (5, 0, 0), (0, 0, 5), (0, 1, 0), 0)],
        lights=[("distant", light_dir, (2.0, 2.0, 2.0))],
        materials=[MATERIAL],
        ambient=(0.5, 0.5, 0.5),
    )
    view = np.array([0.0, 1.0, -1.0]) / np.sqrt(2)  # exactly the mirror direction of the light
    got = shade(ir, (0, 0, 0), (0, 1, 0), view)
    od = np.array(MATERIAL["diffuse_color"])
    n_dot_l = light_dir[1]
    expected = 0.2 * 0.5 * od + 2.0 * (0.6 * od * n_dot_l + 0.3 * 1.0**10)
    np.testing.assert_allclose(got, expected, rtol=1e-12)


def test_light_behind_the_surface_gives_ambient_only():
    ir = make_ir(
        planes=[((0, 0, 0), (5, 0, 0), (0, 0, 5), (0, 1, 0), 0)],
        lights=[("distant", (0, -1, 0), (1, 1, 1))],
        materials=[MATERIAL],
    )
    np.testing.assert_allclose(shade(ir, (0, 0, 0), (0, 1, 0), (0, 1, 0)), 0.2 * np.array(MATERIAL["diffuse_color"]))


def occluded_scene(rule):
    # Two glass spheres (kt 0.5 and 0.2) between the origin and a light at y = 10.
    return build_render_scene(
        make_ir(
            spheres=[((0, 3, 0), 1, 0), ((0, 6, 0), 1, 1)],
            lights=[("point", (0, 10, 0), (1, 1, 1))],
            materials=[dict(kt=0.5), dict(kt=0.2)],
            shadow_rule=rule,
        )
    , camera_relative=False)


def test_opaque_rule_blocks_with_any_object():
    scene = occluded_scene("opaque")
    o = np.zeros((1, 3))
    d = np.array([[0.0, 1.0, 0.0]])
    assert transmittance(scene, o, d, np.array([10.0]))[0] == 0
    assert transmittance(scene, o, d, np.array([1.9]))[0] == 1  # the segment ends before the sphere


def test_transmissive_rule_applies_kt_per_surface_crossed():
    scene = occluded_scene("transmissive")
    o = np.zeros((1, 3))
    d = np.array([[0.0, 1.0, 0.0]])
    # Through both spheres: two surfaces of each.
    assert transmittance(scene, o, d, np.array([10.0]))[0] == pytest.approx(0.5**2 * 0.2**2)
    assert transmittance(scene, o, d, np.array([4.5]))[0] == pytest.approx(0.5**2)
    # Ending inside the first sphere crosses one surface.
    assert transmittance(scene, o, d, np.array([3.0]))[0] == pytest.approx(0.5)


def test_glass_sphere_and_glass_box_cast_the_same_transmissive_shadow():
    kt = dict(kt=0.6)
    light = [("point", (0, 10, 0), (1, 1, 1))]
    box = [  # a closed 2 x 2 x 2 cube of planes around (0, 3, 0), normals outward
        ((0, 4, 0), (1, 0, 0), (0, 0, 1), (0, 1, 0), 0), ((0, 2, 0), (1, 0, 0), (0, 0, 1), (0, -1, 0), 0),
        ((1, 3, 0), (0, 1, 0), (0, 0, 1), (1, 0, 0), 0), ((-1, 3, 0), (0, 1, 0), (0, 0, 1), (-1, 0, 0), 0),
        ((0, 3, 1), (1, 0, 0), (0, 1, 0), (0, 0, 1), 0), ((0, 3, -1), (1, 0, 0), (0, 1, 0), (0, 0, -1), 0),
    ]
    sphere = build_render_scene(make_ir(spheres=[((0, 3, 0), 1, 0)], lights=light, materials=[kt], shadow_rule="transmissive"), camera_relative=False)
    cube = build_render_scene(make_ir(planes=box, lights=light, materials=[kt], shadow_rule="transmissive"), camera_relative=False)
    o, d, t = np.zeros((1, 3)), np.array([[0.0, 1.0, 0.0]]), np.array([10.0])
    assert transmittance(sphere, o, d, t)[0] == pytest.approx(transmittance(cube, o, d, t)[0]) == pytest.approx(0.36)
