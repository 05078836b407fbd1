"""Assignment folders: assignment.toml read and checked (whitted check), variants expanded, a3 as shipped."""

from __future__ import annotations

import re
import shutil
import textwrap

import pytest

from whitted.batch.assignment import AssignmentError, expand_variants, load_assignment
from whitted.cli import main

from conftest import ROOT, SCENES

A3 = SCENES / "assignments" / "a3"


def assignment(tmp_path, toml: str, scenes=("shadows.usda",)):
    """An assignment folder in tmp_path: ``toml`` as assignment.toml and copies of shipped ``scenes`` in scenes/."""
    (tmp_path / "scenes").mkdir(parents=True, exist_ok=True)
    for name in scenes:
        shutil.copy(SCENES / name, tmp_path / "scenes" / name)
    (tmp_path / "assignment.toml").write_text(textwrap.dedent(toml))
    return tmp_path


GOOD = """\
    title = "T"
    [defaults]
    width = 32
    height = 24
    [[cases]]
    name = "a"
    scene = "scenes/shadows.usda"
    probes = [[1, 2]]
"""


def test_the_documented_example_loads_expands_and_checks(tmp_path, capsys):
    text = (ROOT / "docs" / "assignments.md").read_text()
    example = re.search(r"```toml\n(.*?)```", text, re.S).group(1)
    shutil.copytree(A3 / "scenes", tmp_path / "scenes")
    shutil.copy(A3 / "showcase.usda", tmp_path)
    (tmp_path / "assignment.toml").write_text(example)
    loaded = load_assignment(tmp_path)
    assert loaded.title == "Assignment 3: recursive ray tracing" and loaded.rubric == {}
    first = loaded.cases[0]
    assert (first.name, first.scene, first.probes, first.points) == ("one-level", "scenes/shadows.usda", ((100, 40), (80, 60)), 10)
    assert first.settings == {"width": 160, "height": 120, "depth": 1}
    expanded = expand_variants(loaded)
    assert [(c.name, c.variants) for c in expanded.cases] == [
        ("one-level", {}), ("showcase-one", {"lighting": "one"}), ("showcase-two", {"lighting": "two"}), ("glass", {"lighting": "one"}),
    ]
    assert main(["check", str(tmp_path)]) == 0
    assert "4 cases, every scene compiles" in capsys.readouterr().out


@pytest.mark.parametrize(
    "change, message",
    [
        (("title = \"T\"", "title = \"T\"\ncolour = 1"), "assignment.toml: unknown key 'colour'"),
        (("name = \"a\"", "name = \"a\"\ndepht = 2"), "case 'a' (cases[0]): unknown key 'depht' (did you mean 'depth'?)"),
        (("scene = \"scenes/shadows.usda\"", "scene = \"scenes/none.usda\""), "case 'a' (cases[0]), scene: 'scenes/none.usda': no such scene"),
        (("scene = \"scenes/shadows.usda\"", "scene = \"../shadows.usda\""), "case 'a' (cases[0]), scene: '../shadows.usda' leaves the assignment folder"),
        (("scene = \"scenes/shadows.usda\"", "scene = \"/etc/passwd\""), "case 'a' (cases[0]), scene: '/etc/passwd' leaves the assignment folder"),
        (("scene = \"scenes/shadows.usda\"", "scene = \"assignment.toml\""), "case 'a' (cases[0]), scene: 'assignment.toml' is not a USD file"),
        (("name = \"a\"", "name = \"Big Case\""), "case 'Big Case' (cases[0]), name: 'Big Case' must be made of a-z, 0-9, _ and - only"),
        (("width = 32", "width = 0"), "defaults, width: 0 must be an integer from 1 to 16384"),
        (("width = 32", "width = 32\nprecision = \"float16\""), "defaults, precision: 'float16' must be one of float64, float32"),
        (("probes = [[1, 2]]", "probes = [[1, 2]]\ndepth = 1.5"), "case 'a' (cases[0]), depth: 1.5 must be an integer from 1 to 64"),
        (("probes = [[1, 2]]", "probes = [[1, -2]]"), "case 'a' (cases[0]), probes: [[1, -2]] must be a list of [x, y] pixels"),
        (("probes = [[1, 2]]", "probes = [[1, 2], [1, 2]]"), "case 'a' (cases[0]), probes: pixel [1, 2] is listed twice"),
        (("probes = [[1, 2]]", "probes = [[1, 2]]\npoints = -1"), "case 'a' (cases[0]), points: -1 must be a number >= 0"),
        (("width = 32", "width = 32\ncolour = 1"), "defaults: unknown setting 'colour' (the settings are width"),
    ],
)
def test_a_bad_assignment_names_the_key_and_the_value_and_exits_2(tmp_path, capsys, change, message):
    folder = assignment(tmp_path, GOOD.replace(textwrap.indent(change[0], "    "), textwrap.indent(change[1], "    ")))
    with pytest.raises(AssignmentError) as caught:
        load_assignment(folder)
    assert any(message in problem for problem in caught.value.problems), caught.value.problems
    assert main(["check", str(folder)]) == 2
    assert message in capsys.readouterr().err


def test_every_problem_is_reported_at_once_and_duplicate_names_are_refused(tmp_path):
    folder = assignment(tmp_path, GOOD + '    [[cases]]\n    name = "a"\n    scene = "scenes/x.usda"\n    [[cases]]\n    name = "a"\n    scene = "scenes/shadows.usda"\n')
    with pytest.raises(AssignmentError) as caught:
        load_assignment(folder)
    problems = caught.value.problems
    assert any("case 'a' (cases[1]), scene: 'scenes/x.usda': no such scene" in p for p in problems)
    assert any("case 'a' (cases[2]), name: 'a' is already the name of case 'a' (cases[0])" in p for p in problems)


def test_a_folder_without_assignment_toml_or_with_broken_toml(tmp_path):
    with pytest.raises(AssignmentError, match="not an assignment folder"):
        load_assignment(tmp_path)
    (tmp_path / "assignment.toml").write_text("title = ")
    with pytest.raises(AssignmentError, match="not valid TOML"):
        load_assignment(tmp_path)


def test_check_compiles_each_scene_and_finds_probes_outside_the_image(tmp_path, capsys):
    folder = assignment(tmp_path, GOOD.replace("probes = [[1, 2]]", "probes = [[31, 23], [32, 5]]"))
    assert main(["check", str(folder)]) == 2
    assert "assignment.toml: case 'a' (cases[0]), probes: [32, 5] is outside the 32x24 image" in capsys.readouterr().err
    (folder / "scenes" / "shadows.usda").write_text("#usda 1.0\ndef Sphere \"Ball\" {\n    double radius = -1\n}\n")
    assert main(["check", str(folder)]) == 2
    assert "case 'a' (cases[0]), scene: 'scenes/shadows.usda'" in capsys.readouterr().err


def test_check_reports_usds_validators_by_name(tmp_path, capsys):
    folder = assignment(tmp_path, GOOD, scenes=())
    (folder / "scenes" / "shadows.usda").write_text('#usda 1.0\ndef Sphere "Ball"\n{\n}\n')  # no defaultPrim, upAxis, ...
    assert main(["check", str(folder)]) == 2
    assert "USD validation usdGeomValidators:StageMetadataChecker.MissingUpAxisMetadata" in capsys.readouterr().err


def test_check_refuses_a_scene_that_reads_a_file_outside_the_folder(tmp_path, capsys):
    folder = assignment(tmp_path / "a", GOOD.replace("shadows.usda", "room.usda"), scenes=())
    shutil.copy(SCENES / "textured_room.usda", folder / "scenes" / "room.usda")
    shutil.copytree(SCENES / "textures", tmp_path / "a" / "scenes" / "textures")
    assert main(["check", str(folder)]) == 0
    capsys.readouterr()
    outside = tmp_path / "textures"
    shutil.move(folder / "scenes" / "textures", outside)
    text = (folder / "scenes" / "room.usda").read_text().replace("@./textures/", f"@{outside}/")
    (folder / "scenes" / "room.usda").write_text(text)
    assert main(["check", str(folder)]) == 2
    assert "outside the assignment folder" in capsys.readouterr().err


def test_expand_names_a_missing_variant_set(tmp_path):
    folder = assignment(tmp_path, GOOD + '    expand = "lighting"\n')
    with pytest.raises(AssignmentError, match=r"case 'a' \(cases\[0\]\), expand: 'lighting': .*no prim .* variant set named 'lighting'"):
        expand_variants(load_assignment(folder))


def test_the_a3_assignment_checks_and_covers_issue_8s_cases():
    a3 = expand_variants(load_assignment(A3))
    names = [c.name for c in a3.cases]
    assert 8 <= len(names) <= 12 and len(set(names)) == len(names)
    assert all(2 <= len(c.probes) <= 4 for c in a3.cases)
    depths = {c.settings.get("depth") for c in a3.cases if c.scene == "scenes/depth_ladder.usda"}
    assert depths == {1, 2, 3, 4, 5}
    scenes = {c.scene for c in a3.cases}
    assert {"scenes/shadows.usda", "scenes/refraction.usda", "scenes/csg_lens.usda", "scenes/textured_room.usda", "scenes/cornell_room.usda"} <= scenes
    assert main(["check", str(A3)]) == 0


def test_the_a3_copies_of_shipped_scenes_equal_the_originals():
    """a3 holds copies (an assignment folder is whole); they must not drift from scenes/."""
    for path in sorted((A3 / "scenes").rglob("*")):
        if path.is_file():
            original = SCENES / path.relative_to(A3 / "scenes")
            assert path.read_bytes() == original.read_bytes(), f"{path.name} differs from {original}: copy it again"


def test_check_names_a_variant_the_scene_does_not_have(tmp_path, capsys):
    shutil.copytree(A3 / "scenes", tmp_path / "scenes")
    shutil.copy(A3 / "showcase.usda", tmp_path)
    (tmp_path / "assignment.toml").write_text(
        'title = "T"\n[[cases]]\nname = "s"\nscene = "showcase.usda"\nvariants = { lighting = "three" }\nwidth = 32\n'
    )
    assert main(["check", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "case 's' (cases[0]), scene: 'showcase.usda'" in err and "variant set 'lighting' has no variant 'three'" in err
