"""Texture mapping: (u, v) per primitive, wrap modes, filters, procedural patterns, the USD side."""

import numpy as np
import pytest

from whitted.compiler import compile_file
from whitted.tracer import render
from whitted.tracer.intersect import Hits
from whitted.tracer.scene import build_render_scene
from whitted.tracer.texture import BLACK, CLAMP, MIRROR, REPEAT, Image, bricks, checker, noise, stripes
from whitted.tracer.uv import surface_uv
from whitted.core import ir
from whitted.cli import main

from conftest import SCENES, make_ir

TEXTURES = SCENES / "textures"


# --------------------------------------------------------------------------- (u, v)


def test_plane_uv_spans_its_extent():
    scene = build_render_scene(make_ir(planes=[((1, 0, 0), (2, 0, 0), (0, 0, 1), (0, 1, 0), 0)]), camera_relative=False)
    points = np.array([[-1, 0, -1], [3, 0, 1], [1, 0, 0], [2, 0, 0.5]], float)
    uv, rate, _, _ = surface_uv(scene, Hits(np.ones(4), np.zeros(4, np.int64)), points)
    np.testing.assert_allclose(uv, [[0, 0], [1, 1], [0.5, 0.5], [0.75, 0.75]])
    assert rate[0] == pytest.approx((1 / 2 + 1 / 1) / 4)  # (u, v) change by 1/4 and 1/2 per unit


def test_sphere_uv_is_longitude_and_latitude():
    m = np.eye(4)
    m[:3, 3] = (0, 5, 0)
    scene = build_render_scene(make_ir(ellipsoids=[(m @ np.diag([2.0, 2.0, 2.0, 1.0]), 0)]), camera_relative=False)
    points = np.array([[0, 7, 0], [0, 3, 0], [0, 5, 2], [2, 5, 0], [1e-9, 5, -2], [-2, 5, 0]], float)
    uv, _, q, object_rate = surface_uv(scene, Hits(np.ones(6), np.zeros(6, np.int64)), points)
    np.testing.assert_allclose(object_rate, 0.5)  # radius 2: object units are twice as small
    assert uv[0, 1] == pytest.approx(1) and uv[1, 1] == pytest.approx(0)  # poles on +Y and -Y
    np.testing.assert_allclose(uv[2], (0.5, 0.5))  # +Z: longitude 0, the equator
    np.testing.assert_allclose(uv[3], (0.75, 0.5))  # +X: a quarter turn
    assert uv[4, 0] == pytest.approx(1.0, abs=1e-6)  # -Z: the seam, u = 1 on the +X side
    assert uv[5, 0] == pytest.approx(0.25)  # -X
    np.testing.assert_allclose(q[2], (0, 0, 1))


def test_textured_spheres_keep_their_rotation(usda):
    path = usda(
        'def Material "M" (prepend apiSchemas = ["WhittedMaterialAPI"])\n{\n'
        '    color3f whitted:diffuseColor.connect = </M/C.outputs:rgb>\n'
        '    def Shader "C"\n    {\n        uniform token info:id = "whitted:checker"\n        float3 outputs:rgb\n    }\n}\n'
        'def Sphere "Plain"\n{\n}\n'
        'def Sphere "Globe" (prepend apiSchemas = ["MaterialBindingAPI"])\n{\n    rel material:binding = </M>\n'
        '    float xformOp:rotateZ = 90\n    uniform token[] xformOpOrder = ["xformOp:rotateZ"]\n}\n'
    )
    scene = compile_file(path)
    assert len(scene.spheres.radius) == 1 and len(scene.ellipsoids.material) == 1
    assert scene.prim_paths[scene.ellipsoids.prim[0]] == "/Globe"


# --------------------------------------------------------------------------- images and wrap modes


def ramp(w=4, h=2):
    """A small image whose texel (x, y) holds (x, y, 0, 1)."""
    y, x = np.mgrid[0:h, 0:w]
    return np.stack([x, y, np.zeros_like(x), np.ones_like(x)], axis=-1).astype(float)


@pytest.mark.parametrize(
    "mode, s, expected_x",
    [
        (REPEAT, [0.01, 0.99, 1.01, -0.01, 2.3], [0, 3, 0, 3, 1]),
        (MIRROR, [0.01, 0.99, 1.01, -0.01, 1.9], [0, 3, 3, 0, 0]),
        (CLAMP, [0.01, 0.99, 1.01, -0.5, 7.0], [0, 3, 3, 0, 3]),
        (BLACK, [0.01, 0.99, 1.01, -0.01], [0, 3, None, None]),
    ],
)
def test_wrap_modes_at_and_beyond_the_edges(mode, s, expected_x):
    image = Image.build(ramp(), (mode, mode))
    st = np.stack([np.array(s), np.full(len(s), 0.75)], axis=1)  # t = 0.75: the top row, y = 0
    value = image.nearest(st)
    for v, x in zip(value, expected_x):
        if x is None:
            np.testing.assert_array_equal(v, 0)
        else:
            assert v[0] == x and v[1] == 0


def test_bilinear_blends_neighbours_and_wraps():
    image = Image.build(ramp(), (REPEAT, REPEAT))
    v = image.bilinear(np.array([[0.25, 0.75], [0.0, 0.75]]))
    assert v[0, 0] == pytest.approx(0.5)  # halfway between texels 0 and 1
    assert v[1, 0] == pytest.approx(1.5)  # halfway between texel 3 and texel 0 of the next tile


def wrapped_index(i, size, mode):
    if mode == REPEAT:
        return i % size, True
    if mode == MIRROR:
        p = i % (2 * size)
        return np.where(p < size, p, 2 * size - 1 - p), True
    return np.clip(i, 0, size - 1), (i >= 0) & (i < size) if mode == BLACK else True


@pytest.mark.parametrize("wrap", [(REPEAT, REPEAT), (MIRROR, MIRROR), (REPEAT, CLAMP), (MIRROR, BLACK), (CLAMP, CLAMP), (BLACK, REPEAT)])
def test_area_filter_is_the_exact_box_mean_under_every_wrap_mode(wrap):
    rng = np.random.default_rng(1)
    texels = rng.random((6, 8, 4))
    image = Image.build(texels, wrap)
    h, w = 6, 8
    grid = (np.arange(400) + 0.5) / 400 - 0.5
    for _ in range(20):
        s, t, f = rng.uniform(-2, 3), rng.uniform(-2, 3), rng.uniform(0.2, 1.7)
        got = image.area(np.array([[s, t]]), np.array([f]))[0]
        # Brute force: the wrapped image on a fine grid over the box.
        ix, valid_x = wrapped_index(np.floor(s * w + grid * f * w).astype(int), w, wrap[0])
        iy, valid_y = wrapped_index(np.floor((1 - t) * h + grid * f * h).astype(int), h, wrap[1])
        values = texels[iy[:, None], ix[None, :]] * (np.asarray(valid_y)[..., None] & np.asarray(valid_x))[..., None]
        np.testing.assert_allclose(got, values.mean(axis=(0, 1)), atol=5e-3)


def test_area_filter_of_a_tiny_footprint_is_bilinear():
    image = Image.build(ramp(), (REPEAT, REPEAT))
    st = np.array([[0.3, 0.6]])
    np.testing.assert_allclose(image.area(st, np.array([1e-6])), image.bilinear(st), atol=1e-9)


# --------------------------------------------------------------------------- procedural patterns


def params(*values):
    p = np.zeros(16)
    p[: len(values)] = values
    return p


def test_checker_stripes_and_bricks_at_known_points():
    a, b = (1, 0, 0), (0, 0, 1)
    st = np.array([[0.1, 0.1], [0.6, 0.1], [0.6, 0.6], [1.1, 0.1]])
    np.testing.assert_array_equal(checker(st, params(*a, *b)), [a, b, a, a])
    np.testing.assert_array_equal(stripes(st, params(*a, *b, 0.5, 0)), [a, b, b, a])
    brick, mortar = (0.5, 0.2, 0.1), (0.9, 0.9, 0.9)
    p = params(*brick, *mortar, 0.5, 0.25, 0.02, 0.5)
    pts = np.array([[0.25, 0.1], [0.01, 0.1], [0.25, 0.01], [0.51, 0.3], [0.28, 0.3]])
    # Row 1 is shifted by a quarter unit (half a brick): its joint is s in [0.25, 0.27), not at 0 or 0.5.
    np.testing.assert_array_equal(bricks(pts, p), [brick, mortar, mortar, brick, brick])
    assert (bricks(np.array([[0.255, 0.3]]), p) == mortar).all()


def test_noise_is_deterministic_bounded_and_smooth():
    p = params(0, 0, 0, 1, 1, 1, 3.0, 4, 7)
    points = np.random.default_rng(0).uniform(-5, 5, (500, 3))
    a, b = noise(points, p), noise(points, p)
    np.testing.assert_array_equal(a, b)
    assert a.min() >= 0 and a.max() <= 1 and a.std() > 0.05
    near = noise(points + 1e-4, p)
    assert np.abs(near - a).max() < 0.01


# --------------------------------------------------------------------------- USD side and whole renders


@pytest.fixture(scope="module")
def room():
    return compile_file(SCENES / "textured_room.usda")


def test_image_textures_are_decoded_once_by_the_compiler(room, monkeypatch):
    import OpenImageIO as oiio

    from whitted.core import colours

    textures = room.textures
    names = list(textures.names)
    brick = next(i for i, n in enumerate(names) if "Brick" in n)
    h, w = textures.image_shape[brick]
    start = textures.image_offset[brick]
    stored = textures.texels[start : start + h * w].reshape(h, w, 4)
    raw = oiio.ImageBuf(str(TEXTURES / "bricks.png")).get_pixels(oiio.FLOAT)
    np.testing.assert_allclose(stored[..., :3], colours.srgb_decode(raw), atol=1e-6)  # linear in the IR
    calls = []
    monkeypatch.setattr(colours, "srgb_decode", lambda *a: calls.append(a))
    render(room.with_settings(width=48), progress=False)
    assert calls == []  # the tracer never decodes again


def test_transform2d_is_the_linear_st_map(usda):
    path = usda(
        'def Material "M" (prepend apiSchemas = ["WhittedMaterialAPI"])\n{\n'
        '    color3f whitted:diffuseColor.connect = </M/C.outputs:rgb>\n'
        '    def Shader "C"\n    {\n        uniform token info:id = "whitted:checker"\n'
        '        float2 inputs:st.connect = </M/T.outputs:result>\n        float3 outputs:rgb\n    }\n'
        '    def Shader "T"\n    {\n        uniform token info:id = "UsdTransform2d"\n        float2 inputs:scale = (2, 3)\n'
        '        float inputs:rotation = 90\n        float2 inputs:translation = (0.5, 0.25)\n        float2 outputs:result\n    }\n}\n'
        'def Plane "P" (prepend apiSchemas = ["MaterialBindingAPI"])\n{\n    rel material:binding = </M>\n}\n'
    )
    transform = compile_file(path).textures.st_transform[0]
    np.testing.assert_allclose(transform, [[0, -3, 0.5], [2, 0, 0.25]], atol=1e-12)


def test_area_filter_is_closer_to_a_64_spp_reference_than_nearest():
    scene = compile_file(SCENES / "aliasing.usda").with_settings(width=96)
    reference = render(scene.with_settings(samples_per_pixel=64, texture_filter="nearest"), progress=False).image
    nearest = render(scene.with_settings(texture_filter="nearest"), progress=False).image
    area = render(scene.with_settings(texture_filter="area"), progress=False).image
    error = lambda image: float(np.mean((image - reference) ** 2))  # noqa: E731
    assert error(area) < 0.5 * error(nearest), (error(area), error(nearest))


def test_texture_on_ks_changes_the_highlight(usda):
    text = (
        'def Material "M" (prepend apiSchemas = ["WhittedMaterialAPI"])\n{\n    float whitted:ks = 0.9\n'
        '    float whitted:specularExponent = 5\n    float whitted:ks.connect = </M/S.outputs:r>\n'
        '    def Shader "S"\n    {\n        uniform token info:id = "whitted:stripes"\n        color3f inputs:colorA = (1, 1, 1)\n'
        '        color3f inputs:colorB = (0, 0, 0)\n        float outputs:r\n    }\n}\n'
        'def Plane "P" (prepend apiSchemas = ["MaterialBindingAPI"])\n{\n    rel material:binding = </M>\n    double width = 4\n    double length = 4\n}\n'
        'def DistantLight "L"\n{\n}\n'
    )
    scene = compile_file(usda(text)).with_settings(width=40, height=40)
    assert list(scene.material_textures.slot) == [ir.TEXTURE_SLOTS.index("ks")]
    image = render(scene, progress=False).image
    row = image[20]
    assert row.max() - row.min() > 0.3  # highlighted stripes next to dull ones


def test_cli_texture_filter_override(tmp_path, capsys):
    out = {}
    for name in ("nearest", "area"):
        path = tmp_path / f"{name}.png"
        assert main(["render", str(SCENES / "aliasing.usda"), "--width", "64", "--texture-filter", name, "-o", str(path), "--quiet"]) == 0
        out[name] = path.read_bytes()
    assert out["nearest"] != out["area"]


@pytest.mark.parametrize(
    "shader, message",
    [
        ('uniform token info:id = "UsdUVTexture"\n        asset inputs:file = @TEX@\n        token inputs:wrapS = "tile"', "inputs:wrapS = 'tile': unknown token"),
        ('uniform token info:id = "whitted:checker"\n        token inputs:filter = "trilinear"', "inputs:filter = 'trilinear': unknown token"),
        ('uniform token info:id = "UsdUVTexture"\n        asset inputs:file = @NOTIMAGE@', "cannot read the texture"),
        ('uniform token info:id = "whitted:noise"\n        int inputs:octaves = 40', "octaves must be from 1 to 12"),
    ],
)
def test_bad_texture_inputs(shader, message, usda, tmp_path, capsys):
    (tmp_path / "junk.png").write_bytes(b"not a png")
    shader = shader.replace("TEX", str(TEXTURES / "bricks.png")).replace("NOTIMAGE", str(tmp_path / "junk.png"))
    path = usda(
        'def Material "M" (prepend apiSchemas = ["WhittedMaterialAPI"])\n{\n'
        '    color3f whitted:diffuseColor.connect = </M/T.outputs:rgb>\n'
        f'    def Shader "T"\n    {{\n        {shader}\n        float3 outputs:rgb\n    }}\n}}\n'
        'def Plane "P" (prepend apiSchemas = ["MaterialBindingAPI"])\n{\n    rel material:binding = </M>\n}\n'
    )
    assert main(["compile", str(path), "-o", str(tmp_path / "x.npz")]) == 2
    assert message in capsys.readouterr().err


def test_texture_ir_round_trip(room, tmp_path):
    loaded = ir.load(ir.save(room, tmp_path / "room.npz"))
    np.testing.assert_array_equal(loaded.textures.texels, room.textures.texels)
    assert loaded.textures.names == room.textures.names
    assert "textures" in loaded.features


def test_float32_path_with_textures_and_csg(room):
    from whitted.tracer.intersect import nearest_hits

    scene = room.with_settings(width=64)
    image32 = render(scene, precision="float32", progress=False).image
    image64 = render(scene, progress=False).image
    assert image32.dtype == np.float32
    assert np.mean(np.abs(image32 - image64).max(axis=2) < 1e-3) > 0.99
    solids = compile_file(SCENES / "csg_showcase.usda")
    rs = build_render_scene(solids, "float32", camera_relative=False)
    hits = nearest_hits(rs, np.array([[0, 1, 10]], np.float32), np.array([[0, 0, -1]], np.float32))
    assert hits.t.dtype == np.float32
    image = render(solids.with_settings(width=48), precision="float32", progress=False).image
    assert image.dtype == np.float32 and np.all(np.isfinite(image))


def test_solid_noise_is_averaged_over_its_own_footprint(usda):
    """World-space noise on a large floor: far away, area filtering must smooth it as much as many samples."""
    path = usda(
        'def Material "M" (prepend apiSchemas = ["WhittedMaterialAPI"])\n{\n    color3f whitted:diffuseColor.connect = </M/N.outputs:rgb>\n'
        '    def Shader "N"\n    {\n        uniform token info:id = "whitted:noise"\n        token inputs:space = "world"\n'
        '        float inputs:frequency = 3\n        float3 outputs:rgb\n    }\n}\n'
        'def Plane "Floor" (prepend apiSchemas = ["MaterialBindingAPI"])\n{\n    rel material:binding = </M>\n    uniform token axis = "Y"\n'
        '    double width = 200\n    double length = 200\n}\n'
        'def Camera "C"\n{\n    double3 xformOp:translate = (0, 1, 8)\n    float xformOp:rotateX = -4\n'
        '    uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateX"]\n}\n'
        'def RenderSettings "R" (prepend apiSchemas = ["WhittedRenderSettingsAPI"])\n{\n    uniform int2 resolution = (64, 48)\n'
        '    int whitted:maxDepth = 1\n}\n'
    )
    scene = compile_file(path)
    far = slice(22, 26)  # rows just below the horizon
    reference = render(scene.with_settings(samples_per_pixel=64, texture_filter="nearest"), progress=False).image[far]
    nearest = render(scene.with_settings(texture_filter="nearest"), progress=False).image[far]
    area = render(scene.with_settings(texture_filter="area"), progress=False).image[far]
    error = lambda image: float(np.mean((image - reference) ** 2))  # noqa: E731
    assert error(area) < 0.6 * error(nearest), (error(area), error(nearest))
