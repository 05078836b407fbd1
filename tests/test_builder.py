"""SceneBuilder: scenes made in code give the IR the compiler gives for the same scene."""

import dataclasses
import math

import numpy as np
import pytest

from whitted import SceneBuilder
from whitted.builder import DEFAULT_MATERIAL
from whitted.compiler import compile_file
from whitted.compiler.materials import schema_fallbacks
from whitted.core import ir
from whitted.tracer import render

from conftest import SCENES


def f32(*values):
    """USD ``float`` and ``color3f`` attributes hold float32: give the builder the same numbers."""
    rounded = [float(np.float32(v)) for v in values]
    return rounded[0] if len(rounded) == 1 else tuple(rounded)


def showcase_by_builder() -> ir.SceneIR:
    """scenes/whitted_1980.usda, value for value, in the order the compiler meets its prims."""
    looks = "/World/Looks/"
    b = SceneBuilder("scenes/whitted_1980.usda")
    b.material(looks + "Glass", diffuse_color=f32(1, 1, 1), ka=0, kd=f32(0.05), ks=f32(0.6), specular_exponent=120,
               kr=f32(0.1), kt=f32(0.85), ior=1.5)
    b.material(looks + "Mirror", diffuse_color=f32(0.9, 0.9, 0.95), ka=f32(0.05), kd=f32(0.15), ks=f32(0.6),
               specular_exponent=60, kr=f32(0.8))
    b.material(looks + "Red", diffuse_color=f32(0.85, 0.1, 0.06), ka=f32(0.15), kd=f32(0.8))
    b.material(looks + "Yellow", diffuse_color=f32(0.95, 0.82, 0.1), ka=f32(0.15), kd=f32(0.8))
    b.sphere((0.7, 1.1, 0.6), 0.9, material=looks + "Glass", name="/World/GlassSphere")
    b.sphere((-1.2, 1.3, -2.2), 1.2, material=looks + "Mirror", name="/World/MirrorSphere")
    for i in range(8):
        for j in range(8):
            b.plane((i - 3.5, 0, j - 5.5), width=1, length=1, normal=(0, 1, 0),
                    material=looks + ("Red" if (i + j) % 2 == 0 else "Yellow"), name=f"/World/Floor/tile_{i}_{j}")
    b.point_light((4, 8, 6), intensity=0.75, radius=f32(0.2), name="/World/KeyLight")
    b.point_light((-6, 6, 3), intensity=f32(0.4), radius=f32(0.2), name="/World/FillLight")
    # The USD camera: at (0, 2.8, 6.8), turned 15 degrees down; a 35 mm lens on a 36 x 27 aperture.
    eye = np.array([0.0, 2.8, 6.8])
    tilt = math.radians(-15)
    forward = np.array([0.0, math.sin(tilt), -math.cos(tilt)])
    focal = 3.5  # 35 tenths of a scene unit
    b.camera(eye, eye + forward, vertical_fov=math.degrees(2 * math.atan(2.7 / 2 / focal)), view_plane_distance=focal,
             name="/World/Camera")
    b.settings(width=640, height=480, depth=5, background=f32(0.25, 0.45, 0.85), ambient=(1, 1, 1))
    return b.build()


def assert_same_tables(built: ir.SceneIR, compiled: ir.SceneIR) -> None:
    for kind in ir.PRIMITIVE_KINDS + ("lights", "materials"):
        ours, theirs = getattr(built, kind), getattr(compiled, kind)
        assert (ours is None) == (theirs is None), kind
        if ours is None:
            continue
        for field in dataclasses.fields(ours):
            a, b = np.asarray(getattr(ours, field.name)), np.asarray(getattr(theirs, field.name))
            assert a.dtype == b.dtype and a.shape == b.shape, f"{kind}.{field.name}"
            np.testing.assert_array_equal(a, b, err_msg=f"{kind}.{field.name}")


def test_the_showcase_built_in_code_is_the_compiled_showcase():
    built, compiled = showcase_by_builder(), compile_file(SCENES / "whitted_1980.usda")
    assert_same_tables(built, compiled)
    assert built.prim_paths == compiled.prim_paths
    assert built.settings == compiled.settings
    assert built.features == compiled.features
    assert built.camera.projection == compiled.camera.projection and built.camera.prim == compiled.camera.prim
    for name in ("eye", "forward", "up", "window_origin", "window_u", "window_v"):
        # A look-at frame and USD's rotateX differ in the last bits of their trigonometry only.
        np.testing.assert_allclose(getattr(built.camera, name), getattr(compiled.camera, name), rtol=0, atol=1e-14)
    small = dict(width=32, height=24)
    np.testing.assert_allclose(
        render(built.with_settings(**small), progress=False).image,
        render(compiled.with_settings(**small), progress=False).image,
        rtol=0, atol=1e-12,
    )


def test_transformed_spheres_tilted_planes_and_distant_lights_match_the_compiler(usda):
    path = usda('''
    def Sphere "Round" { double radius = 0.5
        double3 xformOp:translate = (1, 2, 3)
        float xformOp:rotateY = 30
        double3 xformOp:scale = (2, 2, 2)
        uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateY", "xformOp:scale"]
    }
    def Sphere "Egg" { double radius = 2
        double3 xformOp:translate = (0, 1, 0)
        double3 xformOp:scale = (1, 3, 1)
        uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:scale"]
    }
    def Plane "Ramp" { uniform token axis = "Y"
        double width = 4
        double length = 2
        double3 xformOp:translate = (0, -1, 0)
        float xformOp:rotateX = 30
        uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateX"]
    }
    def Plane "Wall" { uniform token axis = "X"
        double width = 3
        double length = 5
        uniform token orientation = "leftHanded"
    }
    def DistantLight "Sun" { float inputs:intensity = 2
        color3f inputs:color = (1, 0.5, 0.25)
        float xformOp:rotateX = -45
        uniform token[] xformOpOrder = ["xformOp:rotateX"]
    }
    def Camera "Camera" { double3 xformOp:translate = (0, 0, 10)
        uniform token[] xformOpOrder = ["xformOp:translate"]
    }
    ''')
    compiled = compile_file(path)
    c30, s30 = math.cos(math.radians(30)), math.sin(math.radians(30))
    rotate_y = np.array([[c30, 0, s30, 0], [0, 1, 0, 0], [-s30, 0, c30, 0], [0, 0, 0, 1]])
    translate = np.eye(4)
    translate[:3, 3] = (1, 2, 3)
    b = SceneBuilder()
    b.sphere(radius=0.5, transform=translate @ rotate_y @ np.diag([2.0, 2.0, 2.0, 1.0]), name="/Round")
    b.sphere((0, 1 / 3, 0), 2, transform=np.diag([1.0, 3.0, 1.0, 1.0]), name="/Egg")
    b.plane((0, -1, 0), width=4, length=2, normal=(0, c30, s30), name="/Ramp")
    b.plane(width=3, length=5, normal=(-1, 0, 0), name="/Wall")
    towards = (0, math.sin(math.radians(45)), math.cos(math.radians(45)))
    b.distant_light(towards, color=(1, 0.5, 0.25), intensity=2, name="/Sun")
    b.camera((0, 0, 10), (0, 0, 0))
    built = b.build()
    assert built.prim_paths == compiled.prim_paths
    assert built.materials.names == compiled.materials.names == ("<default>",)
    for kind in ("spheres", "ellipsoids", "planes", "lights"):
        ours, theirs = getattr(built, kind), getattr(compiled, kind)
        for field in dataclasses.fields(ours):
            a, b_ = getattr(ours, field.name), getattr(theirs, field.name)
            assert np.asarray(a).dtype == np.asarray(b_).dtype, f"{kind}.{field.name}"
            np.testing.assert_allclose(a, b_, rtol=0, atol=1e-12, err_msg=f"{kind}.{field.name}")
    assert built.spheres.radius[0] == pytest.approx(1.0)  # a similarity stays a sphere


def test_defaults_are_the_schema_fallbacks_and_the_compiler_tables(usda):
    fallbacks = schema_fallbacks()
    usd_names = {"diffuse_color": "diffuseColor", "specular_exponent": "specularExponent"}
    for key, value in DEFAULT_MATERIAL.items():
        expected = fallbacks[usd_names.get(key, key)]
        if key == "diffuse_color":
            np.testing.assert_allclose(value, tuple(expected), rtol=1e-7)
        elif key == "fresnel":
            assert value == str(expected)
        else:
            assert value == pytest.approx(float(expected), rel=1e-7), key
    # A scene with no settings prim and no material: the same settings and default material row.
    compiled = compile_file(usda('def Sphere "Ball" { }\ndef Camera "Camera" { }\n'))
    built = SceneBuilder().sphere(name="/Ball").camera((0, 0, 5), (0, 0, 0)).build()
    assert built.settings == compiled.settings
    assert built.materials.names == compiled.materials.names
    for field in ("ka", "kd", "ks", "specular_exponent", "kr", "kt", "ior", "fresnel", "diffuse_color"):
        np.testing.assert_allclose(getattr(built.materials, field), getattr(compiled.materials, field), rtol=1e-7)


def test_materials_are_the_used_ones_in_order_of_first_use():
    b = SceneBuilder().material("unused", kd=0.5).material("b").material("a", kr=0.5)
    scene = (b.sphere(material="a").plane(half_u=(1, 0, 0), half_v=(0, 0, -1), material="b")
             .sphere((3, 0, 0), material="a").sphere((-3, 0, 0)).camera((0, 0, 9), (0, 0, 0)).build())
    assert scene.materials.names == ("a", "b", "<default>")
    assert scene.spheres.material.tolist() == [0, 0, 2] and scene.planes.material.tolist() == [1]
    assert scene.materials.kr.tolist() == [0.5, 0.0, 0.0]
    assert scene.prim_paths == ("/sphere0", "/plane0", "/sphere1", "/sphere2")
    np.testing.assert_array_equal(scene.planes.normal[0], (0, 1, 0))  # (1, 0, 0) x (0, 0, -1)
    assert scene.lights is None and scene.ellipsoids is None
    assert SceneBuilder().camera((0, 0, 5), (0, 0, 0)).build().materials.names == ("<default>",)


def test_camera_follows_the_settings_aspect():
    scene = SceneBuilder().sphere().camera((0, 0, 5), (0, 0, 0), vertical_fov=60).settings(width=200, height=100).build()
    width, height = np.linalg.norm(scene.camera.window_u), np.linalg.norm(scene.camera.window_v)
    assert width / height == pytest.approx(2.0)
    assert height == pytest.approx(2 * math.tan(math.radians(30)))
    assert scene.camera.prim == "/Camera"


@pytest.mark.parametrize(
    "call, error, message",
    [
        (lambda b: b.sphere(material="glas"), ValueError, "unknown material 'glas'"),
        (lambda b: b.material("glass"), ValueError, "already defined"),
        (lambda b: b.material("x", kr=0.6, kt=0.6), ValueError, "kr \\+ kt must be <= 1"),
        (lambda b: b.material("x", ka=-0.1), ValueError, "ka must be a finite number >= 0"),
        (lambda b: b.material("x", ior=0), ValueError, "ior must be a finite number > 0"),
        (lambda b: b.material("x", fresnel="fast"), ValueError, "fresnel must be one of none, schlick"),
        (lambda b: b.material("x", diffuse_color=(1, 0)), TypeError, "diffuse_color must be three numbers"),
        (lambda b: b.sphere(radius=0), ValueError, "sphere radius must be a finite number > 0"),
        (lambda b: b.sphere(center=(0, float("nan"), 0)), ValueError, "sphere center must be finite"),
        (lambda b: b.sphere(transform=np.diag([1.0, 0.0, 1.0, 1.0])), ValueError, "singular"),
        (lambda b: b.sphere(transform=np.ones((4, 4))), ValueError, "projective"),
        (lambda b: b.sphere(transform=np.eye(3)), TypeError, "4x4"),
        (lambda b: b.plane(half_u=(1, 0, 0), half_v=(2, 0, 0)), ValueError, "must span a parallelogram"),
        (lambda b: b.plane(half_u=(1, 0, 0), half_v=(0, 1, 0), normal=(1, 0, 1)), ValueError, "perpendicular to half_u"),
        (lambda b: b.plane(half_u=(1, 0, 0), width=2), TypeError, "either half_u and half_v, or width"),
        (lambda b: b.plane(width=2, length=1), TypeError, "width, length and normal together"),
        (lambda b: b.plane(), TypeError, "either half_u and half_v"),
        (lambda b: b.point_light((0, 1, 0), intensity=-1), ValueError, "point_light intensity"),
        (lambda b: b.distant_light((0, 0, 0)), ValueError, "non-zero vector"),
        (lambda b: b.camera((0, 0, 0), (0, 0, 0)), ValueError, "eye and target must differ"),
        (lambda b: b.camera((0, 0, 5), (0, 0, 0), up=(0, 0, 1)), ValueError, "must not be parallel"),
        (lambda b: b.camera((0, 0, 5), (0, 0, 0), vertical_fov=180), ValueError, "below 180"),
        (lambda b: b.settings(width=320), ValueError, "width and height together"),
        (lambda b: b.settings(width=None, height=320), ValueError, "width and height together"),
        (lambda b: b.settings(depth=0), ir.IRError, "depth must be an integer from 1 to 64"),
        (lambda b: b.settings(spp=2.5), TypeError, "spp must be an integer"),
        (lambda b: b.settings(samples_per_pixel=4), TypeError, "unknown render option"),
        (lambda b: b.sphere(name="/ball").sphere(name="/ball"), ValueError, "prim name '/ball' is already used"),
        (lambda b: b.build(), ValueError, "no camera"),
    ],
)
def test_bad_values_are_refused_where_they_are_given(call, error, message):
    builder = SceneBuilder().material("glass")
    with pytest.raises(error, match=message):
        call(builder)


def test_a_refused_primitive_leaves_no_trace():
    b = SceneBuilder().material("glass").sphere(name="/ball")
    with pytest.raises(ValueError):
        b.sphere(material="glass", name="/ball")  # the name clashes: the material must not count as used
    scene = b.camera((0, 0, 5), (0, 0, 0)).build()
    assert scene.materials.names == ("<default>",) and scene.prim_paths == ("/ball",)


TETRAHEDRON = np.array([(0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0)])
TETRAHEDRON_FACES = np.array([(0, 2, 1), (0, 1, 3), (0, 3, 2), (1, 2, 3)])  # counter-clockwise seen from outside


def _usd_list(rows) -> str:
    return "[" + ", ".join("(" + ", ".join(repr(float(x)) for x in row) + ")" for row in rows) + "]"


def test_meshes_match_the_compiler_smooth_flat_mirrored_and_textured(usda):
    """A mirrored smooth mesh with st and a flat one: the builder's triangles table is the compiler's."""
    normals = TETRAHEDRON - TETRAHEDRON.mean(axis=0)
    st = TETRAHEDRON[:, :2]
    path = usda(f'''
    def Mesh "Smooth" {{
        point3f[] points = {_usd_list(TETRAHEDRON)}
        int[] faceVertexCounts = [3, 3, 3, 3]
        int[] faceVertexIndices = {TETRAHEDRON_FACES.ravel().tolist()}
        normal3f[] normals = {_usd_list(normals)} (interpolation = "vertex")
        texCoord2f[] primvars:st = {_usd_list(st)} (interpolation = "vertex")
        uniform token subdivisionScheme = "none"
        double3 xformOp:translate = (1, 2, 3)
        double3 xformOp:scale = (-2, 1, 1)
        uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:scale"]
    }}
    def Mesh "Flat" {{
        point3f[] points = {_usd_list(TETRAHEDRON)}
        int[] faceVertexCounts = [3, 3, 3, 3]
        int[] faceVertexIndices = {TETRAHEDRON_FACES.ravel().tolist()}
        uniform token subdivisionScheme = "none"
    }}
    def Camera "Camera" {{ double3 xformOp:translate = (0, 0, 10)
        uniform token[] xformOpOrder = ["xformOp:translate"]
    }}
    ''')
    compiled = compile_file(path)
    mirror = np.diag([-2.0, 1.0, 1.0, 1.0])
    mirror[:3, 3] = (1, 2, 3)
    b = SceneBuilder()
    b.mesh(TETRAHEDRON, TETRAHEDRON_FACES, normals=normals, st=st, transform=mirror, name="/Smooth")
    b.mesh(TETRAHEDRON, TETRAHEDRON_FACES, name="/Flat")
    b.camera((0, 0, 10), (0, 0, 0))
    built = b.build()
    assert built.prim_paths == compiled.prim_paths and not compiled.warnings
    for field in dataclasses.fields(built.triangles):
        ours, theirs = getattr(built.triangles, field.name), getattr(compiled.triangles, field.name)
        assert ours.dtype == theirs.dtype and ours.shape == theirs.shape, field.name
        np.testing.assert_allclose(ours, theirs, rtol=0, atol=1e-6, err_msg=field.name)  # points are float in USD
    image = render(built.with_settings(width=16, height=12), progress=False).image
    assert np.isfinite(image).all() and image.max() > 0


def test_a_flat_mesh_alone_has_no_normal_or_st_rows_and_bad_meshes_are_refused():
    scene = SceneBuilder().mesh(TETRAHEDRON, TETRAHEDRON_FACES).camera((0, 0, 5), (0, 0, 0)).build()
    assert scene.triangles.vertices.shape == (4, 3, 3) and len(scene.triangles.normals) == len(scene.triangles.st) == 0
    cases = [
        (dict(points=TETRAHEDRON, triangles=[(0, 1, 4)]), ValueError, "indices must lie in 0 .. 3"),
        (dict(points=TETRAHEDRON, triangles=[(0.0, 1.0, 2.0)]), ValueError, "integer point indices"),
        (dict(points=TETRAHEDRON[:, :2], triangles=TETRAHEDRON_FACES), ValueError, "mesh points must have shape N x 3"),
        (dict(points=[(0, 0, 0), (1, 1, 1), (2, 2, 2)], triangles=[(0, 1, 2)]), ValueError, "triangle 0 has no area"),
        (dict(points=TETRAHEDRON, triangles=TETRAHEDRON_FACES, normals=np.zeros((4, 3))), ValueError, "non-zero"),
        (dict(points=TETRAHEDRON, triangles=TETRAHEDRON_FACES, st=np.zeros((3, 2))), ValueError, "mesh st must have shape 4 x 2"),
        (dict(points=np.full((4, 3), np.nan), triangles=TETRAHEDRON_FACES), ValueError, "finite"),
    ]
    for arguments, error, message in cases:
        with pytest.raises(error, match=message):
            SceneBuilder().mesh(**arguments)
