"""The documentation's examples compile and render as the documents say."""

import json
import re

import numpy as np

from whitted.compiler import compile_file
from whitted.tracer import render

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
    from whitted.core import trace_format

    text = (ROOT / "docs" / "trace-format.md").read_text()
    example = re.search(r"```json\n(.*?)```", text, re.S).group(1)
    data = trace_format.loads(example, "docs/trace-format.md")
    root = data["probes"][0]["samples"][0]
    # The example obeys its own rule: colour = local + weight * child colour.
    child = root["children"][0]
    expected = np.array(root["hit"]["local"]) + child["weight"] * np.array(child["color"])
    np.testing.assert_allclose(root["color"], expected)


def test_trace_format_object_examples_are_valid_scene_objects():
    from whitted.core import trace_format

    text = (ROOT / "docs" / "trace-format.md").read_text()
    block = re.search(r"`objects` \(optional\).*?^```\n(.*?)^```", text, re.S | re.M).group(1)
    objects = json.loads("[" + block.replace("}\n{", "},\n{") + "]")
    assert {o["shape"] for o in objects} == {"quadric", "polygon"}
    document = {"format": trace_format.FORMAT, "version": trace_format.VERSION, "scene": {"objects": objects}, "probes": []}
    assert trace_format.validate(document) == []


def test_scene_format_csg_and_texture_snippets_compile(tmp_path):
    text = (ROOT / "docs" / "scene-format.md").read_text()
    blocks = [body for lang, body in re.findall(r"^```(\w*)\n(.*?)^```", text, re.S | re.M) if not lang]
    lens = next(b for b in blocks if "CsgBoolean" in b)
    brick = next(b for b in blocks if "UsdUVTexture" in b)
    (tmp_path / "textures").mkdir()
    (tmp_path / "textures" / "bricks.png").write_bytes((ROOT / "scenes" / "textures" / "bricks.png").read_bytes())
    layer = (
        '#usda 1.0\ndef Xform "World"\n{\n    def Scope "Looks"\n    {\n'
        + "\n".join("        " + line for line in (brick + 'def Material "Glass"\n{\n}\n').splitlines())
        + "\n    }\n"
        + "\n".join("    " + line for line in lens.splitlines())
        + '\n    def Plane "Wall" (prepend apiSchemas = ["MaterialBindingAPI"])\n    {\n        rel material:binding = </World/Looks/Brick>\n    }\n}\n'
    )
    path = tmp_path / "snippets.usda"
    path.write_text(layer)
    scene = compile_file(path)
    assert {"csg", "textures"} <= set(scene.features)
    assert scene.textures.st_transform[0][0, 0] == 6


def test_python_api_examples_run_as_written(tmp_path, monkeypatch, capsys):
    """Every ```python block of docs/python-api.md, in order, in one namespace, from a root-like folder."""
    text = (ROOT / "docs" / "python-api.md").read_text()
    blocks = re.findall(r"^```python\n(.*?)^```", text, re.S | re.M)
    assert len(blocks) >= 4
    (tmp_path / "scenes").symlink_to(ROOT / "scenes")
    monkeypatch.chdir(tmp_path)
    namespace: dict = {}
    for block in blocks:
        exec(compile(block, "docs/python-api.md", "exec"), namespace)
    for name in ("whitted_1980.png", "whitted_1980.exr", "px100_57.tree.json", "px100_57.svg", "px100_57.tree.ply", "scene.ply"):
        assert (tmp_path / "out" / name).stat().st_size > 0, name
    printed = capsys.readouterr().out
    # The errors the page shows are the errors raised.
    for comment in re.findall(r"print\(error\)\s+# (.*)", text):
        assert comment in printed
