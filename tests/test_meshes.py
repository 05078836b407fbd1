"""Triangle meshes: the UsdGeomMesh reader, the IR table and the watertight triangle shape."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest

from whitted.cli import main
from whitted.compiler import compile_file
from whitted.core import ir
from whitted.core.image_io import read_image
from whitted.tracer import render
from whitted.tracer.intersect import nearest_hits, point_errors, surface_geometry
from whitted.tracer.scene import build_render_scene
from whitted.tracer.shading import offset_origins
from whitted.tracer.shapes import SHAPES
from whitted.tracer.shapes.base import Hits, Leaving
from whitted.tracer.shapes.triangles import DRAWN_TRIANGLES_PER_MESH, all_pairs_t, watertight_t
from whitted.tracer.uv import surface_uv

from conftest import SCENES, make_ir

TRIANGLES = SHAPES["triangles"]
ICOSPHERE = SCENES / "mesh_icosphere.usda"


@pytest.fixture(scope="module")
def icosphere_ir():
    return compile_file(ICOSPHERE)


def mesh_rows(scene: ir.SceneIR, prim: str) -> np.ndarray:
    return np.flatnonzero(scene.triangles.prim == scene.prim_paths.index(prim))


def closed_mesh(scene: ir.SceneIR, prim: str = "/World/Flat", precision: str = "float64"):
    """The render arrays of one closed mesh of the icosphere scene alone (world coordinates), and its centre."""
    rows = mesh_rows(scene, prim)
    table = scene.triangles
    alone = dataclasses.replace(table, **{name: getattr(table, name)[rows] if len(getattr(table, name)) else getattr(table, name)
                                          for name in ("vertices", "normals", "st", "material", "prim")})
    arrays = TRIANGLES.build(alone, np.float64 if precision == "float64" else np.float32)
    return arrays, alone.vertices.reshape(-1, 3).mean(axis=0)


def quad_usda(extra: str = "", prim_extra: str = "", name: str = "Quad") -> str:
    """A unit quad in the z = 0 plane, facing +z, as two faces (a triangle fan of 4 corners each is 2 triangles)."""
    return f'''
    def Mesh "{name}" (prepend apiSchemas = ["MaterialBindingAPI"])
    {{
        point3f[] points = [(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0), (0, -1, 0), (0, 1, 0)]
        int[] faceVertexCounts = [4, 4]
        int[] faceVertexIndices = [0, 4, 5, 3, 4, 1, 2, 5]
        uniform token subdivisionScheme = "none"
        {prim_extra}
    }}
    {extra}
    '''


# --------------------------------------------------------------------------- the watertight test


def sphere_edges(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The edges shared by two triangles of a closed mesh, as ``(a (E, 3), b (E, 3))`` end points."""
    corners = vertices.reshape(-1, 3)
    keys = {}
    for tri in range(len(vertices)):
        for k in range(3):
            a, b = vertices[tri, k], vertices[tri, (k + 1) % 3]
            keys.setdefault(tuple(sorted((tuple(a), tuple(b)))), []).append(tri)
    shared = [edge for edge, tris in keys.items() if len(tris) == 2]
    assert len(shared) == len(corners) // 2  # closed: every edge has exactly two triangles
    return np.array([e[0] for e in shared]), np.array([e[1] for e in shared])


@pytest.mark.parametrize("precision", ["float64", "float32"])
def test_rays_through_shared_edges_and_vertices_never_pass_through(icosphere_ir, precision):
    arrays, centre = closed_mesh(icosphere_ir, precision=precision)
    a, b = sphere_edges(icosphere_ir.triangles.vertices[mesh_rows(icosphere_ir, "/World/Flat")])
    s = np.linspace(0, 1, 11)  # s = 0 and 1 are the shared vertices
    targets = (a[:, None, :] + s[None, :, None] * (b - a)[:, None, :]).reshape(-1, 3)
    rng = np.random.default_rng(11)
    dtype = arrays.vertices.dtype
    for origin in (centre, centre + rng.uniform(-0.2, 0.2, size=(len(targets), 3))):  # from inside, to every edge point
        origins = np.broadcast_to(origin, targets.shape).astype(dtype)
        directions = targets - origins
        directions = (directions / np.linalg.norm(directions, axis=1, keepdims=True)).astype(dtype)
        t = all_pairs_t(arrays, origins, directions, None)
        assert np.all(np.isfinite(t).any(axis=1)), "a ray from inside a closed mesh escaped through an edge or vertex"
        # ... and from outside, through the same points: every ray enters (it crosses the surface at least twice).
        outside = (origins + 5 * directions).astype(dtype)
        crossings = np.isfinite(all_pairs_t(arrays, outside, -directions, None)).sum(axis=1)
        assert np.all(crossings >= 2)


def test_the_watertight_test_is_exact_on_an_edge_where_a_naive_test_leaks():
    """Two triangles sharing the edge x = y; rays straight down on it, at coordinates with rounding in them."""
    vertices = np.array([[(0, 0, 0), (1, 0, 0), (1, 1, 0)], [(0, 0, 0), (1, 1, 0), (0, 1, 0)]], dtype=np.float64) * 0.1 + 0.3
    s = np.linspace(0.001, 0.999, 5001)
    point = 0.3 + 0.1 * np.stack([s, s, np.zeros_like(s)], axis=1)
    origins, directions = point + (0, 0, 1), np.tile((0.0, 0.0, -1.0), (len(s), 1))
    t = watertight_t(origins[:, None, :], directions[:, None, :], vertices[None], kz=2)
    assert np.all(np.isfinite(t).any(axis=1))


def test_random_hits_on_the_flat_icosphere_lie_between_its_inner_and_outer_sphere(icosphere_ir):
    arrays, centre = closed_mesh(icosphere_ir)
    v = arrays.vertices
    inner = np.abs(np.einsum("pk,pk->p", v[:, 0] - centre, arrays.normal)).min()  # nearest face plane
    rng = np.random.default_rng(5)
    directions = rng.normal(size=(2000, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    aim = centre + rng.uniform(-0.5, 0.5, size=(2000, 3))
    origins = aim - 6 * directions
    hit = nearest_of_mesh(arrays, origins, directions)
    distance = np.linalg.norm(origins + hit[:, None] * directions - centre, axis=1)
    assert np.all(distance >= inner - 1e-12) and np.all(distance <= 1 + 1e-12)
    assert inner > 0.98  # 320 faces: within 2% of the unit sphere


def nearest_of_mesh(arrays, origins, directions):
    found = TRIANGLES.nearest(arrays, origins, directions)
    assert np.all(np.isfinite(found.t))
    return found.t


@pytest.mark.parametrize("dtype", [np.float64, np.float32])
def test_pairwise_and_all_pairs_give_the_same_bits(icosphere_ir, dtype):
    scene = build_render_scene(icosphere_ir, "float64" if dtype == np.float64 else "float32")
    arrays = scene.primitives["triangles"]
    count = TRIANGLES.count(arrays)
    rng = np.random.default_rng(2)
    n = 3000
    origins = rng.uniform(-4, 4, size=(n, 3)).astype(dtype)
    target = arrays.vertices[rng.integers(0, count, n)].mean(axis=1) + rng.normal(scale=0.05, size=(n, 3)).astype(dtype)
    directions = (target - origins).astype(dtype)
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    index = rng.integers(0, count, n)
    index[: n // 2] = np.argmin(np.linalg.norm(arrays.vertices.mean(axis=1)[None] - target[: n // 2, None], axis=2), axis=1)
    leaving = Leaving(np.where(rng.random(n) < 0.3, index, rng.integers(-1, count, n)), np.zeros(n, dtype=bool))
    every = all_pairs_t(arrays, origins, directions, leaving)
    pairs = TRIANGLES.nearest_pairs(arrays, origins, directions, index, leaving)
    np.testing.assert_array_equal(pairs.t, every[np.arange(n), index])
    assert pairs.t.dtype == dtype and np.isfinite(pairs.t).sum() > n // 6  # many real hits among them
    assert np.array_equal(pairs.index, index) and pairs.leaf is None and pairs.flip is None
    t_max = rng.uniform(0, 12, n).astype(dtype)
    (crossings,) = TRIANGLES.crossings(arrays, origins, directions, t_max, leaving)
    count_pairs, material = TRIANGLES.crossing_pairs(arrays, origins, directions, t_max, index, leaving)
    np.testing.assert_array_equal(count_pairs, crossings.count[np.arange(n), index])
    assert count_pairs.dtype == np.int8 and np.array_equal(material, arrays.material[index])


def test_bounds_hold_every_corner_in_the_render_space_and_dtype(icosphere_ir):
    scene = build_render_scene(icosphere_ir, "float32")
    arrays = scene.primitives["triangles"]
    lo, hi = TRIANGLES.bounds(arrays)
    assert lo.dtype == hi.dtype == np.float32 and lo.shape == (TRIANGLES.count(arrays), 3)
    assert np.all(arrays.vertices >= lo[:, None]) and np.all(arrays.vertices <= hi[:, None])
    # camera-relative: the eye is the origin
    np.testing.assert_allclose(lo.min(axis=0), icosphere_ir.triangles.vertices.reshape(-1, 3).min(axis=0) - icosphere_ir.camera.eye, atol=1e-5)


def test_a_ray_leaving_a_triangle_skips_it_and_starts_clear_of_its_neighbours(icosphere_ir):
    """Rays leave points near the edges and corners of the convex icosphere outward: none may meet the sphere again."""
    scene = build_render_scene(icosphere_ir)
    arrays = scene.primitives["triangles"]
    rows = mesh_rows(icosphere_ir, "/World/Flat")
    rng = np.random.default_rng(8)
    n = 4000
    index = rng.choice(rows, n)
    weights = rng.dirichlet((0.05, 0.05, 0.05), n)  # mostly right by an edge or a corner
    points = np.einsum("nc,nck->nk", weights, arrays.vertices[index])
    first = scene.kind_offsets["triangles"]
    hits = Hits(np.ones(n), index + first)
    points, normals = surface_geometry(scene, points, np.zeros_like(points), dataclasses.replace(hits, t=np.zeros(n)))
    error = point_errors(scene, hits, points)
    assert np.all(error > 0)
    directions = rng.normal(size=(n, 3))
    directions = np.where((np.einsum("nk,nk->n", directions, normals) < 0)[:, None], -directions, directions)
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    tangentish = np.abs(np.einsum("nk,nk->n", directions, normals)) < 1e-3
    origins = offset_origins(points, normals, np.ones(n), error)
    again = nearest_hits(scene, origins, directions, Leaving(index + first, np.zeros(n, dtype=bool)))
    on_flat = np.isin(again.primitive - first, rows)
    assert not np.any(on_flat & ~tangentish)


# --------------------------------------------------------------------------- normals, st, materials


def test_flat_triangles_show_their_geometric_normal_and_smooth_ones_the_sphere_normal(icosphere_ir):
    scene = build_render_scene(icosphere_ir, camera_relative=False)
    arrays = scene.primitives["triangles"]
    first = scene.kind_offsets["triangles"]
    for prim, centre_x in (("/World/Flat", -1.3), ("/World/Smooth", 1.3)):
        rows = mesh_rows(icosphere_ir, prim)
        rng = np.random.default_rng(1)
        index = rng.choice(rows, 500)
        points = np.einsum("nc,nck->nk", rng.dirichlet((1, 1, 1), 500), arrays.vertices[index])
        _, normals = TRIANGLES.surface(arrays, index, Hits(np.ones(500), index + first), points)
        radial = points - (centre_x, 1.0, 0.0)
        radial /= np.linalg.norm(radial, axis=1, keepdims=True)
        if prim == "/World/Flat":
            np.testing.assert_array_equal(normals, arrays.normal[index])
            assert np.degrees(np.arccos(np.einsum("nk,nk->n", normals, radial).min())) > 3  # facets show
        else:
            np.testing.assert_allclose(np.einsum("nk,nk->n", normals, radial), 1, atol=2e-3)  # round
    # The geometric normals point out of the closed mesh.
    centre = icosphere_ir.triangles.vertices[mesh_rows(icosphere_ir, "/World/Flat")].reshape(-1, 3).mean(axis=0)
    outward = np.einsum("pk,pk->p", arrays.vertices[mesh_rows(icosphere_ir, "/World/Flat"), 0] - centre, arrays.normal[mesh_rows(icosphere_ir, "/World/Flat")])
    assert np.all(outward > 0)


def test_optional_columns_are_absent_or_one_row_per_triangle(icosphere_ir, usda, tmp_path):
    t = icosphere_ir.triangles
    assert len(t.normals) == len(t.material) and len(t.st) == 0  # the smooth sphere brings normals for every triangle
    flat = mesh_rows(icosphere_ir, "/World/Flat")
    geometric = np.cross(t.vertices[flat, 1] - t.vertices[flat, 0], t.vertices[flat, 2] - t.vertices[flat, 0])
    np.testing.assert_allclose(t.normals[flat], np.repeat((geometric / np.linalg.norm(geometric, axis=1, keepdims=True))[:, None], 3, 1))
    only_flat = compile_file(usda(quad_usda()))
    assert only_flat.triangles.normals.shape == (0, 3, 3) and only_flat.triangles.st.shape == (0, 3, 2)
    assert only_flat.triangles.vertices.shape == (4, 3, 3) and "triangles" in only_flat.features
    path = ir.save(icosphere_ir, tmp_path / "ico.npz")
    loaded = ir.load(path)
    np.testing.assert_array_equal(loaded.triangles.vertices, t.vertices)
    assert loaded.triangles.st.shape == (0, 3, 2)
    with pytest.raises(ir.IRError, match="one per triangle"):
        ir.validate(dataclasses.replace(icosphere_ir, triangles=dataclasses.replace(t, st=np.zeros((3, 3, 2)))))
    with pytest.raises(ir.IRError, match="must span an area"):
        squashed = t.vertices.copy()
        squashed[0, 2] = squashed[0, 1]
        ir.validate(dataclasses.replace(icosphere_ir, triangles=dataclasses.replace(t, vertices=squashed)))


CHECKER = '''
def Material "Check" (prepend apiSchemas = ["WhittedMaterialAPI"])
{
    float whitted:ka = 1
    float whitted:kd = 0
    color3f whitted:diffuseColor.connect = </Check/Pattern.outputs:rgb>
    def Shader "Pattern"
    {
        uniform token info:id = "whitted:checker"
        color3f inputs:colorA = (1, 0, 0)
        color3f inputs:colorB = (0, 0, 1)
        float2 inputs:st.connect = </Check/Tiling.outputs:result>
        float3 outputs:rgb
    }
    def Shader "Tiling"
    {
        uniform token info:id = "UsdTransform2d"
        float2 inputs:scale = (2, 2)
        float2 outputs:result
    }
}
def Camera "Cam"
{
    double3 xformOp:translate = (0, 0, 4)
    uniform token[] xformOpOrder = ["xformOp:translate"]
}
'''


@pytest.mark.parametrize("interpolation", ["faceVarying", "vertex"])
def test_st_are_interpolated_into_the_texture(usda, interpolation):
    if interpolation == "vertex":
        st = "texCoord2f[] primvars:st = [(0, 0), (1, 0), (1, 1), (0, 1), (0.5, 0), (0.5, 1)] (interpolation = \"vertex\")"
    else:
        st = ('texCoord2f[] primvars:st = [(0, 0), (0.5, 0), (0.5, 1), (0, 1), (0.5, 0), (1, 0), (1, 1), (0.5, 1)] '
              '(interpolation = "faceVarying")')
    scene = compile_file(usda(quad_usda(CHECKER, st + "\n        rel material:binding = </Check>")))
    assert scene.triangles.st.shape == (4, 3, 2)
    image = render(scene.with_settings(width=40, height=40), progress=False).image
    # The quad spans the middle of the view; the checker's 2 x 2 cells alternate red and blue, t up the image.
    h, w, _ = image.shape
    quadrant = lambda fx, fy: image[int(h * fy), int(w * fx)]  # noqa: E731
    low_left, low_right, up_left, up_right = quadrant(0.4, 0.6), quadrant(0.6, 0.6), quadrant(0.4, 0.4), quadrant(0.6, 0.4)
    assert np.allclose(low_left, up_right) and np.allclose(low_right, up_left)
    assert not np.allclose(low_left, low_right)
    assert {tuple(np.round(c, 6)) for c in (low_left, low_right)} == {(1.0, 0.0, 0.0), (0.0, 0.0, 1.0)}


def test_uv_rate_is_the_st_area_over_the_world_area(usda):
    st = 'texCoord2f[] primvars:st = [(0, 0), (1, 0), (1, 1), (0, 1), (0.5, 0), (0.5, 1)] (interpolation = "vertex")'
    scene = build_render_scene(compile_file(usda(quad_usda(prim_extra=st))), camera_relative=False)
    arrays = scene.primitives["triangles"]
    np.testing.assert_allclose(arrays.uv_per_world, 0.5)  # st spans 1 over 2 world units on each axis
    index = np.array([0, 1, 2, 3])
    points = arrays.vertices[index].mean(axis=1)
    hits = Hits(np.ones(4), index + scene.kind_offsets["triangles"])
    uv, rate, _, _ = surface_uv(scene, hits, points)
    np.testing.assert_allclose(uv, (points[:, :2] + 1) / 2, atol=1e-12)


def test_a_material_bind_subset_gives_its_faces_its_material(usda):
    text = quad_usda('''
    def Material "Red" (prepend apiSchemas = ["WhittedMaterialAPI"])
    {
        color3f whitted:diffuseColor = (1, 0, 0)
    }
    def Material "Blue" (prepend apiSchemas = ["WhittedMaterialAPI"])
    {
        color3f whitted:diffuseColor = (0, 0, 1)
    }
    ''', '''rel material:binding = </Blue>
        uniform token subsetFamily:materialBind:familyType = "nonOverlapping"
        def GeomSubset "Right" (prepend apiSchemas = ["MaterialBindingAPI"])
        {
            uniform token elementType = "face"
            uniform token familyName = "materialBind"
            int[] indices = [1]
            rel material:binding = </Red>
        }''')
    scene = compile_file(usda(text))
    names = [scene.materials.names[m] for m in scene.triangles.material]
    assert names == ["/Blue", "/Blue", "/Red", "/Red"]  # face 0 (left) then face 1 (right), two triangles each
    assert not [w for w in scene.warnings if "unread" in w], scene.warnings


def test_left_handed_and_mirrored_meshes_keep_the_outward_side(usda):
    def normal(prim_extra):
        scene = compile_file(usda(quad_usda(prim_extra=prim_extra)))
        v = scene.triangles.vertices
        n = np.cross(v[:, 1] - v[:, 0], v[:, 2] - v[:, 0])
        return n / np.linalg.norm(n, axis=1, keepdims=True)

    np.testing.assert_allclose(normal(""), np.tile((0, 0, 1), (4, 1)))
    np.testing.assert_allclose(normal('uniform token orientation = "leftHanded"'), np.tile((0, 0, -1), (4, 1)))
    mirror = 'double3 xformOp:scale = (-1, 1, 1)\n        uniform token[] xformOpOrder = ["xformOp:scale"]'
    np.testing.assert_allclose(normal(mirror), np.tile((0, 0, 1), (4, 1)))  # the mirror keeps +z the outward side
    np.testing.assert_allclose(normal('uniform token orientation = "leftHanded"\n' + mirror), np.tile((0, 0, -1), (4, 1)))


def test_a_flipped_winding_keeps_each_corner_its_own_normal_and_st(usda):
    """Reversing a triangle's corners (leftHanded) must carry their normals and st along with their points."""
    per_point = (' normal3f[] normals = [(-1, -1, 1), (1, -1, 1), (1, 1, 1), (-1, 1, 1), (0, -1, 1), (0, 1, 1)] '
                 '(interpolation = "vertex")\n'
                 '        texCoord2f[] primvars:st = [(0, 0), (1, 0), (1, 1), (0, 1), (0.5, 0), (0.5, 1)] (interpolation = "vertex")\n'
                 '        uniform token orientation = "leftHanded"')
    t = compile_file(usda(quad_usda(prim_extra=per_point))).triangles
    corner = t.vertices[:, :, :2]  # the quad's points are (x, y, 0), so each corner's st is ((x + 1) / 2, (y + 1) / 2)
    np.testing.assert_allclose(t.st, (corner + 1) / 2, atol=1e-7)
    expected = np.concatenate([corner, np.ones(corner.shape[:2] + (1,))], axis=2)  # and its normal is (x, y, 1), unit
    np.testing.assert_allclose(t.normals, expected / np.linalg.norm(expected, axis=2, keepdims=True), atol=1e-7)


def test_transforms_and_normals_go_to_world_space(usda):
    transform = ('double3 xformOp:translate = (1, 2, 3)\n        float xformOp:rotateY = 90\n'
                 '        double3 xformOp:scale = (2, 1, 1)\n'
                 '        uniform token[] xformOpOrder = ["xformOp:translate", "xformOp:rotateY", "xformOp:scale"]\n'
                 '        normal3f[] normals = [(1, 0, 1), (1, 0, 1), (1, 0, 1), (1, 0, 1), (1, 0, 1), (1, 0, 1)] (interpolation = "vertex")')
    scene = compile_file(usda(quad_usda(prim_extra=transform)))
    rotate = np.array([[0, 0, 1], [0, 1, 0], [-1, 0, 0]], dtype=float)
    linear = rotate @ np.diag([2.0, 1, 1])
    points = np.array([(-1, -1, 0), (1, -1, 0), (1, 1, 0), (-1, 1, 0), (0, -1, 0), (0, 1, 0)], dtype=float)
    world = points @ linear.T + (1, 2, 3)
    np.testing.assert_allclose(scene.triangles.vertices[0], world[[0, 4, 5]], atol=1e-12)
    expected = np.linalg.inv(linear).T @ np.array([1.0, 0, 1])
    np.testing.assert_allclose(scene.triangles.normals, np.broadcast_to(expected / np.linalg.norm(expected), (4, 3, 3)), atol=1e-12)


def test_uniform_normals_and_indexed_primvars_are_flattened(usda):
    normals = ('normal3f[] primvars:normals = [(0, 0, 1), (0, 1, 1)] (interpolation = "uniform")\n'
               '        int[] primvars:normals:indices = [1, 0]')
    scene = compile_file(usda(quad_usda(prim_extra=normals)))
    n = scene.triangles.normals
    np.testing.assert_allclose(n[:2], np.broadcast_to(np.array([0, 1, 1]) / np.sqrt(2), (2, 3, 3)))  # face 0 -> value 1
    np.testing.assert_allclose(n[2:], np.broadcast_to((0, 0, 1), (2, 3, 3)))
    # The tilted normal of face 0 shades it (it is not taken for a flat triangle); face 1's is its geometric normal.
    arrays = TRIANGLES.build(scene.triangles, np.float64)
    index = np.arange(4)
    points = arrays.vertices.mean(axis=1)
    _, shading = TRIANGLES.surface(arrays, index, Hits(np.ones(4), index), points)
    np.testing.assert_allclose(shading[:2], np.broadcast_to(np.array([0, 1, 1]) / np.sqrt(2), (2, 3)))
    np.testing.assert_array_equal(shading[2:], arrays.normal[2:])
    assert not [w for w in scene.warnings if "unread" in w], scene.warnings


def test_subdivision_is_not_applied_and_says_so_once(usda):
    text = quad_usda().replace('uniform token subdivisionScheme = "none"', "")
    scene = compile_file(usda(text))
    (warning,) = [w for w in scene.warnings if "subdivision" in w]
    assert "/Quad" in warning and "catmullClark" in warning and "control mesh" in warning
    assert not [w for w in compile_file(usda(quad_usda(), "plain.usda")).warnings if "subdivision" in w]


def test_triangles_without_area_are_dropped_with_a_warning(usda):
    text = '''
    def Mesh "Sliver"
    {
        point3f[] points = [(0, 0, 0), (1, 0, 0), (2, 0, 0), (0, 1, 0)]
        int[] faceVertexCounts = [3, 3]
        int[] faceVertexIndices = [0, 1, 2, 0, 1, 3]
        uniform token subdivisionScheme = "none"
    }
    '''
    scene = compile_file(usda(text))
    assert len(scene.triangles.material) == 1
    assert any("/Sliver" in w and "1 of 2 triangles have no area" in w for w in scene.warnings)


# --------------------------------------------------------------------------- precision, drawings, the command line


def test_float32_stays_float32(icosphere_ir):
    scene = build_render_scene(icosphere_ir, "float32")
    arrays = scene.primitives["triangles"]
    assert all(getattr(arrays, name).dtype == np.float32 for name in ("vertices", "normal", "dual1", "dual2", "corner_normals", "uv_per_world"))
    n = 64
    rng = np.random.default_rng(4)
    origins = np.zeros((n, 3), np.float32)
    directions = (arrays.vertices[rng.integers(0, TRIANGLES.count(arrays), n)].mean(axis=1)).astype(np.float32)
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    found = TRIANGLES.nearest(arrays, origins, directions)
    assert found.t.dtype == np.float32 and np.isfinite(found.t).all()
    index = found.index
    hits = Hits(found.t, index)
    points = origins + found.t[:, None] * directions
    surface_points, normals = TRIANGLES.surface(arrays, index, hits, points)
    assert surface_points.dtype == normals.dtype == np.float32
    assert TRIANGLES.point_error(arrays, index, hits, surface_points).dtype == np.float32
    uv = TRIANGLES.uv(arrays, index, hits, surface_points)
    assert all(a.dtype == np.float32 for a in uv)
    (crossings,) = TRIANGLES.crossings(arrays, origins, directions, np.full(n, 100, np.float32))
    assert crossings.count.dtype == np.int8
    image32 = render(icosphere_ir.with_settings(width=40, height=30), precision="float32", progress=False).image
    image64 = render(icosphere_ir.with_settings(width=40, height=30), progress=False).image
    assert image32.dtype == np.float32 and np.isfinite(image32).all()
    assert np.mean(np.abs(image32 - image64) > 1e-3) < 0.01


def test_a_big_mesh_is_drawn_as_its_bounding_box():
    rng = np.random.default_rng(0)
    count = DRAWN_TRIANGLES_PER_MESH + 1
    base = rng.uniform(-1, 1, size=(count, 1, 3))
    vertices = base + np.array([[0, 0, 0], [0.01, 0, 0], [0, 0.01, 0]])
    scene = make_ir()
    table = ir.make_table("triangles", vertices=vertices, normals=np.zeros((0, 3, 3)), st=np.zeros((0, 3, 2)),
                          material=np.zeros(count), prim=np.full(count, len(scene.prim_paths)))
    scene = ir.validate(dataclasses.replace(scene, triangles=table, prim_paths=scene.prim_paths + ("/Big",)))
    drawn = TRIANGLES.drawables(scene.triangles, scene.prim_paths, scene.materials.diffuse_color)
    assert len(drawn) == 6 and {d["role"] for d in drawn} == {"operand"} and {d["prim"] for d in drawn} == {"/Big"}
    corners = np.concatenate([d["points"] for d in drawn])
    np.testing.assert_allclose(corners.min(axis=0), vertices.reshape(-1, 3).min(axis=0))
    small = ir.validate(dataclasses.replace(scene, triangles=dataclasses.replace(table, vertices=vertices[:3], material=table.material[:3], prim=table.prim[:3])))
    drawn = TRIANGLES.drawables(small.triangles, small.prim_paths, small.materials.diffuse_color)
    assert len(drawn) == 3 and drawn[0]["shape"] == "polygon" and np.allclose(drawn[0]["points"], vertices[0])


def test_whitted_render_and_trace_a_mesh_scene(tmp_path, capsys):
    out = tmp_path / "ico.png"
    assert main(["render", str(ICOSPHERE), "-o", str(out), "--width", "40", "--quiet"]) == 0
    image, _ = read_image(out)
    assert image.shape[:2] == (30, 40) and image.std() > 0.05
    assert main(["trace", str(ICOSPHERE), "--pixel", "12", "14", "--width", "40", "--with-scene", "-o", str(tmp_path / "t")]) == 0
    written = sorted(p.name for p in (tmp_path / "t").iterdir())
    assert {"mesh_icosphere.px12_14.tree.json", "mesh_icosphere.px12_14.svg", "mesh_icosphere.px12_14.tree.ply"} <= set(written), written
    assert any(name.endswith(".scene.ply") for name in written)
    snapshot = json.loads((tmp_path / "t" / "mesh_icosphere.px12_14.tree.json").read_text())
    polygons = [o for o in snapshot["scene"]["objects"] if o["shape"] == "polygon" and o["prim"] == "/World/Flat"]
    assert len(polygons) == 320
    assert main(["validate-trace", str(tmp_path / "t" / "mesh_icosphere.px12_14.tree.json")]) == 0
    svg = (tmp_path / "t" / "mesh_icosphere.px12_14.svg").read_text()
    assert svg.count("<polygon") >= 640
    capsys.readouterr()


def test_the_teapot_compiles_to_its_triangles_and_renders_a_few_pixels():
    scene = compile_file(SCENES / "mesh_teapot.usda")
    t = scene.triangles
    assert len(t.material) == 102_080 and t.normals.shape == (102_080, 3, 3) and not scene.warnings
    assert scene.settings.max_depth == 3 and (scene.settings.width, scene.settings.height) == (640, 480)
    assert scene.prim_paths[t.prim[0]] == "/World/Teapot"
    lo, hi = t.vertices.reshape(-1, 3).min(axis=0), t.vertices.reshape(-1, 3).max(axis=0)
    np.testing.assert_allclose(lo[1], 0, atol=1e-6)  # it stands on the floor
    np.testing.assert_allclose(hi[1], 3.15, atol=1e-3)
    result = render(scene.with_settings(width=4, height=3), progress=False)
    assert np.isfinite(result.image).all() and result.stats["primary"] == 12
    # The float32 advice calls it safe, and it is: the same few pixels in float32.
    single = render(scene.with_settings(width=4, height=3), precision="float32", progress=False)
    np.testing.assert_allclose(single.image, result.image, atol=1e-4)
    # The binary mesh layer is one of the scene's inputs, so golden manifests hash it.
    from whitted.compiler.inputs import composed_files

    assert {p.name for p in composed_files(SCENES / "mesh_teapot.usda", None)} == {"mesh_teapot.usda", "teapot.usdc"}


def test_all_pairs_temporaries_stay_bounded_for_a_big_mesh():
    """20 rays against 100,000 triangles: 2 million pairs, worked through in blocks, not all at once."""
    import tracemalloc

    rng = np.random.default_rng(9)
    count, n = 100_000, 20
    base = rng.uniform(-1, 1, size=(count, 1, 3))
    vertices = base + rng.uniform(-0.01, 0.01, size=(count, 3, 3))
    table = ir.make_table("triangles", vertices=vertices, normals=np.zeros((0, 3, 3)), st=np.zeros((0, 3, 2)),
                          material=np.zeros(count), prim=np.zeros(count))
    arrays = TRIANGLES.build(table, np.float64)
    origins = np.tile((0.0, 0.0, 5.0), (n, 1))
    directions = np.tile((0.0, 0.0, -1.0), (n, 1)) + rng.normal(scale=0.05, size=(n, 3))
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    tracemalloc.start()
    try:
        t = all_pairs_t(arrays, origins, directions, None)
        _, peak = tracemalloc.get_traced_memory()
    finally:
        tracemalloc.stop()
    assert np.isfinite(t).any()
    temporaries = peak - t.nbytes
    assert temporaries < 64 * 2**20, f"{temporaries / 2**20:.0f} MiB of temporaries"  # all pairs at once: some 500 MiB
