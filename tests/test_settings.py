"""The render settings are declared once (whitted/core/ir/settings.py); every reader of them follows the declaration.

Each test compares one reader with the declaration: the IR's Settings and its
checks, the Python API's keywords, the command line's options, the keys
assignment.toml accepts, the compiler's USD attributes and the schema's
fallbacks, the table of docs/python-api.md, and the handout's JSON Schema. A
setting added to the declaration, or a reader changed alone, fails here.
"""

from __future__ import annotations

import argparse
import dataclasses
import inspect
import json
import re
from importlib import resources

import pytest

import whitted
from whitted.batch import assignment
from whitted.cli import build_parser
from whitted.compiler import compile_file
from whitted.compiler.settings import SETTINGS_API, USD_KINDS, WHITTED_SETTINGS
from whitted.core import ir
from whitted.core.diagnostics import CompileError
from whitted.core.ir.settings import BY_NAME, KINDS, MAX_RESOLUTION, SCENE_SETTINGS, SETTINGS
from whitted.options import SETTING_FIELDS, settings_changes

from conftest import ROOT

GOOD_SPHERE = 'def Sphere "Ball" { }\n'


def _outside(setting):
    """Values just outside the setting's range (each must be refused), and the bounds themselves (accepted)."""
    if setting.kind == "choice":
        return ["nonesuch", 1], list(setting.choices) + ([""] if setting.blank is not None else [])
    low = setting.minimum
    if setting.kind == "colour":
        return [(low - 1.0, 0.0, 0.0), (0.0, float("nan"), 0.0), (1.0, 1.0)], [(low, low, low), (1e6, 1e6, 1e6)]
    if setting.kind == "int":
        refused, accepted = [low - 1, float(low), True], [low]
        if setting.maximum is not None:
            refused.append(setting.maximum + 1)
            accepted.append(setting.maximum)
        return refused, accepted
    refused, accepted = [low - 1e-9, float("inf"), float("nan"), True], [low]
    if setting.below is not None:
        refused.append(setting.below)
        accepted.append(setting.below * (1 - 1e-12))
    return refused, accepted


# --------------------------------------------------------------------------- the IR


def test_the_ir_settings_have_one_field_per_declared_setting_with_its_default():
    fields = dataclasses.fields(ir.Settings)
    assert [f.name for f in fields] == [s.field for s in SCENE_SETTINGS]
    assert [f.default for f in fields] == [s.default for s in SCENE_SETTINGS]
    assert [s.name for s in SETTINGS if s.field is None] == ["precision"]  # the one option the scene does not carry


@pytest.mark.parametrize("setting", SCENE_SETTINGS, ids=lambda s: s.name)
def test_the_ir_checks_each_setting_by_its_declared_rule(setting):
    refused, accepted = _outside(setting)
    base = ir.Settings()
    for value in accepted:
        ir.validate_settings(dataclasses.replace(base, **{setting.field: value}))
    for value in refused:
        with pytest.raises(ir.IRError) as caught:
            ir.validate_settings(dataclasses.replace(base, **{setting.field: value}))
        assert str(caught.value) == f"settings: {setting.label} must be {setting.rule}, got {value!r}"


def test_the_limit_on_the_resolution_is_each_side_at_most_16384():
    assert BY_NAME["width"].maximum == BY_NAME["height"].maximum == MAX_RESOLUTION == 16384
    scene = whitted.SceneBuilder().sphere().camera((0, 0, 5), (0, 0, 0)).build()
    with pytest.raises(ir.IRError, match="settings: width must be an integer from 1 to 16384, got 20000"):
        scene.with_settings(width=20000, height=100)  # 2 million pixels, but too wide
    with pytest.raises(ir.IRError, match="settings: height must be an integer from 1 to 16384, got 16385"):
        scene.with_settings(width=1, height=16385)
    assert scene.with_settings(width=16384, height=2).settings.width == 16384


# --------------------------------------------------------------------------- the Python API


@pytest.mark.parametrize("function", [whitted.render, whitted.trace], ids=lambda f: f.__name__)
def test_the_api_keywords_are_the_declared_settings(function):
    parameters = inspect.signature(function).parameters
    for setting in SETTINGS:
        assert setting.name in parameters, f"{function.__name__}() lacks the setting {setting.name}"
        parameter = parameters[setting.name]
        assert parameter.kind is inspect.Parameter.KEYWORD_ONLY
        assert parameter.default == (setting.default if setting.field is None else None), setting.name
    assert SETTING_FIELDS == {s.name: s.field for s in SCENE_SETTINGS}


def test_the_api_passes_every_setting_on():
    scene = whitted.SceneBuilder().sphere().point_light((2, 3, 4)).camera((0, 0, 5), (0, 0, 0)).build()
    given = dict(width=8, height=6, depth=2, spp=1, seed=3, background=(0.1, 0.2, 0.3), ambient=(0.5, 0.5, 0.5),
                 shadow_rule="transmissive", texture_filter="nearest", min_weight=0.25, ray_budget=99, adaptive_threshold=0.5)
    assert set(given) == set(SETTING_FIELDS)
    image = whitted.render(scene, **given)
    assert image.scene.settings == ir.Settings(**settings_changes(**given))
    tree = whitted.trace(scene, pixel=(1, 1), **given)
    assert tree.scene.settings == image.scene.settings


# --------------------------------------------------------------------------- the command line


def _commands_with_settings():
    parser = build_parser()
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices
    found = {name: command for name, command in commands.items() if any("--width" in a.option_strings for a in command._actions)}
    assert {"render", "trace", "scan", "explore"} <= set(found)
    return found


def test_the_command_line_options_are_the_declared_settings():
    for name, command in _commands_with_settings().items():
        actions = {a.dest: a for a in command._actions}
        for setting in SETTINGS:
            action = actions.get(setting.name)
            assert action is not None, f"whitted {name} lacks {setting.flag}"
            assert action.option_strings == [setting.flag]
            assert action.help == setting.help
            assert action.default == (setting.default if setting.field is None else None)
            if setting.kind == "choice":
                assert tuple(action.choices) == setting.choices
            else:
                assert action.choices is None
                assert action.nargs == (3 if setting.kind == "colour" else None)


@pytest.mark.parametrize("setting", [s for s in SETTINGS if s.kind in ("int", "real")], ids=lambda s: s.name)
def test_the_command_line_refuses_a_value_below_the_declared_minimum(setting):
    parser = build_parser()
    low = setting.minimum
    args = parser.parse_args(["render", "scene.usda", setting.flag, str(low)])
    assert getattr(args, setting.name) == low
    with pytest.raises(SystemExit):
        parser.parse_args(["render", "scene.usda", setting.flag, str(low - 1)])


def test_the_command_line_checks_the_whole_range_through_the_ir(usda, capsys):
    path = usda(GOOD_SPHERE)
    assert whitted.cli.main(["render", str(path), "--width", "20000", "--height", "100", "-o", str(path.with_suffix(".png"))]) == 2
    assert "width must be an integer from 1 to 16384, got 20000" in capsys.readouterr().err


def test_a_help_that_names_a_default_names_the_declared_one():
    for setting in SETTINGS:
        for said in re.findall(r"default ([0-9][0-9.e+-]*|float\d\d)", setting.help):
            assert said == str(setting.default) or float(said) == setting.default, (setting.name, said)


# --------------------------------------------------------------------------- assignment.toml


def test_assignment_toml_accepts_the_declared_settings_by_their_names():
    assert list(assignment.SETTINGS) == [s.name for s in SETTINGS if s.toml]
    assert all(assignment.SETTINGS[name] is BY_NAME[name] for name in assignment.SETTINGS)
    assert set(assignment.CASE_KEYS) >= set(assignment.SETTINGS)


@pytest.mark.parametrize("width, problem", [(16384, None), (16385, "width: 16385 must be an integer from 1 to 16384")])
def test_assignment_toml_checks_a_setting_by_its_declared_rule(tmp_path, width, problem):
    (tmp_path / "scene.usda").write_text("#usda 1.0\n" + GOOD_SPHERE)
    (tmp_path / "assignment.toml").write_text(
        f'title = "T"\n[defaults]\nwidth = {width}\n[[cases]]\nname = "a"\nscene = "scene.usda"\n'
    )
    if problem is None:
        assert assignment.load_assignment(tmp_path).cases[0].settings == {"width": width}
    else:
        with pytest.raises(assignment.AssignmentError) as caught:
            assignment.load_assignment(tmp_path)
        assert caught.value.problems == [f"assignment.toml: defaults, {problem}"]


# --------------------------------------------------------------------------- USD


def test_the_schema_has_the_declared_attributes_and_fallbacks():
    from pxr import Sdf, Usd

    definition = Usd.SchemaRegistry().FindAppliedAPIPrimDefinition(SETTINGS_API)
    assert set(definition.GetPropertyNames()) == {s.usd for s in WHITTED_SETTINGS}
    types = {"int": Sdf.ValueTypeNames.Int, "real": Sdf.ValueTypeNames.Double, "colour": Sdf.ValueTypeNames.Color3f,
             "choice": Sdf.ValueTypeNames.Token}
    for setting in WHITTED_SETTINGS:
        spec = definition.GetAttributeDefinition(setting.usd)
        assert spec.GetTypeName() == types[setting.kind], setting.usd
        fallback = definition.GetAttributeFallbackValue(setting.usd)
        if setting.kind == "colour":
            assert tuple(fallback) == pytest.approx(setting.default)
        elif setting.kind == "real":
            assert fallback == pytest.approx(setting.default)
        else:
            assert fallback == setting.default
        if setting.kind == "choice":
            assert tuple(spec.GetMetadata("allowedTokens")) == setting.choices
    assert set(USD_KINDS) == set(KINDS)
    assert {s.name for s in SCENE_SETTINGS if s.usd is None} == {"texture_filter", "adaptive_threshold"}


@pytest.mark.parametrize("setting", WHITTED_SETTINGS, ids=lambda s: s.name)
def test_the_compiler_checks_each_attribute_by_its_declared_rule(setting, usda):
    value = _outside(setting)[0][0]  # just below the range (or an unknown name)
    usd_type = {"int": "int", "real": "double", "colour": "color3f", "choice": "token"}[setting.kind]
    written = json.dumps(value) if setting.kind == "choice" else str(value)
    path = usda(GOOD_SPHERE + f'def RenderSettings "R" (prepend apiSchemas = ["{SETTINGS_API}"])\n'
                f"{{\n    {usd_type} {setting.usd} = {written}\n}}\n")
    with pytest.raises(CompileError) as caught:
        compile_file(path)
    (message,) = [str(d) for d in caught.value.diagnostics]
    expected = f"unknown token (allowed: {', '.join(setting.choices)})" if setting.kind == "choice" else f"must be {setting.rule}"
    assert f"/R.{setting.usd} = " in message and message.endswith(expected), message


def test_the_compiler_refuses_a_resolution_wider_than_16384(usda):
    path = usda(GOOD_SPHERE + 'def RenderSettings "R"\n{\n    uniform int2 resolution = (20000, 100)\n}\n')
    with pytest.raises(CompileError, match=r"/R.resolution = \(20000, 100\): resolution must be at most 16384x16384"):
        compile_file(path)
    path = usda(GOOD_SPHERE + 'def RenderSettings "R"\n{\n    uniform int2 resolution = (16384, 2)\n}\n', "edge.usda")
    assert (compile_file(path).settings.width, compile_file(path).settings.height) == (16384, 2)


# --------------------------------------------------------------------------- documents and formats


def test_the_settings_table_in_docs_matches_the_declaration():
    text = (ROOT / "docs" / "python-api.md").read_text(encoding="utf-8")
    assert ir.doc.splice_settings_doc(text) == text, "docs/python-api.md's settings table differs; run python tools/ir_doc.py"
    for setting in SETTINGS:
        assert f"| `{setting.name}` | `{setting.flag}" in text


def _agrees_with_the_declaration(properties: dict) -> None:
    """Each declared setting among a JSON Schema's ``properties`` (by field) has the declared names and bounds."""
    for setting in SCENE_SETTINGS:
        rule = properties.get(setting.field)
        if rule is None:
            continue
        if setting.kind == "choice":
            assert rule["enum"] == ([""] if setting.blank is not None else []) + list(setting.choices), setting.field
        if "minimum" in rule:
            assert rule["minimum"] == setting.minimum, setting.field
        if "maximum" in rule:
            assert rule["maximum"] == setting.maximum, setting.field
        if "exclusiveMaximum" in rule:
            assert rule["exclusiveMaximum"] == setting.below, setting.field


def test_the_handout_scene_schema_lists_the_settings_a_scene_carries():
    schema = json.loads(resources.files("whitted.handout").joinpath("schemas/scene.schema.json").read_text())
    settings = schema["properties"]["settings"]
    assert settings["required"] == [s.field for s in SCENE_SETTINGS]
    assert list(settings["properties"]) == [s.field for s in SCENE_SETTINGS]
    _agrees_with_the_declaration(settings["properties"])


def test_the_snapshot_schema_bounds_the_settings_of_its_scene_header_as_declared():
    schema = json.loads(resources.files("whitted.core").joinpath("schemas/ray-tree.schema.json").read_text())
    header = schema["$defs"]["scene"]["properties"]
    assert {"width", "height", "max_depth", "samples_per_pixel", "min_weight", "shadow_rule"} <= set(header)
    _agrees_with_the_declaration(header)


def test_the_tracer_renders_in_the_declared_precisions():
    from whitted.tracer.scene import PRECISIONS

    assert tuple(PRECISIONS) == BY_NAME["precision"].choices
