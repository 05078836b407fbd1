"""whitted's procedural shaders in USD's shader registry (Sdr), and the compiler reading them."""

import os
import re
import subprocess
import sys
import sysconfig
import zipfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from pxr import Sdr, Tf

from whitted.compiler import CompileError, compile_file, shader_definitions, textures
from whitted.compiler.shader_definitions import definition_files, register_shader_definitions
from whitted.core.ir import TEXTURE_FILTERS, TEXTURE_PARAMS, TEXTURE_SPACES

from conftest import ROOT

PATTERN_INPUTS = {  # the inputs of docs/scene-format.md, with their Sdf types
    "whitted:checker": {"colorA": "color3f", "colorB": "color3f"},
    "whitted:stripes": {"colorA": "color3f", "colorB": "color3f", "width": "float", "direction": "token"},
    "whitted:bricks": {
        "brickColor": "color3f", "mortarColor": "color3f", "brickSize": "float2", "mortarWidth": "float", "rowOffset": "float",
    },
    "whitted:noise": {
        "colorA": "color3f", "colorB": "color3f", "frequency": "float", "octaves": "int", "seed": "int", "space": "token",
    },
}
COMMON_INPUTS = {"st": "float2", "filter": "token", "scale": "float4", "bias": "float4"}
F32 = np.float32


# --------------------------------------------------------------------------- the definitions in Sdr


@pytest.mark.parametrize("identifier", sorted(PATTERN_INPUTS))
def test_sdr_knows_every_procedural_with_its_inputs_and_types(identifier):
    node = Sdr.Registry().GetShaderNodeByIdentifier(identifier)
    assert node is not None and node.IsValid()
    types = {str(name): str(node.GetShaderInput(name).GetTypeAsSdfType().GetSdfType()) for name in node.GetShaderInputNames()}
    assert types == {**COMMON_INPUTS, **PATTERN_INPUTS[identifier]}
    assert set(node.GetShaderOutputNames()) == {"rgb", "r", "g", "b", "a"}
    assert node.GetRole() == "texture"
    implementation = Path(node.GetResolvedImplementationURI())
    assert implementation.is_file() and implementation.name == "texture.py"  # the tracer evaluates the patterns


def test_sdr_holds_the_documented_defaults_and_tokens():
    registry = Sdr.Registry()
    checker = registry.GetShaderNodeByIdentifier("whitted:checker")
    assert tuple(checker.GetShaderInput("colorA").GetDefaultValue()) == pytest.approx((0.9, 0.9, 0.9))
    stripes = registry.GetShaderNodeByIdentifier("whitted:stripes")
    assert [o for o, _ in stripes.GetShaderInput("direction").GetOptions()] == ["s", "t"]
    noise = registry.GetShaderNodeByIdentifier("whitted:noise")
    assert noise.GetShaderInput("octaves").GetDefaultValue() == 4
    assert noise.GetShaderInput("space").GetDefaultValue() == "st"


def test_the_definitions_fit_the_ir():
    definitions = register_shader_definitions()
    assert set(definitions) == set(textures.PROCEDURAL_IDS)  # a definition for each kind the tracer evaluates, no more
    for definition in definitions.values():
        assert definition.input("filter").allowed == TEXTURE_FILTERS
        used = []
        for spec in definition.inputs:
            if spec.name == "st" or spec.name in textures.ROW_FIELDS:
                assert spec.param is None, spec
                continue
            assert spec.param is not None, f"{definition.identifier}.{spec.name} has no place in the IR"
            size = 3 if spec.kind == "color3" else 2 if spec.kind == "float2" else 1
            used += range(spec.param, spec.param + size)
        assert len(used) == len(set(used)) and max(used) < TEXTURE_PARAMS, definition.identifier
    assert definitions["whitted:noise"].input("space").allowed == TEXTURE_SPACES


def test_the_plugin_lists_the_definitions_file():
    (path,) = definition_files()
    assert Path(path).name == "shaderDefs.usda" and Path(path).parent.name == "resources"


def test_a_usd_whose_shader_registry_fails_is_named(monkeypatch):
    def broken_registry():
        Tf.RaiseRuntimeError("Failed to load plugin 'usdLux'")

    monkeypatch.setattr(shader_definitions.Sdr, "Registry", broken_registry)
    with pytest.raises(RuntimeError, match=r"USD \d+\.\d+ cannot build its shader registry \(Sdr\); whitted needs usd-core 26.5"):
        shader_definitions._register()


def test_registering_again_changes_nothing_and_prints_nothing():
    code = (
        "import whitted.compiler\n"
        "from whitted.compiler.shader_definitions import register_shader_definitions\n"
        "from pxr import Sdr\n"
        "first = register_shader_definitions()\n"
        "assert register_shader_definitions() == first\n"
        "assert Sdr.Registry().GetShaderNodeByIdentifier('whitted:bricks').IsValid()\n"
        "assert len(Sdr.Registry().GetShaderNodesByIdentifier('whitted:bricks')) == 1\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert proc.stderr == ""  # USD's remark on the way (a colon in a prim name) is dropped


def test_docs_list_the_inputs_of_each_definition():
    text = (ROOT / "docs" / "scene-format.md").read_text()
    for identifier, definition in register_shader_definitions().items():
        row = re.search(rf"^\| `{identifier}` \|([^|]*)\|", text, re.M).group(1)
        documented = set(re.findall(r"`(\w+)`", row))
        pattern = {s.name for s in definition.inputs if s.name not in COMMON_INPUTS}
        tokens = {t for s in definition.inputs for t in s.allowed}
        assert pattern <= documented <= pattern | tokens, identifier


# --------------------------------------------------------------------------- the compiler reads them


def _procedural_scene(usda, identifier, inputs=""):
    return usda(
        'def Material "M" (prepend apiSchemas = ["WhittedMaterialAPI"])\n{\n'
        '    color3f whitted:diffuseColor.connect = </M/P.outputs:rgb>\n'
        f'    def Shader "P"\n    {{\n        uniform token info:id = "{identifier}"\n{inputs}        float3 outputs:rgb\n    }}\n}}\n'
        'def Sphere "Ball" (prepend apiSchemas = ["MaterialBindingAPI"])\n{\n    rel material:binding = </M>\n}\n'
    )


@pytest.mark.parametrize(
    "identifier, expected",
    [
        ("whitted:checker", [F32(0.9)] * 3 + [F32(0.1)] * 3),
        ("whitted:stripes", [F32(0.9)] * 3 + [F32(0.1)] * 3 + [0.5, 0]),
        ("whitted:bricks", [F32(0.55), F32(0.18), F32(0.1), F32(0.8), F32(0.78), F32(0.72), 0.5, 0.25, F32(0.02), 0.5]),
        ("whitted:noise", [F32(0.1)] * 3 + [F32(0.9)] * 3 + [4, 4, 0]),
    ],
)
def test_unauthored_inputs_take_the_definitions_defaults(identifier, expected, usda):
    """The defaults are the definition's float32 values, exactly as if authored in the scene."""
    scene = compile_file(_procedural_scene(usda, identifier))
    params = scene.textures.params[0]
    np.testing.assert_array_equal(params[: len(expected)], np.array(expected, dtype=np.float64))
    assert not params[len(expected) :].any()
    assert scene.textures.filter[0] == TEXTURE_FILTERS.index("area") and scene.textures.space[0] == TEXTURE_SPACES.index("st")
    np.testing.assert_array_equal(scene.textures.scale[0], 1)
    np.testing.assert_array_equal(scene.textures.bias[0], 0)


def test_the_compiler_takes_inputs_and_defaults_from_the_registered_definition(usda, monkeypatch):
    checker = textures.PROCEDURALS["whitted:checker"]
    color_a = replace(checker.input("colorA"), default=(0.25, 0.5, 0.75))
    inputs = tuple(color_a if s.name == "colorA" else s for s in checker.inputs if s.name != "colorB")
    monkeypatch.setitem(textures.PROCEDURALS, "whitted:checker", replace(checker, inputs=inputs))
    path = _procedural_scene(usda, "whitted:checker", "        color3f inputs:colorB = (1, 1, 1)\n")
    params = compile_file(path).textures.params[0]
    np.testing.assert_array_equal(params[:3], (0.25, 0.5, 0.75))
    np.testing.assert_array_equal(params[3:6], 0)  # an input the definition lacks is not read


def test_tokens_are_checked_against_the_definitions_allowed_tokens(usda, tmp_path):
    path = _procedural_scene(usda, "whitted:stripes", '        token inputs:direction = "t"\n')
    assert compile_file(path).textures.params[0][7] == 1
    bad = _procedural_scene(usda, "whitted:stripes", '        token inputs:direction = "u"\n')
    with pytest.raises(CompileError, match=r"inputs:direction = 'u': unknown token \(allowed: s, t\)"):
        compile_file(bad)


# --------------------------------------------------------------------------- the installed package


@pytest.mark.slow
def test_an_installed_wheel_registers_its_definitions(tmp_path):
    """The relative source asset resolves in the wheel's layout too (whitted/tracer/texture.py)."""
    proc = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(tmp_path), str(ROOT)],
        capture_output=True, text=True, cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    (wheel,) = tmp_path.glob("whitted-*.whl")
    site = tmp_path / "site"
    with zipfile.ZipFile(wheel) as archive:
        archive.extractall(site)
    code = (
        "import whitted.compiler, pathlib\n"
        "from pxr import Sdr\n"
        "node = Sdr.Registry().GetShaderNodeByIdentifier('whitted:noise')\n"
        "print(pathlib.Path(whitted.compiler.__file__).parent)\n"
        "print(node.GetResolvedImplementationURI())\n"
    )
    # -S: no site module, so not the editable install of this checkout; USD and NumPy from this environment.
    path = os.pathsep.join([str(site), sysconfig.get_paths()["purelib"]])
    proc = subprocess.run([sys.executable, "-S", "-c", code], capture_output=True, text=True, env={"PYTHONPATH": path}, cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    package, implementation = proc.stdout.split()
    assert Path(package) == site / "whitted" / "compiler"
    assert Path(implementation) == site / "whitted" / "tracer" / "texture.py"
