"""Handouts (whitted handout) hold no answer; the self-check (whitted selfcheck) says what the grader would.

A handout is written from the assignment alone: no file of it equals or
embeds a golden file, no image in it is a render, and no number a golden
tree found by tracing appears in it. Its handin.json and README list the
expanded case names and every file to hand in; the self-check reads a
submission with the grader's own reading and messages.
"""

from __future__ import annotations

import hashlib
import json
import re
import shutil
import zipfile

import numpy as np
import pytest

from whitted.cli import main

from conftest import ROOT
from kit_helpers import A3_CASES, a3_golden, tiny  # noqa: F401  (fixtures)

A3 = ROOT / "scenes" / "assignments" / "a3"
A3_NAMES = ["one-level", "showcase-one", "showcase-two", "refraction", "depth-1", "depth-2", "depth-3", "depth-4", "depth-5",
            "walls", "csg-lens", "textured-floor"]


@pytest.fixture(scope="module")
def a3_handout(tmp_path_factory):
    folder = tmp_path_factory.mktemp("a3-handout") / "handout"
    assert main(["handout", str(A3), "-o", str(folder)]) == 0
    return folder


def _traced_numbers(golden) -> set[str]:
    """Numbers a golden tree found by tracing (hit t, points, colours, secondary and point-light shadow directions), as JSON writes them."""
    found = set()
    for tree in golden.glob("*.tree.json"):
        document = json.loads(tree.read_text())

        def walk(ray, primary):
            if not primary:
                found.update(json.dumps(v) for v in ray["direction"])
            found.update(json.dumps(v) for v in ray["color"])
            if ray["hit"] is not None:
                hit = ray["hit"]
                found.update(json.dumps(v) for v in [hit["t"], *hit["point"], *hit["local"]])
                for shadow in hit["shadows"]:
                    if shadow["length"] is not None:  # a distant light's direction is the scene's own
                        found.update(json.dumps(v) for v in shadow["direction"] + [shadow["length"]])
            for child in ray["children"]:
                walk(child, False)

        for probe in document["probes"]:
            for sample in probe["samples"]:
                walk(sample, True)
    # Short numbers (0.0, 1.0, 0.5) are inputs as often as results; a traced number has many digits.
    return {n for n in found if len(n.strip("-").replace(".", "").lstrip("0")) >= 10}


def _holds_no_golden(handout, golden):
    golden_files = {p.name: p.read_bytes() for p in golden.iterdir() if p.is_file()}
    digests = {hashlib.sha256(b).hexdigest() for b in golden_files.values()}
    traced = _traced_numbers(golden)
    assert len(traced) > 20
    golden_images = [np.asarray(_pixels(golden / name)) for name in golden_files if name.endswith(".png")]
    files = [p for p in handout.rglob("*") if p.is_file()]
    for path in files:
        data = path.read_bytes()
        assert hashlib.sha256(data).hexdigest() not in digests, f"{path} is a golden file"
        assert not path.name.endswith((".exr", ".tree.json")) and path.name != "manifest.json", path
        for name, content in golden_files.items():
            assert len(content) < 64 or content not in data, f"{path} embeds {name}"
        if path.suffix in (".json", ".md", ".toml", ".usda", ".py", ".hpp", ".cpp"):
            text = path.read_text()
            numbers = set(re.findall(r"-?\d+\.\d+(?:e[-+]?\d+)?", text))
            assert not numbers & traced, f"{path} holds numbers of the golden trees: {sorted(numbers & traced)[:5]}"
        if path.suffix in (".png", ".ppm", ".pfm"):
            pixels = np.asarray(_pixels(path))
            assert path.parent.name == "textures", f"{path}: an image that is not a texture"
            for image in golden_images:
                assert pixels.shape != image.shape or not np.allclose(pixels, image, atol=2 / 255), f"{path} is a render"
    return files


def _pixels(path):
    from whitted.core.image_io import read_image

    if path.suffix == ".png":
        return read_image(path)[0]
    from kit_helpers import load_kit

    kit = load_kit()
    image = kit.read_pfm(path) if path.suffix == ".pfm" else kit.read_ppm(path)
    values = np.array(image.data, dtype=np.float64).reshape(image.height, image.width, image.channels)
    return values / 255 if path.suffix == ".ppm" else values


def test_the_a3_handout_holds_no_answer(a3_handout, a3_golden):
    files = _holds_no_golden(a3_handout, a3_golden)
    # What it holds: the scenes as given, the JSON scenes, the textures, the lists, the schemas, the plugin, the kit.
    relative = {p.relative_to(a3_handout).as_posix() for p in files}
    assert {"README.md", "handin.json", "assignment/assignment.toml", "kit/whitted_kit.py", "kit/whitted_kit.hpp",
            "kit/example.py", "kit/example.cpp", "kit/README.md", "schemas/scene.schema.json", "schemas/ray-tree.schema.json",
            "usd-plugin/plugInfo.json", "usd-plugin/resources/generatedSchema.usda"} <= relative
    assert {f"scenes/{name}.json" for name in A3_NAMES} <= relative
    for name in relative:
        if name.startswith("assignment/"):
            assert (a3_handout / name).read_bytes() == (A3 / name.removeprefix("assignment/")).read_bytes(), name
    textures = [n for n in relative if n.startswith("scenes/textures/")]
    assert len(textures) == 6 and {n.rsplit(".", 1)[1] for n in textures} == {"pfm", "ppm", "png"}  # bricks and globe


def test_a_handout_holds_no_golden_file_nor_any_number_they_traced(tiny):
    _, golden, handout = tiny
    _holds_no_golden(handout, golden)


def test_handin_json_and_the_readme_list_the_expanded_cases_and_every_file(a3_handout):
    handin = json.loads((a3_handout / "handin.json").read_text())
    assert handin["format"] == "whitted-handin" and handin["version"] == 1
    assert [c["name"] for c in handin["cases"]] == A3_NAMES
    showcase = handin["cases"][1]
    assert showcase["expanded_from"] == {"name": "showcase", "variant_set": "lighting", "variant": "one"}
    assert showcase["variants"] == {"lighting": "one"} and showcase["scene"] == "assignment/showcase.usda"
    assert showcase["files"]["trees"] == ["showcase-one.px91_55.tree.json", "showcase-one.px64_52.tree.json", "showcase-one.px40_64.tree.json"]
    assert showcase["settings"] == {"width": 160, "height": 120, "spp": 1, "depth": 5, "seed": 0, "precision": "float64",
                                    "shadow_rule": "opaque", "texture_filter": ""}
    assert len(handin["files"]) == 12 + sum(len(c["probes"]) for c in handin["cases"])
    assert "showcase.png" not in handin["files"] and "showcase-two.png" in handin["files"]
    readme = (a3_handout / "README.md").read_text()
    assert "`showcase-one` (case `showcase` of assignment.toml, variant lighting = one)" in readme
    assert all(f"`{name}`" in readme for name in handin["files"])
    # Each case's JSON scene is at the case's settings.
    scene = json.loads((a3_handout / "scenes" / "depth-3.json").read_text())
    assert (scene["settings"]["max_depth"], scene["settings"]["width"], scene["case"]) == (3, 160, "depth-3")


def test_the_readmes_reference_command_writes_whitted_s_own_trees(tiny, monkeypatch, capsys):
    _, golden, handout = tiny
    readme = (handout / "README.md").read_text()
    (command,) = [line.strip() for line in readme.splitlines() if line.strip().startswith("whitted trace")]
    monkeypatch.chdir(handout)
    assert main(command.split()[1:]) == 0
    capsys.readouterr()
    for tree in golden.glob("*.tree.json"):
        mine = json.loads((handout / "reference" / "ball" / tree.name).read_text())
        theirs = json.loads(tree.read_text())
        mine["scene"].pop("source"), theirs["scene"].pop("source")
        assert mine == theirs
    assert main(["diff-trace", str(handout / "reference" / "ball" / "ball.px26_22.tree.json"), str(golden / "ball.px26_22.tree.json")]) == 0


def test_a_handout_is_refused_inside_the_assignment_or_over_a_golden_or_a_foreign_folder(tiny, tmp_path, capsys):
    assignment, golden, _ = tiny
    assert main(["handout", str(assignment), "-o", str(assignment / "handout")]) == 2
    assert main(["handout", str(assignment), "-o", str(golden)]) == 2
    (tmp_path / "mine").mkdir()
    (tmp_path / "mine" / "notes.txt").write_text("mine")
    assert main(["handout", str(assignment), "-o", str(tmp_path / "mine")]) == 2
    err = capsys.readouterr().err
    assert "inside the assignment folder" in err and "a golden folder?" in err and "not empty and not a handout" in err
    assert (tmp_path / "mine" / "notes.txt").read_text() == "mine"


def test_selfcheck_says_what_the_grader_would(tiny, tmp_path, capsys):
    _, golden, handout = tiny
    good = tmp_path / "good"
    good.mkdir()
    for name in ("ball.png", "ball.px26_22.tree.json", "ball.px26_26.tree.json"):
        shutil.copy(golden / name, good)
    assert main(["selfcheck", str(handout), str(good)]) == 0
    assert "ball: ok (ball.png 64 x 48, 8-bit, 3 channels)" in capsys.readouterr().out
    # A zip of a folder is read the same way.
    with zipfile.ZipFile(tmp_path / "good.zip", "w") as archive:
        for path in good.iterdir():
            archive.write(path, f"good/{path.name}")
    assert main(["selfcheck", str(handout), str(tmp_path / "good.zip")]) == 0
    capsys.readouterr()

    bad = tmp_path / "bad"
    bad.mkdir()
    from whitted.core.image_io import write_image

    write_image(bad / "ball.png", np.zeros((24, 32, 3)))
    other = json.loads((golden / "ball.px26_22.tree.json").read_text())
    other["probes"][0]["pixel"] = [1, 1]
    (bad / "ball.px26_22.tree.json").write_text(json.dumps(other))
    (bad / "ball.px26_26.tree.json").write_text('{"format": "whitted-ray-tree", "version": 1, "probes": [{"t": nan}]}')
    (bad / "bal.px26_22.tree.json").write_text("{}")
    assert main(["selfcheck", str(handout), str(bad)]) == 1
    out = capsys.readouterr().out
    assert "ball.png: the image is 32 x 24 pixels; the golden is 64 x 48 (never cropped or resized)" in out
    assert "ball.px26_22.tree.json: The snapshot has no probe of pixel [26, 22]" in out
    assert "ball.px26_26.tree.json: not a valid ray-tree snapshot: not JSON: nan at line 1" in out
    assert "bal.px26_22.tree.json: ignored: not an image or tree of any case of this assignment (did you mean ball.px26_22.tree.json?)" in out
    assert "0 of 1 cases complete" in out


def test_selfcheck_names_the_expanded_cases_of_a_name_from_assignment_toml(a3_handout, tmp_path, capsys):
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "showcase.png").write_bytes(b"\x89PNG\r\n\x1a\n")
    assert main(["selfcheck", str(a3_handout), str(tmp_path / "sub")]) == 1
    out = capsys.readouterr().out
    assert ("showcase.png: ignored: not an image or tree of any case of this assignment (case showcase of assignment.toml "
            "is handed in as one case per variant of lighting: showcase-one.png and showcase-two.png)") in out
    assert main(["selfcheck", str(tmp_path), str(tmp_path / "sub")]) == 2
    assert "handin.json: cannot read the handout's list of files" in capsys.readouterr().err
    assert main(["selfcheck", str(a3_handout), str(tmp_path / "absent")]) == 2
    assert "absent: no such folder or .zip file" in capsys.readouterr().err
