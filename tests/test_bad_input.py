"""Every kind of bad input: a clear message naming file, prim, attribute and value; exit 2."""

import subprocess
import sys

import pytest

from whitted.cli import main

from conftest import ROOT

GOOD_SPHERE = '''
def Sphere "Ball"
{
    double radius = 1
}
'''


def run(capsys, *argv):
    code = main(list(map(str, argv)))
    captured = capsys.readouterr()
    return code, captured.err


def compile_errors(capsys, path, *extra):
    code, err = run(capsys, "compile", path, "-o", path.with_suffix(".npz"), *extra)
    assert code == 2, err
    assert "Traceback" not in err
    assert not path.with_suffix(".npz").exists()  # nothing half-written
    return err


BAD_VALUES = {
    "radius": ('def Sphere "Ball"\n{\n    double radius = -1\n}\n', "/Ball.radius = -1.0", "radius must be"),
    "width": ('def Plane "Floor"\n{\n    double width = 0\n}\n', "/Floor.width = 0.0", "width must be"),
    "length": ('def Plane "Floor"\n{\n    double length = -2\n}\n', "/Floor.length = -2.0", "length must be"),
    "axis": ('def Plane "Floor"\n{\n    uniform token axis = "W"\n}\n', "/Floor.axis = 'W'", "allowed: X, Y, Z"),
    "nan transform": (
        'def Sphere "Ball"\n{\n    double3 xformOp:translate = (nan, 0, 0)\n    uniform token[] xformOpOrder = ["xformOp:translate"]\n}\n',
        "/Ball.xformOpOrder",
        "NaN",
    ),
    "singular transform": (
        'def Sphere "Ball"\n{\n    double3 xformOp:scale = (1, 0, 1)\n    uniform token[] xformOpOrder = ["xformOp:scale"]\n}\n',
        "/Ball.xformOpOrder",
        "singular",
    ),
    "ior": (
        'def Material "M" (prepend apiSchemas = ["WhittedMaterialAPI"])\n{\n    float whitted:ior = 0\n}\n'
        'def Sphere "Ball" (prepend apiSchemas = ["MaterialBindingAPI"])\n{\n    rel material:binding = </M>\n}\n',
        "/M.whitted:ior = 0.0",
        "index of refraction must be > 0",
    ),
    "kr + kt": (
        'def Material "M" (prepend apiSchemas = ["WhittedMaterialAPI"])\n{\n    float whitted:kr = 0.6\n    float whitted:kt = 0.5\n}\n'
        'def Sphere "Ball" (prepend apiSchemas = ["MaterialBindingAPI"])\n{\n    rel material:binding = </M>\n}\n',
        "/M.whitted:kt = 0.5",
        "kr + kt must be <= 1",
    ),
    "fresnel token": (
        'def Material "M" (prepend apiSchemas = ["WhittedMaterialAPI"])\n{\n    token whitted:fresnel = "sometimes"\n}\n'
        'def Sphere "Ball" (prepend apiSchemas = ["MaterialBindingAPI"])\n{\n    rel material:binding = </M>\n}\n',
        "/M.whitted:fresnel = 'sometimes'",
        "allowed: none, schlick",
    ),
    "shadow rule token": (
        GOOD_SPHERE + 'def RenderSettings "R" (prepend apiSchemas = ["WhittedRenderSettingsAPI"])\n{\n    token whitted:shadowRule = "soft"\n}\n',
        "/R.whitted:shadowRule = 'soft'",
        "allowed: opaque, transmissive",
    ),
    "depth": (
        GOOD_SPHERE + 'def RenderSettings "R" (prepend apiSchemas = ["WhittedRenderSettingsAPI"])\n{\n    int whitted:maxDepth = 0\n}\n',
        "/R.whitted:maxDepth = 0",
        "integer from 1 to 64",
    ),
    "missing texture": (
        'def Material "M"\n{\n    token outputs:surface.connect = </M/S.outputs:surface>\n'
        '    def Shader "S"\n    {\n        uniform token info:id = "UsdPreviewSurface"\n'
        '        color3f inputs:diffuseColor.connect = </M/T.outputs:rgb>\n        token outputs:surface\n    }\n'
        '    def Shader "T"\n    {\n        uniform token info:id = "UsdUVTexture"\n        asset inputs:file = @./bricks.png@\n'
        '        float3 outputs:rgb\n    }\n}\n'
        'def Sphere "Ball" (prepend apiSchemas = ["MaterialBindingAPI"])\n{\n    rel material:binding = </M>\n}\n',
        "/M/T.inputs:file = './bricks.png'",
        "texture file not found",
    ),
}


@pytest.mark.parametrize("kind", list(BAD_VALUES))
def test_invalid_value_names_layer_prim_attribute_and_value(kind, usda, capsys):
    text, where, message = BAD_VALUES[kind]
    path = usda(text)
    err = compile_errors(capsys, path)
    line = next((l for l in err.splitlines() if where in l), None)
    assert line is not None, err
    assert str(path) in line and message in line


def test_all_errors_are_reported_together(usda, capsys):
    path = usda(BAD_VALUES["radius"][0] + BAD_VALUES["width"][0])
    err = compile_errors(capsys, path)
    assert "/Ball.radius" in err and "/Floor.width" in err


def test_error_names_the_layer_that_authored_the_value(usda, capsys):
    usda(BAD_VALUES["radius"][0], name="props.usda")
    path = usda('(\n    subLayers = [@./props.usda@]\n)\n')
    err = compile_errors(capsys, path)
    assert "props.usda: /Ball.radius = -1.0" in err


def test_malformed_layer(usda, capsys):
    path = usda('def Sphere "Ball" {\n    double radius = \n')
    err = compile_errors(capsys, path)
    assert str(path) in err and "cannot read the layer" in err
    assert "pxrInternal" not in err  # USD's own source location is not the author's problem


def test_missing_scene_file(tmp_path, capsys):
    err = compile_errors(capsys, tmp_path / "nowhere.usda")
    assert "no such scene file" in err


def test_missing_sublayer(usda, capsys):
    path = usda('(\n    subLayers = [@./gone.usda@]\n)\n' + GOOD_SPHERE)
    err = compile_errors(capsys, path)
    assert "composition error" in err and "gone.usda" in err


def test_unknown_variant_set_and_variant(usda, capsys):
    path = usda(
        'def Xform "A" (\n    variants = {\n        string size = "small"\n    }\n    prepend variantSets = "size"\n)\n{\n'
        '    variantSet "size" = {\n        "small" {\n        }\n    }\n}\n'
    )
    err = compile_errors(capsys, path, "--variant", "colour=red")
    assert "no prim has a variant set named 'colour'" in err and "size (small)" in err
    err = compile_errors(capsys, path, "--variant", "size=huge")
    assert "no variant 'huge'" in err and "/A" in err
    err = compile_errors(capsys, path, "--variant", "size")
    assert "SET=NAME" in err


def test_unsupported_prims_are_a_warning_not_an_error(usda, capsys):
    path = usda(GOOD_SPHERE + 'def Cube "Box"\n{\n}\ndef Mesh "Tri"\n{\n}\n')
    code, err = run(capsys, "render", path, "-o", path.with_suffix(".png"), "--width", "8", "--quiet")
    assert code == 0
    assert "whitted does not trace Cube prims; skipped 1: /Box" in err
    assert "Mesh" in err and "/Tri" in err


def test_bad_ir_file_and_bad_output(tmp_path, capsys):
    bad = tmp_path / "scene.npz"
    bad.write_bytes(b"junk")
    code, err = run(capsys, "render", bad, "-o", tmp_path / "x.png")
    assert code == 2 and "not a whitted IR file" in err
    code, err = run(capsys, "render", ROOT / "scenes" / "whitted_1980.usda", "-o", tmp_path / "x.jpg")
    assert code == 2 and "must end in .png or .exr" in err
    code, err = run(capsys, "render", tmp_path / "scene.obj")
    assert code == 2 and "expected a USD scene" in err


def test_bad_arguments_exit_2_without_traceback(tmp_path):
    for args in (["render", "x.usda", "--spp", "0"], ["render", "x.usda", "--precision", "float16"], ["frobnicate"]):
        proc = subprocess.run([sys.executable, "-m", "whitted.cli", *args], capture_output=True, text=True, cwd=tmp_path)
        assert proc.returncode == 2, args
        assert "Traceback" not in proc.stderr


def test_subprocess_exit_code_for_a_bad_scene(usda):
    path = usda(BAD_VALUES["radius"][0])
    proc = subprocess.run(
        [sys.executable, "-m", "whitted.cli", "render", str(path), "-o", str(path.with_suffix(".png"))],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 2 and "Traceback" not in proc.stderr
    assert f"error: {path}: /Ball.radius = -1.0: radius must be a finite number > 0" in proc.stderr


WRONG_TYPES = {
    "string radius": ('def Sphere "S"\n{\n    string radius = "big"\n}\n', "/S.radius = 'big': must be a finite number"),
    "float colour": (
        GOOD_SPHERE + 'def RenderSettings "R" (prepend apiSchemas = ["WhittedRenderSettingsAPI"])\n{\n    float whitted:backgroundColor = 2\n}\n',
        "/R.whitted:backgroundColor = 2.0: must be three finite numbers",
    ),
    "fractional depth": (
        GOOD_SPHERE + 'def RenderSettings "R" (prepend apiSchemas = ["WhittedRenderSettingsAPI"])\n{\n    float whitted:maxDepth = 2.5\n}\n',
        "/R.whitted:maxDepth = 2.5: must be a whole number",
    ),
    "string light colour": (GOOD_SPHERE + 'def SphereLight "L"\n{\n    string inputs:color = "white"\n}\n', "/L.inputs:color = 'white'"),
    "huge exposure": (GOOD_SPHERE + 'def SphereLight "L"\n{\n    float inputs:exposure = 2000\n}\n', "exposure must be from -64 to 64"),
    "nan colour temperature": (
        GOOD_SPHERE + 'def SphereLight "L"\n{\n    bool inputs:enableColorTemperature = 1\n    float inputs:colorTemperature = nan\n}\n',
        "/L.inputs:colorTemperature = nan: must be a finite number",
    ),
    "nan roughness": (
        'def Sphere "S" (prepend apiSchemas = ["MaterialBindingAPI"])\n{\n    rel material:binding = </M>\n}\n'
        'def Material "M"\n{\n    token outputs:surface.connect = </M/P.outputs:surface>\n    def Shader "P"\n    {\n'
        '        uniform token info:id = "UsdPreviewSurface"\n        float inputs:roughness = nan\n        token outputs:surface\n    }\n}\n',
        "/M/P.inputs:roughness = nan",
    ),
    "nan aperture offset": ('def Camera "C"\n{\n    float horizontalApertureOffset = nan\n}\n' + GOOD_SPHERE, "/C.horizontalApertureOffset = nan"),
    "string texture colour": (
        'def Material "M" (prepend apiSchemas = ["WhittedMaterialAPI"])\n{\n    color3f whitted:diffuseColor.connect = </M/T.outputs:rgb>\n'
        '    def Shader "T"\n    {\n        uniform token info:id = "whitted:checker"\n        string inputs:colorA = "red"\n        float3 outputs:rgb\n    }\n}\n'
        'def Plane "P" (prepend apiSchemas = ["MaterialBindingAPI"])\n{\n    rel material:binding = </M>\n}\n',
        "/M/T.inputs:colorA = 'red': must be three finite numbers",
    ),
}


@pytest.mark.parametrize("kind", list(WRONG_TYPES))
def test_wrong_types_and_extreme_values_are_bad_input(kind, usda, capsys):
    text, message = WRONG_TYPES[kind]
    err = compile_errors(capsys, usda(text))
    assert message in err, err


def test_out_of_range_preview_surface_inputs_are_clamped(usda):
    from whitted.compiler import compile_file

    path = usda(
        'def Sphere "S" (prepend apiSchemas = ["MaterialBindingAPI"])\n{\n    rel material:binding = </M>\n}\n'
        'def Material "M"\n{\n    token outputs:surface.connect = </M/P.outputs:surface>\n    def Shader "P"\n    {\n'
        '        uniform token info:id = "UsdPreviewSurface"\n        float inputs:metallic = 2\n        token outputs:surface\n    }\n}\n'
        'def Sphere "T"\n{\n    color3f[] primvars:displayColor = [(-1, 0.5, 0.5)]\n}\n'
    )
    m = compile_file(path).materials
    assert (m.kd >= 0).all() and (m.kr >= 0).all() and (m.diffuse_color >= 0).all()
