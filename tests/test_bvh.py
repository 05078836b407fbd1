"""The BVH: a valid tree, and the same hits, shadows and images as testing every primitive, bit for bit."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from whitted.compiler import compile_file
from whitted.core import ir
from whitted.tracer.bvh import BVH_MIN_PRIMITIVES, MAX_LEAF, build_bvh
from whitted.tracer.intersect import nearest_hits, point_errors, surface_geometry
from whitted.tracer.renderer import render_rows
from whitted.tracer.scene import build_render_scene
from whitted.tracer.shading import offset_origins, transmittance
from whitted.tracer.shapes import SHAPES
from whitted.tracer.shapes.base import Leaving

from conftest import SCENES, make_ir

GLASS = {"kt": 0.7, "kd": 0.2, "ks": 0.1}
SMOKE = {"kt": 0.35, "kd": 0.5}


def random_rotation(rng) -> np.ndarray:
    q, r = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.diag(r))


def with_csg_copies(scene: ir.SceneIR, source: ir.Csg, copies: int, rng) -> ir.SceneIR:
    """``scene`` with ``copies`` of every solid of ``source``, each moved by a random similarity."""
    tables, paths = [], list(scene.prim_paths)
    nodes = leaves = 0
    for copy in range(copies):
        move = np.eye(4)
        move[:3, :3] = random_rotation(rng) * rng.uniform(0.3, 0.8)
        move[:3, 3] = rng.uniform(-4, 4, 3)
        to_world = move @ source.leaf_object_to_world
        operation = source.node_op != ir.CSG_LEAF
        first_path = len(paths)
        paths += [f"/csg{copy}_{i}" for i in range(len(source.prim) + len(source.leaf_prim))]
        tables.append(dataclasses.replace(
            source,
            node_left=np.where(operation, source.node_left + nodes, -1).astype(np.int32),
            node_right=np.where(operation, source.node_right + nodes, -1).astype(np.int32),
            node_leaf=np.where(operation, -1, source.node_leaf + leaves).astype(np.int32),
            leaf_object_to_world=to_world,
            leaf_world_to_object=np.linalg.inv(to_world),
            leaf_material=(np.arange(len(source.leaf_material)) % len(scene.materials.kd)).astype(np.int32),
            leaf_prim=(first_path + len(source.prim) + np.arange(len(source.leaf_prim))).astype(np.int32),
            first_node=(source.first_node + nodes).astype(np.int32),
            root=(source.root + nodes).astype(np.int32),
            prim=(first_path + np.arange(len(source.prim))).astype(np.int32),
        ))
        nodes += len(source.node_op)
        leaves += len(source.leaf_prim)
    joined = {f.name: np.concatenate([getattr(t, f.name) for t in tables]) for f in dataclasses.fields(ir.Csg)}
    return ir.validate(dataclasses.replace(scene, csg=ir.Csg(**joined), prim_paths=tuple(paths)))


def mixed_scene(seed: int, count: int = 40, csg_copies: int = 3, **settings) -> ir.SceneIR:
    """Random spheres, ellipsoids, bounded planes (some coplanar, some repeated) and CSG solids, glass among them."""
    rng = np.random.default_rng(seed)
    spheres = [(tuple(rng.uniform(-4, 4, 3)), float(rng.uniform(0.2, 1.0)), int(rng.integers(3))) for _ in range(count)]
    spheres += spheres[:2]  # the same sphere twice: ties go to the lower id
    ellipsoids = []
    for _ in range(count // 2):
        to_world = np.eye(4)
        to_world[:3, :3] = random_rotation(rng) @ np.diag(rng.uniform(0.1, 1.2, 3))
        to_world[:3, 3] = rng.uniform(-4, 4, 3)
        ellipsoids.append((to_world, int(rng.integers(3))))
    planes = [((0, -4.5, 0), (3, 0, 0), (0, 0, 3), (0, 1, 0), 0), ((3, -4.5, 0), (3, 0, 0), (0, 0, 3), (0, 1, 0), 1)]
    for _ in range(count // 2):
        u, v = rng.normal(size=(2, 3)) * rng.uniform(0.2, 1.5)
        planes.append((tuple(rng.uniform(-4, 4, 3)), tuple(u), tuple(v), tuple(np.cross(u, v)), int(rng.integers(3))))
    scene = make_ir(
        spheres=spheres, ellipsoids=ellipsoids, planes=planes, materials=[{}, GLASS, SMOKE],
        lights=[("point", (2, 9, 6), (1, 1, 1))], **settings,
    )
    return with_csg_copies(scene, compile_file(SCENES / "csg_showcase.usda").csg, csg_copies, rng) if csg_copies else scene


def both(scene: ir.SceneIR, precision: str = "float64"):
    """The render scene without and with a BVH."""
    return (build_render_scene(scene, precision, camera_relative=False, accelerate=False),
            build_render_scene(scene, precision, camera_relative=False, accelerate=True))


def random_rays(n: int, seed: int, dtype=np.float64, spread: float = 7.0):
    rng = np.random.default_rng(seed)
    origins = rng.uniform(-spread, spread, (n, 3))
    directions = rng.normal(size=(n, 3))
    directions[: n // 8, 1:] = 0  # axis-parallel rays: zero direction components
    directions /= np.linalg.norm(directions, axis=1, keepdims=True)
    return origins.astype(dtype), directions.astype(dtype)


def assert_same_hits(a, b):
    assert np.array_equal(a.t, b.t)
    assert np.array_equal(a.primitive, b.primitive)
    assert (a.leaf is None) == (b.leaf is None)
    if a.leaf is not None:
        assert np.array_equal(a.leaf, b.leaf) and np.array_equal(a.flip, b.flip)


def rays_from_hits(scene, origins, directions, seed):
    """Secondary rays from the hits of ``origins``/``directions``: random directions, with their Leaving, as the renderer spawns them."""
    hits = nearest_hits(scene, origins, directions)
    hit = hits.hit
    sub = hits.subset(hit)
    points, normals = surface_geometry(scene, origins[hit], directions[hit], sub)
    rng = np.random.default_rng(seed)
    new = rng.normal(size=points.shape)
    new /= np.linalg.norm(new, axis=1, keepdims=True)
    new = new.astype(points.dtype)
    inward = np.einsum("ij,ij->i", new, normals) < 0
    side = np.where(inward, -1, 1).astype(points.dtype)
    start = offset_origins(points, normals, side, point_errors(scene, sub, points))
    return start, new, Leaving(sub.primitive, inward)


@pytest.mark.parametrize("precision", ["float64", "float32"])
@pytest.mark.parametrize("seed", [1, 2])
def test_the_bvh_finds_the_same_hits_as_every_primitive(seed, precision):
    brute, fast = both(mixed_scene(seed), precision)
    assert fast.bvh is not None and brute.bvh is None
    dtype = brute.dtype
    origins, directions = random_rays(4000, seed, dtype)
    hits = nearest_hits(brute, origins, directions)
    assert hits.hit.mean() > 0.2 and hits.leaf is not None and np.any(hits.leaf >= 0)  # CSG solids among the hits
    assert_same_hits(hits, nearest_hits(fast, origins, directions))
    starts, new, leaving = rays_from_hits(brute, origins, directions, seed)
    assert np.any(leaving.inward) and np.any(~leaving.inward)
    assert_same_hits(nearest_hits(brute, starts, new, leaving), nearest_hits(fast, starts, new, leaving))


@pytest.mark.parametrize("shadow_rule", ["opaque", "transmissive"])
def test_the_bvh_gives_the_same_shadows(shadow_rule):
    brute, fast = both(mixed_scene(3, shadow_rule=shadow_rule))
    origins, directions = random_rays(3000, 3)
    starts, toward, leaving = rays_from_hits(brute, origins, directions, 4)
    rng = np.random.default_rng(5)
    t_max = rng.uniform(0.5, 12, starts.shape[0])
    t_max[::5] = np.inf  # distant lights
    passed = transmittance(brute, starts, toward, t_max, leaving)
    assert np.any(passed == 0) and np.any(passed == 1)
    if shadow_rule == "transmissive":
        assert np.any((passed > 0) & (passed < 1))
    assert np.array_equal(passed, transmittance(fast, starts, toward, t_max, leaving))
    ends = np.full(origins.shape[0], 9.0)  # segments that start on no surface
    assert np.array_equal(transmittance(brute, origins, directions, ends), transmittance(fast, origins, directions, ends))


SHIPPED = sorted(p.name for p in SCENES.glob("*.usda"))


@pytest.mark.parametrize("name", SHIPPED)
def test_shipped_scenes_render_the_same_bytes_with_the_bvh(name):
    # Brute force over the teapot's 102,080 triangles costs some 7 ms a ray: its middle rows, where the pot is.
    width, height, rows = (40, 30, range(0, 30)) if name != "mesh_teapot.usda" else (40, 30, range(12, 18))
    scene = compile_file(SCENES / name).with_settings(width=width, height=height)
    brute, fast = (build_render_scene(scene, accelerate=a) for a in (False, True))
    image = render_rows(fast, rows)[0]
    assert image.std() > 0  # something is drawn in the rows compared
    assert np.array_equal(render_rows(brute, rows)[0], image)


def test_a_mixed_scene_renders_the_same_bytes_with_the_bvh_in_both_precisions():
    scene = mixed_scene(6, count=30, width=48, height=36, max_depth=3, shadow_rule="transmissive")
    for precision in ("float64", "float32"):
        brute, fast = (build_render_scene(scene, precision, accelerate=a) for a in (False, True))
        image = render_rows(brute, range(36))[0]
        assert image.std() > 0.01
        assert np.array_equal(image, render_rows(fast, range(36))[0])


def assert_valid_tree(bvh, lo, hi):
    """Every primitive in exactly one leaf, inside its leaf's box; every child box inside its parent's."""
    leaves = bvh.leaves
    assert np.all(bvh.count[leaves] <= MAX_LEAF)
    members = np.concatenate([bvh.primitives[bvh.first[k] : bvh.first[k] + bvh.count[k]] for k in leaves])
    assert np.array_equal(np.sort(members), np.arange(lo.shape[0]))
    for k in leaves:
        inside = bvh.primitives[bvh.first[k] : bvh.first[k] + bvh.count[k]]
        assert np.all(bvh.lo[k] <= lo[inside]) and np.all(hi[inside] <= bvh.hi[k])
    inner = np.flatnonzero(bvh.count == 0)
    for child in (bvh.first[inner], bvh.first[inner] + 1):
        assert np.all(bvh.lo[inner] <= bvh.lo[child]) and np.all(bvh.hi[child] <= bvh.hi[inner])
    reached = np.zeros(len(bvh.count), dtype=int)
    reached[0] = 1
    reached[bvh.first[inner]] += 1
    reached[bvh.first[inner] + 1] += 1
    assert np.all(reached == 1)  # a tree: every node has one parent, the root none


@pytest.mark.parametrize("case", ["random", "one", "one point", "zero size", "huge", "tiny", "a line"])
def test_the_tree_is_valid(case):
    rng = np.random.default_rng(11)
    centre = rng.uniform(-10, 10, (500, 3))
    size = rng.uniform(0, 1, (500, 3))
    if case == "one":
        centre, size = centre[:1], size[:1]
    elif case == "one point":
        centre, size = np.zeros((300, 3)), np.zeros((300, 3))
    elif case == "zero size":
        size = np.zeros_like(size)
    elif case == "huge":
        centre, size = centre * 1e150, size * 1e149
    elif case == "tiny":
        centre, size = centre * 1e-150, size * 1e-151
    elif case == "a line":
        centre[:, 1:] = 0
    lo, hi = centre - size, centre + size
    assert_valid_tree(build_bvh(lo, hi), lo, hi)


def test_the_tree_of_a_scene_holds_every_kind_in_global_ids():
    fast = both(mixed_scene(7))[1]
    boxes = [SHAPES[kind].bounds(arrays) for kind, arrays in fast.primitives.items()]
    lo, hi = np.concatenate([b[0] for b in boxes]), np.concatenate([b[1] for b in boxes])
    assert lo.shape[0] == sum(fast.kind_counts.values())
    assert_valid_tree(fast.bvh, lo, hi)


@pytest.mark.parametrize("case", ["one sphere", "one point", "far away", "tiny"])
def test_degenerate_scenes_hit_the_same(case):
    rng = np.random.default_rng(13)
    scale, shift = 1.0, np.zeros(3)
    if case == "one sphere":
        spheres = [((0, 0, 0), 1.0, 0)]
    elif case == "one point":  # every sphere has the same centre: one box for all
        spheres = [((0, 0, 0), float(r), 0) for r in rng.uniform(0.5, 2, 40)]
    else:
        scale, shift = (1e-6, np.zeros(3)) if case == "tiny" else (1.0, np.full(3, 1e7))
        spheres = [(tuple(c), float(r), 0) for c, r in zip(rng.uniform(-3, 3, (40, 3)) * scale + shift, rng.uniform(0.1, 1, 40) * scale)]
    brute, fast = both(make_ir(spheres=spheres))
    origins, directions = random_rays(2000, 14, spread=4 * scale)
    origins = origins + shift
    hits = nearest_hits(brute, origins, directions)
    assert hits.hit.any()
    assert_same_hits(hits, nearest_hits(fast, origins, directions))


def test_small_scenes_get_no_bvh_unless_asked():
    small = make_ir(spheres=[((0, 0, 0), 1.0, 0)] * 3)
    many = make_ir(spheres=[((i, 0, 0), 0.4, 0) for i in range(BVH_MIN_PRIMITIVES)])
    assert build_render_scene(small).bvh is None
    assert build_render_scene(small, accelerate=True).bvh is not None
    assert build_render_scene(many).bvh is not None
    assert build_render_scene(many, accelerate=False).bvh is None


@pytest.mark.parametrize("budget, merge", [(64, 1), (64, 1 << 13), (1 << 16, 1)])
def test_any_frontier_steps_give_the_same_hits(monkeypatch, budget, merge):
    from whitted.tracer import intersect

    brute, fast = both(mixed_scene(8, csg_copies=1, shadow_rule="transmissive"))
    origins, directions = random_rays(3000, 9)
    expected = nearest_hits(brute, origins, directions)
    ends = np.full(origins.shape[0], 6.0)
    passed = transmittance(brute, origins, directions, ends)
    monkeypatch.setattr(intersect, "FRONTIER_BUDGET", budget)  # many small steps, a deep stack
    monkeypatch.setattr(intersect, "FRONTIER_MERGE", merge)  # near children strictly first, or merged
    assert_same_hits(expected, nearest_hits(fast, origins, directions))
    assert np.array_equal(passed, transmittance(fast, origins, directions, ends))


def test_worker_processes_get_the_bvh_with_the_scene_and_render_the_same_bytes(monkeypatch):
    from whitted.tracer import render, renderer

    monkeypatch.setattr(renderer, "TILE_SAMPLES", 256)  # several tiles, so the workers render them
    scene = mixed_scene(10, count=20, csg_copies=1, width=32, height=24, max_depth=2)
    assert build_render_scene(scene).bvh is not None  # the default for a scene of this size
    brute = render_rows(build_render_scene(scene, accelerate=False), range(24))[0]
    assert np.array_equal(render(scene, workers=2, progress=False).image, brute)


@pytest.mark.parametrize("shadow_rule", ["opaque", "transmissive"])
def test_no_rays_walk_the_tree_to_empty_answers(shadow_rule):
    fast = both(mixed_scene(12, count=10, csg_copies=1, shadow_rule=shadow_rule))[1]
    none = np.zeros((0, 3))
    hits = nearest_hits(fast, none, none)
    assert hits.t.shape == hits.primitive.shape == hits.leaf.shape == (0,)
    assert transmittance(fast, none, none, np.zeros(0)).shape == (0,)


def test_the_bvh_can_be_forced_from_the_api_and_the_command_line(tmp_path, capsys):
    """``bvh=`` / ``--bvh`` choose the path; the image is the same bytes, and a batch refuses the option."""
    import whitted
    from whitted.cli import main

    scene = SCENES / "whitted_1980.usda"
    on = whitted.render(scene, width=32, bvh=True)
    off = whitted.render(scene, width=32, bvh=False)
    assert on.array.tobytes() == off.array.tobytes()
    with pytest.raises(TypeError, match="bvh must be"):
        whitted.render(scene, width=8, bvh="yes")
    images = []
    for mode in ("on", "off"):
        out = tmp_path / f"{mode}.png"
        assert main(["render", str(scene), "--width", "24", "--bvh", mode, "-o", str(out), "--quiet"]) == 0
        images.append(out.read_bytes())
    assert images[0] == images[1]
    capsys.readouterr()
    code = main(["render", str(scene), str(SCENES / "shadows.usda"), "--bvh", "off", "-o", str(tmp_path / "batch")])
    assert code == 2 and "--bvh off does not combine with a batch" in capsys.readouterr().err
