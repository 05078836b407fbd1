"""USD's own validators: every shipped scene clean, and errors named by validator, prim and layer."""

import re

import pytest
from pxr import Usd, UsdValidation

from whitted.compiler.validation import usd_validation_errors

from conftest import ROOT, SCENES

SHIPPED = sorted(SCENES.glob("*.usda")) + sorted((SCENES / "assignments").rglob("*.usda"))  # the assignments' too


# --------------------------------------------------------------------------- every scene passes


def test_usd_loads_its_validators_including_the_shader_check():
    names = {v.GetMetadata().name for v in UsdValidation.ValidationRegistry().GetOrLoadAllValidators()}
    assert {"usdShadeValidators:ShaderSdrCompliance", "usdValidation:CompositionErrorTest"} <= names
    assert len(SHIPPED) >= 10


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: str(p.relative_to(SCENES)))
def test_every_shipped_scene_passes_all_of_usds_validators(path):
    """What usdchecker runs: every registered validator, over the composed stage."""
    context = UsdValidation.ValidationContext(UsdValidation.ValidationRegistry().GetOrLoadAllValidators())
    errors = [e for e in context.Validate(Usd.Stage.Open(str(path))) if e.GetType() == UsdValidation.ValidationErrorType.Error]
    assert errors == [], "\n".join(e.GetErrorAsString() for e in errors)


# --------------------------------------------------------------------------- usd_validation_errors


BAD_SCENE = """\
(
    defaultPrim = "M"
    metersPerUnit = 1
    upAxis = "Y"
)
def Material "M" (prepend apiSchemas = ["WhittedMaterialAPI"])
{
    color3f whitted:diffuseColor.connect = </M/C.outputs:rgb>
    def Shader "C"
    {
        uniform token info:id = "whitted:checker"
        float inputs:colorA = 1
        float3 outputs:rgb
    }
    def Shader "D"
    {
        uniform token info:id = "whitted:marble"
    }
}
def Sphere "Ball"
{
    rel material:binding = </M>
}
"""


def test_validation_errors_name_the_validator_prim_attribute_and_layer(usda):
    path = usda(BAD_SCENE)
    found = {(d.prim, d.attribute, d.message.split(": ", 1)[0]) for d in usd_validation_errors(path)}
    assert found == {
        ("/M/C", "inputs:colorA", "USD validation usdShadeValidators:ShaderSdrCompliance.MismatchedPropertyType"),
        ("/M/D", "info:id", "USD validation usdShadeValidators:ShaderSdrCompliance.MissingShaderIdInRegistry"),
        ("/Ball", "", "USD validation usdShadeValidators:MaterialBindingApiAppliedValidator.MissingMaterialBindingAPI"),
    }
    (typed,) = [d for d in usd_validation_errors(path) if d.attribute == "inputs:colorA"]
    assert typed.layer == str(path) and "Expected 'color3f'; got 'float'" in typed.message
    assert str(typed).startswith(f"{path}: /M/C.inputs:colorA: USD validation usdShadeValidators:ShaderSdrCompliance")


def test_stage_level_errors_name_the_root_layer(usda):
    path = usda('def Sphere "Ball"\n{\n}\n')
    diagnostics = usd_validation_errors(Usd.Stage.Open(str(path)))
    assert {d.message.split(": ", 1)[0].rsplit(".", 1)[1] for d in diagnostics} == {
        "MissingDefaultPrim", "MissingUpAxisMetadata", "MissingMetersPerUnitMetadata",
    }
    assert all(d.layer == str(path) and d.prim == "" for d in diagnostics)


@pytest.mark.parametrize("name", ["aliasing.usda", "textured_room.usda"])
def test_the_scenes_of_issue_14_have_no_validation_errors(name):
    assert usd_validation_errors(SCENES / name) == []
    assert usd_validation_errors(str(SCENES / name)) == []


def test_the_docs_python_examples_run(monkeypatch, capsys):
    text = (ROOT / "docs" / "scene-format.md").read_text()
    section = text.split("## Validating a scene with USD's own tools", 1)[1]
    blocks = re.findall(r"^```python\n(.*?)^```", section, re.S | re.M)
    assert len(blocks) == 2
    monkeypatch.chdir(ROOT)
    for block in blocks:
        exec(compile(block, "docs/scene-format.md", "exec"), {})
    assert capsys.readouterr().out == ""  # the scene they check is clean


UNBOUND_API_SCENE = """\
(
    defaultPrim = "World"
    metersPerUnit = 1
    upAxis = "Y"
)
def Xform "World"
{
    def Material "M" (prepend apiSchemas = ["WhittedMaterialAPI"])
    {
        color3f whitted:diffuseColor = (0.8, 0.2, 0.2)
    }
    def Sphere "Ball"
    {
        rel material:binding = </World/M>
    }
}
"""


def test_compile_strict_reports_usd_validation_errors_and_exits_2(usda, tmp_path, capsys):
    """A binding without MaterialBindingAPI: whitted compiles it, USD's validators call it an error."""
    from whitted.cli import main

    assert main(["compile", str(SCENES / "textured_room.usda"), "-o", str(tmp_path / "ok.npz"), "--strict"]) == 0
    bad = usda(UNBOUND_API_SCENE)
    assert main(["compile", str(bad), "-o", str(tmp_path / "bad.npz")]) == 0  # without --strict it compiles
    capsys.readouterr()
    assert main(["compile", str(bad), "-o", str(tmp_path / "bad.npz"), "--strict"]) == 2
    err = capsys.readouterr().err
    assert "/World/Ball: USD validation usdShadeValidators:MaterialBindingApiAppliedValidator.MissingMaterialBindingAPI" in err
    assert "--strict: USD's validators found this error" in err
