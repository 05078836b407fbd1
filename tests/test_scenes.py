"""Every scene in scenes/ renders through the CLI and shows what its note says it teaches."""

import numpy as np
import pytest

from whitted.compiler import compile_file
from whitted.core.image_io import read_image
from whitted.tracer import render
from whitted.tracer.camera import rays_through
from whitted.tracer.intersect import nearest_hits
from whitted.tracer.scene import build_render_scene
from whitted.cli import main

from conftest import SCENES

ALL_SCENES = sorted(p.name for p in SCENES.glob("*.usda"))
WIDTH = 96
NARROW = {"mesh_teapot.usda": 8}
"""Scenes too big for brute-force intersection at WIDTH in a test (102,080 triangles): rendered this wide instead."""


def test_the_issue_scenes_are_all_there():
    assert {
        "whitted_1980.usda", "cornell_room.usda", "shadows.usda", "refraction.usda", "depth_ladder.usda",
        "ellipsoids.usda", "csg_lens.usda", "csg_showcase.usda", "textured_room.usda", "aliasing.usda",
    } <= set(ALL_SCENES)


@pytest.mark.parametrize("name", ALL_SCENES)
def test_scene_renders_through_the_cli(name, tmp_path, capsys):
    out = tmp_path / "image.png"
    width = NARROW.get(name, WIDTH)
    assert main(["render", str(SCENES / name), "-o", str(out), "--width", str(width), "--quiet"]) == 0
    captured = capsys.readouterr()
    assert "warning" not in captured.err, captured.err
    image, _ = read_image(out)
    assert image.shape[1] == width and image.std() > 0.05
    text = (SCENES / name).read_text()
    assert "doc = " in text.split("def ", 1)[0]  # each scene opens with a note on what it teaches


def small(name, **settings):
    return compile_file(SCENES / name).with_settings(width=WIDTH, **settings)


def test_cornell_room_has_a_red_left_and_a_green_right_wall():
    image = render(small("cornell_room.usda"), progress=False).image
    h, w, _ = image.shape
    left = image[h // 2, int(w * 0.12)]
    right = image[h // 2, int(w * 0.88)]
    assert left[0] > 2 * left[1] and left[0] > 2 * left[2]
    assert right[1] > 2 * right[0] and right[1] > 2 * right[2]


def test_shadows_of_coloured_lights_overlap_in_every_secondary_colour():
    image = render(small("shadows.usda"), progress=False).image.reshape(-1, 3)
    r, g, b = image.T
    hues = {
        "cyan": (g > 1.3 * r) & (b > 1.3 * r),
        "magenta": (r > 1.3 * g) & (b > 1.3 * g),
        "yellow": (r > 1.3 * b) & (g > 1.3 * b),
    }
    for name, mask in hues.items():
        assert mask.mean() > 0.002, name  # at least a dozen pixels at this size


def test_refraction_scene_shows_total_internal_reflection():
    scene = small("refraction.usda")
    assert "refraction" in scene.features
    result = render(scene, progress=False)
    assert result.stats["total_internal_reflections"] > 0.01 * result.stats["primary"]
    assert result.stats["refracted"] > 0.1 * result.stats["primary"]


def test_depth_ladder_gains_a_reflection_per_depth():
    images, reflected = [], []
    for depth in range(1, 9):
        result = render(small("depth_ladder.usda", max_depth=depth), progress=False)
        images.append(result.image)
        reflected.append(result.stats.get("reflected", 0))
    assert reflected[0] == 0
    assert all(later > earlier for earlier, later in zip(reflected, reflected[1:]))
    for depth in range(1, 8):
        changed = np.abs(images[depth] - images[depth - 1]).max(axis=2) > 1e-3
        assert changed.mean() > 0.002, f"depth {depth + 1} adds nothing over depth {depth}"


def test_ellipsoids_scene_mixes_spheres_and_ellipsoids_on_screen():
    scene = small("ellipsoids.usda")
    assert len(scene.ellipsoids.material) >= 4 and len(scene.spheres.radius) >= 1
    rs = build_render_scene(scene)
    s = scene.settings
    y, x = np.mgrid[0 : s.height, 0 : s.width]
    hits = nearest_hits(rs, *rays_through(rs, x.ravel() + 0.5, y.ravel() + 0.5))
    first = rs.kind_offsets["ellipsoids"]
    on_ellipsoids = (hits.primitive >= first) & (hits.primitive < first + len(scene.ellipsoids.material))
    assert on_ellipsoids.mean() > 0.05


def test_csg_lens_refracts_in_and_out_through_its_spans():
    from whitted.tracer.probe import probe_pixels

    scene = small("csg_lens.usda")
    rs = build_render_scene(scene)
    s = scene.settings
    y, x = np.mgrid[0 : s.height, 0 : s.width]
    hits = nearest_hits(rs, *rays_through(rs, x.ravel() + 0.5, y.ravel() + 0.5))
    on_lens = np.flatnonzero(hits.primitive == rs.kind_offsets["csg"])
    assert on_lens.size > 0.05 * s.width * s.height
    centre = on_lens[len(on_lens) // 2]
    tree = probe_pixels(scene, [(int(centre % s.width), int(centre // s.width))])[0].tree
    inside = tree.children(0)[-1]
    assert tree.entering[0] and tree.kind[inside] == 2 and not tree.entering[inside]  # in, then out
    assert 0 in tree.hit_records and inside in tree.hit_records


def test_csg_showcase_has_every_operation_and_a_nested_solid():
    scene = small("csg_showcase.usda")
    ops = set(scene.csg.node_op.tolist())
    assert {1, 2, 3} <= ops
    depth = np.zeros(len(scene.csg.node_op), int)
    for k in range(len(depth)):  # post-order: children come first
        if scene.csg.node_op[k]:
            depth[k] = 1 + max(depth[scene.csg.node_left[k]], depth[scene.csg.node_right[k]])
    assert depth.max() >= 2  # an operation whose operand is itself an operation
