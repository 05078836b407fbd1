"""Numerical stability at the extremes (docs/stability.md): each case against its reference, at small resolutions.

A case fails when more than 0.1 % of its pixels differ from the reference by
more than one 8-bit sRGB level, as in benchmarks/stability_sweep.py, whose
scenes and transforms these tests share. Every image, probe colour and
snapshot these tests make is checked for NaN and Inf where it is made
(:func:`finite`), so each test stands alone, in any order and any process.
"""

import json
import warnings

import numpy as np
import pytest

from conftest import ROOT
from whitted import SceneBuilder
from whitted.cli import main
from whitted.compiler import compile_file
from whitted.core import ir as irmod
from whitted.tracer import media
from whitted.tracer.camera import rays_through
from whitted.tracer.optics import dielectric, refract, schlick
from whitted.tracer.precision import FLOAT32_LIMIT, float32_risk
from whitted.tracer.probe import probe_ray
from whitted.tracer.scene import build_render_scene
from whitted.tracer.snapshot import write_snapshot
from whitted.tracer.wavefront import RayBudgetExceeded

import stability_sweep as sweep

W, H = 48, 36


def finite(*made: np.ndarray) -> None:
    """Every image and probe colour made here holds no NaN and no Inf."""
    for values in made:
        assert np.all(np.isfinite(values))


def finite_snapshot(path) -> None:
    """A snapshot file holds no NaN and no Infinity (JSON has neither) and parses."""
    text = path.read_text()
    assert "NaN" not in text and "Infinity" not in text
    json.loads(text)


def image(scene, precision="float64"):
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # no raw NumPy warning may reach the user
        from whitted.tracer import render

        result = render(scene, precision=precision, progress=False)
    assert not any("not finite" in w for w in result.warnings)
    finite(result.image)
    return result.image


def passes(test, reference, precision="float64"):
    return sweep.differing_fraction(image(test, precision), image(reference)) <= sweep.FAIL_FRACTION


@pytest.fixture(scope="module")
def showcase():
    return sweep.load("whitted_1980", W, H)


@pytest.fixture(scope="module")
def refraction():
    return sweep.load("refraction", W, H)


# --------------------------------------------------------------------------- scale and translation


@pytest.mark.parametrize("scale", [1e-150, 1e-6, 1e-3, 1e3, 1e9, 1e150])
def test_uniform_scale_leaves_the_image_unchanged(showcase, scale):
    assert passes(sweep.transformed(showcase, scale), showcase)


@pytest.mark.parametrize("offset", [1e4, 1e6, 1e8])
def test_translation_leaves_the_image_unchanged_in_float64(showcase, refraction, offset):
    for scene in (showcase, refraction):
        assert passes(sweep.transformed(scene, 1.0, (offset, offset, offset)), scene)


@pytest.mark.parametrize("offset", [0.0, 10.0, 1e4, 1e8])
def test_float32_renders_moved_scenes_like_float64_at_the_origin(showcase, refraction, offset):
    for scene in (showcase, refraction):
        assert passes(sweep.transformed(scene, 1.0, (offset, -offset, offset)), scene, "float32")


def test_float32_primary_rays_far_from_the_origin_keep_their_directions(showcase):
    scene = build_render_scene(sweep.transformed(showcase, 1.0, (1e8, 1e8, 1e8)), "float32")
    y, x = np.mgrid[0:H, 0:W]
    _, directions = rays_through(scene, x.ravel() + 0.5, y.ravel() + 0.5)
    assert len(np.unique(directions, axis=0)) == W * H


def test_a_small_camera_far_from_the_origin_renders(showcase):
    # The eye at 1e8 with a view-plane window 1e-9 from it: window - eye is below float64's rounding at 1e8.
    pixels = image(sweep.transformed(showcase, 1e-9, (1e8, 1e8, 1e8)))
    finite(pixels)  # image() checks it too: said here, as it is what this test is about
    assert pixels.shape == (H, W, 3) and np.ptp(pixels) > 0  # a picture, not one flat colour


def test_ray_trees_report_world_coordinates_far_from_the_origin(showcase, tmp_path):
    offset = np.array([1e8, -2e8, 3e8])
    moved = sweep.transformed(showcase, 1.0, offset)
    here = probe_ray(showcase, showcase.camera.eye, showcase.camera.forward)
    there = probe_ray(moved, moved.camera.eye, moved.camera.forward)
    np.testing.assert_allclose(there.tree.origin, here.tree.origin + offset, rtol=0, atol=1e-6)
    hit = np.isfinite(here.tree.point[:, 0])
    np.testing.assert_allclose(there.tree.point[hit], here.tree.point[hit] + offset, rtol=0, atol=1e-6)
    np.testing.assert_allclose(there.color, here.color, atol=1e-9)
    finite_snapshot(write_snapshot(tmp_path / "far.json", moved, [there]))


# --------------------------------------------------------------------------- self-intersection and acne


def test_a_tiny_sphere_on_a_huge_one_has_no_acne_in_float64():
    assert passes(sweep.tiny_on_huge(W, H), sweep.tiny_on_huge(W, H, huge=False))


def test_float32_warns_with_a_reason_where_its_rounding_is_large_beside_the_scene():
    from whitted.tracer import render

    result = render(sweep.tiny_on_huge(16, 12), precision="float32", progress=False)
    (advice,) = result.warnings
    assert "/Huge" in advice and "/Tiny" in advice and "float64" in advice
    assert render(sweep.tiny_on_huge(16, 12), progress=False).warnings == []  # float64: no advice


@pytest.mark.parametrize("scale", [1e-15, 1e15])
def test_float32_renders_scaled_scenes_within_its_range(showcase, scale):
    assert passes(sweep.transformed(showcase, scale), showcase, "float32")


@pytest.mark.parametrize("scale", [1e-30, 1e30])
def test_float32_warns_outside_its_range(showcase, scale):
    from whitted.tracer.precision import precision_warnings

    (advice,) = precision_warnings(sweep.transformed(showcase, scale), "float32")
    assert "float32 is advised for 1e-15 to 1e+15 only" in advice


@pytest.mark.parametrize("path", sorted((ROOT / "scenes").glob("*.usda")), ids=lambda p: p.stem)
def test_shipped_scenes_are_estimated_safe_in_float32(path):
    ratio, reason = float32_risk(sweep.load(path.stem, 8, 6))
    assert ratio <= FLOAT32_LIMIT, reason


# --------------------------------------------------------------------------- tangent rays and grazing


def test_a_ray_exactly_tangent_to_a_glass_sphere_is_not_trapped():
    tangent, outside = sweep.tangent_probe_colour(0.0), sweep.tangent_probe_colour(1e-9)
    finite(tangent, outside)
    np.testing.assert_allclose(tangent, outside, atol=1e-6)
    np.testing.assert_allclose(tangent, (0.2, 0.3, 0.8), atol=1e-6)  # the background, not black


@pytest.mark.parametrize("point", [(5, 0), (3, 4), (4, -3), (0, 5), (-3, -4)])
def test_exactly_tangent_rays_on_a_sphere_return_what_the_rays_beside_them_do(point):
    b = SceneBuilder().settings(width=4, height=3, background=(0.2, 0.3, 0.8))
    b.material("glass", **sweep.GLASS)
    b.sphere((0, 0, 0), 5.0, material="glass", name="/Ball")
    b.camera((0, 0, 20), (0, 0, 0))
    scene = b.build()
    x, y = point
    colour = probe_ray(scene, (x, y, 20.0), (0, 0, -1)).color
    beside = probe_ray(scene, (x * (1 + 1e-12), y * (1 + 1e-12), 20.0), (0, 0, -1)).color
    finite(colour, beside)
    np.testing.assert_allclose(colour, beside, atol=1e-6)


CSG_TANGENT = """#usda 1.0
def Material "Glass" (prepend apiSchemas = ["WhittedMaterialAPI"])
{{
    float whitted:ka = 0
    float whitted:kd = 0
    float whitted:kt = 1
    float whitted:ior = 1.5
    token whitted:fresnel = "schlick"
}}
def CsgBoolean "Solid" (prepend apiSchemas = ["MaterialBindingAPI"])
{{
    uniform token whitted:operation = "{operation}"
    rel material:binding = </Glass>
    def Sphere "A"
    {{
        double3 xformOp:translate = ({a}, 0, 0)
        uniform token[] xformOpOrder = ["xformOp:translate"]
    }}
    def Sphere "B"
    {{
        double3 xformOp:translate = ({b}, 0, 0)
        uniform token[] xformOpOrder = ["xformOp:translate"]
    }}
}}
def RenderSettings "R" (prepend apiSchemas = ["WhittedRenderSettingsAPI"])
{{
    color3f whitted:backgroundColor = (0.2, 0.3, 0.8)
    int2 resolution = (4, 3)
}}
"""


@pytest.mark.parametrize(
    "operation, a, b, origin, direction",
    [
        ("union", -0.5, 0.5, (0.5, 1, 5), (0, 0, -1)),  # tangent to the top of B
        ("union", -1, 1, (0, 5, 0), (0, -1, 0)),  # through the point where two tangent spheres touch
        ("intersection", -0.5, 0.5, (0, 0.8660254037844386, 5), (0, 0, -1)),  # along the lens's rim
        ("difference", 0, 0, (0, 0, 5), (0, 0, -1)),  # A - A is empty
        ("difference", -0.5, 0.5, (-0.5, 1, 5), (0, 0, -1)),  # tangent to the top of A, outside B
    ],
)
def test_tangent_rays_on_csg_solids_are_not_trapped(usda, operation, a, b, origin, direction):
    scene = compile_file(usda(CSG_TANGENT.format(operation=operation, a=a, b=b)))
    probe = probe_ray(scene, origin, direction)
    finite(probe.color)
    assert np.all(np.isfinite(probe.tree.color))
    assert probe.color.max() > 0.1  # light arrives (background or through the glass); no black trap


def test_a_camera_on_a_plane_does_not_see_it_edge_on():
    def scene(floor: bool):
        b = SceneBuilder().settings(width=W, height=H)
        b.material("red", diffuse_color=(0.8, 0.2, 0.2))
        if floor:
            b.plane((0, 0, 0), width=40, length=40, normal=(0, 1, 0), name="/Floor")
        b.sphere((0, 1, -3), 0.8, material="red", name="/Ball")
        b.point_light((2, 5, 2), name="/Light")
        b.camera((0, 0, 2), (0, 0, -3))
        return b.build()

    assert passes(scene(True), scene(False))


def test_a_camera_inside_a_sphere_sees_its_inside_everywhere():
    b = SceneBuilder().settings(width=W, height=H)
    b.material("white", diffuse_color=(0.9, 0.9, 0.9), ka=0.5)
    b.sphere((0, 0, 0), 3.0, material="white", name="/Room")
    b.point_light((0, 1, 0), name="/Light")
    b.camera((0.5, 0.2, 1.0), (0, 0, -1), vertical_fov=120)
    assert np.all(image(b.build()).min(axis=2) > 0.3)


def test_pixel_centres_exactly_on_tile_edges_show_no_cracks():
    scene = sweep.glass_over_checker(8, 6, glass=False)
    camera = irmod.Camera(
        projection="orthographic", eye=np.array([0.5, 0.5, 5.0]), forward=np.array([0.0, 0.0, -1.0]),
        up=np.array([0.0, 1.0, 0.0]), window_origin=np.array([-3.5, 3.5, 5.0]),
        window_u=np.array([8.0, 0.0, 0.0]), window_v=np.array([0.0, -6.0, 0.0]),
    )
    import dataclasses

    edges = dataclasses.replace(scene, camera=camera)  # pixel centres at integer x and y: on the tiles' shared edges
    y, x = np.mgrid[0:6, 0:8]
    centres = camera.window_origin + ((x + 0.5) / 8)[..., None] * camera.window_u + ((y + 0.5) / 6)[..., None] * camera.window_v
    assert np.all(np.mod(centres[..., :2], 1) == 0)
    pixels = image(edges)
    assert np.all(pixels.max(axis=2) > 0)  # every pixel hits a tile: the background is black


def test_coplanar_planes_show_the_first_in_prim_order_everywhere():
    def scene(first: str):
        b = SceneBuilder().settings(width=W, height=H)
        b.material("red", diffuse_color=(1, 0, 0), ka=1, kd=0)
        b.material("blue", diffuse_color=(0, 0, 1), ka=1, kd=0)
        for name in (first, "blue" if first == "red" else "red"):
            b.plane((0, 0, 0), width=20, length=20, normal=(0, 0, 1), material=name, name=f"/{name}")
        b.camera((0.3, 0.1, 5), (0, 0, 0))
        return b.build()

    red_first, blue_first = image(scene("red")), image(scene("blue"))
    assert np.all(red_first[..., 0] == 1) and np.all(red_first[..., 2] == 0)
    assert np.all(blue_first[..., 2] == 1) and np.all(blue_first[..., 0] == 0)


# --------------------------------------------------------------------------- lights, Fresnel and media


def test_a_light_lying_in_a_surface_is_not_shadowed_by_it():
    assert passes(sweep.light_in_floor(W, H), sweep.light_in_floor(W, H, lift=1e-9))


@pytest.mark.parametrize("fresnel", ["schlick", "dielectric", "none"])
def test_glass_of_ior_1_vanishes(fresnel):
    assert passes(sweep.glass_over_checker(W, H, ior=1.0, fresnel=fresnel), sweep.glass_over_checker(W, H, glass=False))


@pytest.mark.parametrize("ior", [1.0001, 0.9999])
def test_exact_fresnel_glass_of_ior_near_1_all_but_vanishes(ior):
    assert passes(sweep.glass_over_checker(W, H, ior=ior, fresnel="dielectric"), sweep.glass_over_checker(W, H, glass=False))


@pytest.mark.parametrize("ior", [2.42, 10.0])
@pytest.mark.parametrize("fresnel", ["schlick", "dielectric"])
def test_high_indices_render_finite_and_within_the_light(ior, fresnel):
    pixels = image(sweep.glass_over_checker(W, H, ior=ior, fresnel=fresnel))
    plain = image(sweep.glass_over_checker(W, H, glass=False))
    assert pixels.max() <= plain.max() + 1e-9  # glass of kt 1 adds no light


def test_exact_fresnel_equations():
    one = np.ones(1)
    assert dielectric(one, one, one, 1.5 * one)[0] == pytest.approx(0.04)  # normal incidence: ((n1 - n2)/(n1 + n2))^2
    assert dielectric(np.zeros(1), np.sqrt(1 - (1 / 1.5) ** 2) * one, one, 1.5 * one)[0] == 1  # grazing
    cos_i = np.linspace(0, 1, 11)
    assert np.all(dielectric(cos_i, cos_i, np.ones(11), np.ones(11)) == 0)  # n1 = n2: no interface
    assert np.all(schlick(cos_i, cos_i, np.ones(11), np.ones(11)) == 0)


def test_fresnel_is_continuous_at_the_critical_angle():
    ior = 1.5
    critical = np.sqrt(1 - (1 / ior) ** 2)  # cos of the critical angle, leaving glass
    up = np.array([0.0, 1.0, 0.0])
    for cos_i, expect_total in ((critical * (1 + 1e-9), False), (critical, None), (critical * (1 - 1e-9), True)):
        d = np.array([[np.sqrt(1 - cos_i**2), -cos_i, 0.0]])
        _, total, cos_t = refract(d, up[None], np.array([ior]))
        if expect_total is not None:
            assert bool(total[0]) == expect_total
        if not total[0]:
            assert dielectric(np.array([cos_i]), cos_t, np.array([ior]), np.ones(1))[0] == pytest.approx(1, abs=1e-3)


def test_schlick_error_against_the_exact_equations_is_measured():
    error = sweep.fresnel_error(1.5)
    assert 0.01 < error["entering"][0] < 0.1 and 0.01 < error["leaving"][0] < 0.1


def test_nested_glass_of_one_material_renders_as_one_ball():
    assert passes(sweep.glass_over_checker(W, H, inner=0.5), sweep.glass_over_checker(W, H))


def test_media_give_n1_and_n2_of_glass_in_water_and_air_in_glass():
    ior = np.array([1.33, 1.5, 1.0])  # materials: water, glass, air
    water, glass, air = 0, 1, 2
    in_water = media.entered(media.empty(1), np.array([water]))
    n1, n2, _ = media.indices(ior, in_water, np.array([glass]), np.array([True]))
    assert (n1[0], n2[0]) == (1.33, 1.5)
    in_glass = media.entered(in_water, np.array([glass]))
    n1, n2, _ = media.indices(ior, in_glass, np.array([glass]), np.array([False]))
    assert (n1[0], n2[0]) == (1.5, 1.33)  # out of the glass, into the water around it
    n1, n2, _ = media.indices(ior, in_glass, np.array([air]), np.array([True]))
    assert (n1[0], n2[0]) == (1.5, 1.0)  # into an air bubble in the glass
    assert media.left(in_glass, np.array([glass])).tolist() == [[water, -1]]
    assert media.seamless(in_glass, np.array([glass]), np.array([True]))[0]  # glass inside glass: no surface
    assert not media.seamless(in_water, np.array([glass]), np.array([True]))[0]


# --------------------------------------------------------------------------- depth, weight cut-off and ray budget


@pytest.mark.parametrize("depth", [1, 2, 8, 64])
def test_any_depth_renders_finite(depth):
    scene = sweep.load("depth_ladder", 16, 12).with_settings(max_depth=depth)
    pixels = image(scene)
    finite(pixels)
    assert pixels.min() >= 0 and pixels.shape == (12, 16, 3)


def test_the_weight_cut_off_saves_rays_and_changes_little():
    from whitted.tracer import render

    full = render(sweep.glass_spheres(16, 12, depth=8, min_weight=0.0), progress=False)
    cut = render(sweep.glass_spheres(16, 12, depth=8, min_weight=1e-3), progress=False)
    rays = lambda r: sum(r.stats.get(k, 0) for k in ("primary", "reflected", "refracted"))  # noqa: E731
    assert rays(cut) < 0.8 * rays(full)
    assert np.abs(cut.image - full.image).max() < 0.02
    finite(full.image, cut.image)


def test_the_default_cut_off_leaves_the_shipped_refraction_scene_unchanged(refraction):
    assert passes(refraction, refraction.with_settings(min_weight=0.0))


def test_a_ray_budget_stops_the_trace_with_a_clear_error():
    from whitted.tracer import render

    scene = sweep.glass_spheres(8, 6, depth=20, min_weight=0.0).with_settings(ray_budget=50)
    with pytest.raises(RayBudgetExceeded, match="ray budget of 50 rays per sample"):
        render(scene, progress=False)


def test_the_command_exits_2_when_the_ray_budget_is_exceeded(tmp_path, capsys):
    arguments = ["render", str(ROOT / "scenes" / "refraction.usda"), "--width", "16", "--depth", "30", "--min-weight", "0",
                 "--ray-budget", "3", "-o", str(tmp_path / "out.png"), "--quiet"]
    assert main(arguments) == 2
    error = capsys.readouterr().err
    assert "ray budget of 3 rays per sample" in error and "--min-weight" in error and "internal" not in error


def test_running_out_of_memory_is_reported_with_the_settings_that_bound_it(monkeypatch):
    from whitted.tracer import render, renderer

    def exhausted(*args):
        raise MemoryError

    monkeypatch.setattr(renderer, "radiance", exhausted)
    with pytest.raises(RayBudgetExceeded, match="ran out of memory .*--min-weight"):
        render(sweep.load("shadows", 8, 6), progress=False)


def test_weight_and_budget_settings_are_checked():
    with pytest.raises(irmod.IRError, match="min weight"):
        sweep.load("shadows", 8, 6).with_settings(min_weight=1.5)
    with pytest.raises(irmod.IRError, match="ray budget"):
        sweep.load("shadows", 8, 6).with_settings(ray_budget=-1)


def test_weight_and_budget_settings_come_from_usd(usda):
    scene = compile_file(usda('''#usda 1.0
def RenderSettings "R" (prepend apiSchemas = ["WhittedRenderSettingsAPI"])
{
    double whitted:minWeight = 0.01
    int whitted:rayBudget = 100
}
'''))
    assert (scene.settings.min_weight, scene.settings.ray_budget) == (0.01, 100)
    assert (irmod.Settings().min_weight, irmod.Settings().ray_budget) == (1e-5, 4096)


def test_a_tiny_plane_that_spans_nothing_is_named():
    scene = sweep.load("shadows", 8, 6)
    import dataclasses

    planes = dataclasses.replace(scene.planes, half_v=scene.planes.half_u.copy())
    with pytest.raises(irmod.IRError, match=scene.prim_paths[int(scene.planes.prim[0])]):
        irmod.validate(dataclasses.replace(scene, planes=planes))
