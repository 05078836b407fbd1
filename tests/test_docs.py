"""The documentation's examples compile and render as the documents say."""

import re

import numpy as np

from compiler import compile_file
from tracer import render

from conftest import ROOT


def test_scene_format_example_compiles_and_renders(tmp_path):
    text = (ROOT / "docs" / "scene-format.md").read_text()
    example = re.search(r"```usda\n(.*?)```", text, re.S).group(1)
    path = tmp_path / "example.usda"
    path.write_text(example)
    scene = compile_file(path)
    assert scene.warnings == ()
    assert scene.camera.prim == "/World/Camera"
    assert {"spheres", "planes", "point_lights", "distant_lights", "reflection", "refraction", "fresnel_schlick"} <= set(
        scene.features
    )
    image = render(scene.with_settings(width=80), progress=False).image
    background = np.array([0.25, 0.45, 0.85])
    np.testing.assert_allclose(image[0, 0], background)  # the sky in the top-left corner
    assert not np.allclose(image[image.shape[0] // 2, image.shape[1] // 2], background)  # the ball in the middle


def test_trace_format_example_is_a_valid_snapshot(tmp_path):
    from whitted import trace_format

    text = (ROOT / "docs" / "trace-format.md").read_text()
    example = re.search(r"```json\n(.*?)```", text, re.S).group(1)
    data = trace_format.loads(example, "docs/trace-format.md")
    root = data["probes"][0]["samples"][0]
    # The example obeys its own rule: colour = local + weight * child colour.
    child = root["children"][0]
    expected = np.array(root["hit"]["local"]) + child["weight"] * np.array(child["color"])
    np.testing.assert_allclose(root["color"], expected)
