"""whitted's USD schemas in a plain pxr process (no whitted imported), through PXR_PLUGINPATH_NAME.

Without them USD does not know CsgBoolean is an Xformable, so the CSG lens's
own transform drops out of its operands' world transforms; with the folder
``whitted schemas --plugin-path`` prints (or a handout's copy), the lens is
where whitted's compiler puts it, and the API schemas apply.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from whitted.cli import main

from conftest import SCENES
from kit_helpers import tiny  # noqa: F401  (fixture)

PLAIN_PXR = """
import json, sys
from pxr import Usd, UsdGeom
stage = Usd.Stage.Open(sys.argv[1])
out = {"xformable": stage.GetPrimAtPath("/World/Lens").IsA(UsdGeom.Xformable), "operands": {}}
for prim in stage.GetPrimAtPath("/World/Lens").GetChildren():
    matrix = UsdGeom.Xformable(prim).ComputeLocalToWorldTransform(Usd.TimeCode.Default())
    radius = UsdGeom.Sphere(prim).GetRadiusAttr().Get()
    out["operands"][str(prim.GetPath())] = [[v * (radius if i < 3 else 1) for v in row] for i, row in enumerate(matrix)]
out["applied"] = {p: list(stage.GetPrimAtPath(p).GetAppliedSchemas()) for p in ("/World/Looks/Glass", "/Render/Settings")}
out["kd"] = stage.GetPrimAtPath("/World/Looks/Glass").GetAttribute("whitted:kd").Get()
out["whitted"] = sorted(m for m in sys.modules if m.split(".")[0] == "whitted")
print(json.dumps(out))
"""


def _plain_pxr(plugin_path):
    env = {k: v for k, v in os.environ.items() if k != "PXR_PLUGINPATH_NAME"}
    if plugin_path is not None:
        env["PXR_PLUGINPATH_NAME"] = str(plugin_path)
    proc = subprocess.run([sys.executable, "-c", PLAIN_PXR, str(SCENES / "csg_lens.usda")], env=env, capture_output=True,
                          text=True, timeout=120, check=True)
    return json.loads(proc.stdout)


@pytest.fixture(scope="module")
def compiled_operands():
    """The lens's operands as whitted compiles them: prim -> object-to-world (the unit sphere's image), USD's row-vector layout."""
    from whitted.scene_files import load_scene

    scene = load_scene(SCENES / "csg_lens.usda")
    csg = scene.csg
    return {scene.prim_paths[p]: m.T for p, m in zip(csg.leaf_prim, csg.leaf_object_to_world)}


def test_the_plugin_path_gives_a_plain_pxr_the_lens_where_whitted_puts_it(compiled_operands, capsys):
    assert main(["schemas", "--plugin-path"]) == 0
    folder = capsys.readouterr().out.strip()
    assert os.path.isfile(os.path.join(folder, "plugInfo.json"))
    found = _plain_pxr(folder)
    assert found["whitted"] == [] and found["xformable"] is True
    assert found["applied"] == {"/World/Looks/Glass": ["WhittedMaterialAPI"], "/Render/Settings": ["WhittedRenderSettingsAPI"]}
    assert found["kd"] == pytest.approx(0.03)
    assert set(found["operands"]) == set(compiled_operands)
    for path, matrix in found["operands"].items():
        np.testing.assert_allclose(matrix, compiled_operands[path], atol=1e-12)


def test_without_it_the_lens_loses_its_own_transform(compiled_operands):
    found = _plain_pxr(None)
    assert found["xformable"] is False and found["applied"] == {"/World/Looks/Glass": [], "/Render/Settings": []}
    front = np.array(found["operands"]["/World/Lens/FrontSphere"])
    assert np.allclose(front[3, :3] - compiled_operands["/World/Lens/FrontSphere"][3, :3], [0, -2, -2])  # 2 too low, 2 too far back


def test_the_handouts_copy_of_the_plugin_works_alike(tiny, compiled_operands):
    _, _, handout = tiny
    found = _plain_pxr(handout / "usd-plugin")
    assert found["xformable"] is True
    for path, matrix in found["operands"].items():
        np.testing.assert_allclose(matrix, compiled_operands[path], atol=1e-12)


def test_schemas_prints_the_export_line(capsys):
    assert main(["schemas"]) == 0
    assert 'export PXR_PLUGINPATH_NAME="' in capsys.readouterr().out
