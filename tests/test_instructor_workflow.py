"""The instructor's workflow: check and golden report every problem of an assignment in one run, warnings are
never swallowed, nothing is rendered or left behind when something is wrong, and the messages name the case."""

from __future__ import annotations

import re
import shutil
import textwrap
from pathlib import Path

from whitted.batch.assignment import read_assignment
from whitted.cli import main

from conftest import SCENES

ROOM = """#usda 1.0
(
    defaultPrim = "World"
    metersPerUnit = 1
    upAxis = "Y"
)

def Xform "World"
{
    def Camera "Camera"
    {
        double3 xformOp:translate = (0, 1, 6)
        uniform token[] xformOpOrder = ["xformOp:translate"]
    }
    def SphereLight "Lamp"
    {
        float inputs:intensity = 1
        double3 xformOp:translate = (2, 4, 4)
        uniform token[] xformOpOrder = ["xformOp:translate"]
    }
    def Sphere "Ball" (prepend apiSchemas = ["MaterialBindingAPI"])
    {
        double RADIUS_ATTRIBUTE = 0.7
        double3 xformOp:translate = (0, 1, 0)
        uniform token[] xformOpOrder = ["xformOp:translate"]
        rel material:binding = </World/Red>
    }
    def Material "Red" (prepend apiSchemas = ["WhittedMaterialAPI"])
    {
        color3f whitted:diffuseColor = (0.8, 0.1, 0.1)
        float whitted:specularExponnent = 30
    }
}
"""


def assignment(folder: Path, toml: str, scene: str = ROOM.replace("RADIUS_ATTRIBUTE", "raduis")) -> Path:
    (folder / "scenes").mkdir(parents=True)
    (folder / "scenes" / "room.usda").write_text(scene)
    (folder / "assignment.toml").write_text(textwrap.dedent(toml))
    return folder


GOOD = """\
    title = "A4"

    [[cases]]
    name = "room"
    scene = "scenes/room.usda"
    width = 32
    height = 24
    probes = [[16, 12]]
"""


def test_compile_warnings_reach_check_and_golden_and_strict_makes_them_errors(tmp_path, capsys):
    folder = assignment(tmp_path / "a4", GOOD)
    assert main(["check", str(folder)]) == 0
    err = capsys.readouterr().err
    assert "warning: assignment.toml: case 'room' (cases[0]), scene: 'scenes/room.usda'" in err
    assert "/World/Ball.raduis: unread attribute; did you mean radius?" in err
    assert "/World/Red.whitted:specularExponnent: unread attribute; did you mean whitted:specularExponent?" in err
    assert main(["check", str(folder), "--strict"]) == 2
    assert re.search(r"--strict: the \d+ warning\(s\) above are errors", capsys.readouterr().err)
    golden = tmp_path / "golden"
    assert main(["golden", str(folder), "-o", str(golden), "--strict", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "did you mean radius?" in err and "nothing was rendered" in err and not golden.exists()
    assert main(["golden", str(folder), "-o", str(golden), "--quiet", "--workers", "1"]) == 0
    assert "warning: assignment.toml: case 'room' (cases[0])" in capsys.readouterr().err and (golden / "room.png").is_file()


def test_a_rubric_typo_stops_check_and_golden(tmp_path, capsys):
    folder = assignment(tmp_path / "a4", GOOD + "\n[rubric]\nimage_wieght = 0.4\n")
    for command in (["check", str(folder)], ["golden", str(folder), "-o", str(tmp_path / "golden"), "--quiet"]):
        assert main(command) == 2
        assert "rubric: unknown key 'image_wieght' (did you mean 'image_weight'?)" in capsys.readouterr().err
    assert not (tmp_path / "golden").exists()


def test_every_problem_of_an_assignment_is_reported_in_one_run(tmp_path, capsys):
    shutil.copy(SCENES / "assignments" / "a3" / "showcase.usda", tmp_path / "showcase.usda")
    shutil.copytree(SCENES / "assignments" / "a3" / "scenes", tmp_path / "a4" / "scenes")
    shutil.copy(tmp_path / "showcase.usda", tmp_path / "a4" / "showcase.usda")
    folder = tmp_path / "a4"
    (folder / "assignment.toml").write_text(textwrap.dedent("""\
        title = "A4"
        [[cases]]
        name = "twice"
        scene = "scenes/shadows.usda"
        [[cases]]
        name = "twice"
        scene = "scenes/shadows.usda"
        [[cases]]
        name = "lit"
        scene = "showcase.usda"
        expand = "lightning"
        [[cases]]
        name = "three"
        scene = "showcase.usda"
        variants = { lighting = "three" }
        [[cases]]
        name = "typo"
        scene = "scenes/shadows.usda"
        prbes = [[1, 1]]
    """))
    _, problems = read_assignment(folder)
    text = "\n".join(problems)
    assert "case 'twice' (cases[1]), name: 'twice' is already the name of case 'twice' (cases[0])" in text
    assert "case 'lit' (cases[2]), expand: 'lightning'" in text
    assert "case 'typo' (cases[4]): unknown key 'prbes' (did you mean 'probes'?)" in text
    assert main(["check", str(folder)]) == 2
    err = capsys.readouterr().err
    assert "already the name of" in err and "'lightning'" in err and "'prbes'" in err
    assert "case 'three' (cases[3]), scene: 'showcase.usda'" in err and "no variant 'three'" in err


def test_every_error_of_a_scene_is_reported_in_one_run(tmp_path, capsys):
    scene = ROOM.replace("RADIUS_ATTRIBUTE", "radius").replace("0.7", "-0.7").replace(
        "float whitted:specularExponnent = 30", 'float whitted:kd = -2\n        token whitted:fresnel = "schlik"')
    folder = assignment(tmp_path / "a4", GOOD, scene)
    assert main(["check", str(folder)]) == 2
    err = capsys.readouterr().err
    assert "/World/Ball.radius = -0.7: radius must be a finite number > 0" in err
    assert "/World/Red.whitted:kd = -2.0: must be >= 0" in err
    assert "/World/Red.whitted:fresnel = 'schlik': unknown token" in err


def test_golden_checks_every_probe_first_and_leaves_nothing_behind(tmp_path, capsys):
    folder = assignment(tmp_path / "a4", GOOD.replace("probes = [[16, 12]]", "probes = [[16, 12], [70, 10]]"))
    golden = tmp_path / "golden"
    assert main(["golden", str(folder), "-o", str(golden), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "case 'room' (cases[0]), probes: [70, 10] is outside the 32x24 image" in err
    assert "Traceback" not in err and "Compute Failed" not in err and "rendering" not in err
    assert not golden.exists()
    (folder / "assignment.toml").write_text("title = ")
    assert main(["golden", str(folder), "-o", str(golden), "--quiet"]) == 2
    assert "not valid TOML" in capsys.readouterr().err and not golden.exists()


def test_golden_refuses_a_folder_inside_the_assignment_unless_asked(tmp_path, capsys):
    folder = assignment(tmp_path / "a4", GOOD)
    inside = folder / "golden"
    assert main(["golden", str(folder), "-o", str(inside), "--quiet"]) == 2
    assert "inside the assignment folder" in capsys.readouterr().err and not inside.exists()
    assert main(["golden", str(folder), "-o", str(inside), "--quiet", "--inside-assignment", "--workers", "1"]) == 0
    assert (inside / "manifest.json").is_file()


def test_messages_a_new_instructor_meets(tmp_path, capsys):
    folder = assignment(tmp_path / "a4", GOOD.replace('title = "A4"\n', ""))
    assert main(["check", str(folder)]) == 2
    assert "no title: give the assignment one (title = " in capsys.readouterr().err
    folder.joinpath("assignment.toml").write_text(textwrap.dedent(GOOD))
    assert main(["check", str(folder / "assignment.toml")]) == 0  # the file itself names its folder
    capsys.readouterr()
    assert main(["check", str(folder / "scenes" / "room.usda")]) == 2
    assert "a file, not an assignment folder" in capsys.readouterr().err


def test_a_file_outside_the_folder_is_named_in_full(tmp_path, capsys):
    folder = assignment(tmp_path / "a", GOOD.replace("room.usda", "tex.usda"))
    shutil.copy(SCENES / "textured_room.usda", folder / "scenes" / "tex.usda")
    outside = tmp_path / "elsewhere"
    shutil.copytree(SCENES / "textures", outside)
    text = (folder / "scenes" / "tex.usda").read_text().replace("@./textures/", f"@{outside}/")
    (folder / "scenes" / "tex.usda").write_text(text)
    assert main(["check", str(folder)]) == 2
    assert f"uses {outside}/" in capsys.readouterr().err


def test_a_variant_that_a_local_opinion_overrides_is_warned_about(tmp_path, capsys):
    folder = tmp_path / "a6"
    shutil.copytree(SCENES / "assignments" / "a3" / "scenes", folder / "scenes")
    (folder / "lit.usda").write_text(textwrap.dedent("""\
        #usda 1.0
        (
            defaultPrim = "World"
            metersPerUnit = 1
            upAxis = "Y"
            subLayers = [@scenes/shadows.usda@]
        )

        over "World" (
            variants = { string lighting = "left" }
            prepend variantSets = "lighting"
        )
        {
            over "Key"
            {
                double3 xformOp:translate = (0, 9, 0)
            }
            variantSet "lighting" = {
                "left" {
                    def SphereLight "Key"
                    {
                        float inputs:intensity = 1
                        double3 xformOp:translate = (-4, 5, 2)
                        uniform token[] xformOpOrder = ["xformOp:translate"]
                    }
                }
                "right" {
                    def SphereLight "Key"
                    {
                        float inputs:intensity = 1
                        double3 xformOp:translate = (4, 5, 2)
                        uniform token[] xformOpOrder = ["xformOp:translate"]
                    }
                }
            }
        }
    """))
    (folder / "assignment.toml").write_text('title = "T"\n[[cases]]\nname = "lit"\nscene = "lit.usda"\nexpand = "lighting"\nwidth = 32\n')
    assert main(["check", str(folder)]) == 0
    err = capsys.readouterr().err
    assert "case 'lit' (cases[0]) (lighting=left), variants: 'lighting': its variants author /World/Key.xformOp:translate differently" in err
    assert "every variant composes to (0, 9, 0)" in err


def test_a_missing_texture_is_one_line_before_anything_is_rendered(tmp_path, capsys):
    folder = assignment(tmp_path / "a", GOOD.replace("room.usda", "tex.usda"))
    shutil.copy(SCENES / "textured_room.usda", folder / "scenes" / "tex.usda")
    shutil.copytree(SCENES / "textures", folder / "scenes" / "textures")
    (folder / "scenes" / "textures" / "bricks.png").unlink()
    assert main(["golden", str(folder), "-o", str(tmp_path / "golden"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "bricks.png" in err and "Traceback" not in err and not (tmp_path / "golden").exists()
