"""The student kit: its example tracers hand in a tiny assignment from its handout and get every point.

The Python example runs in a process of its own that never imports ``pxr``
or ``whitted``; the C++ example is built with the tutorial's g++ command.
Both write snapshots that ``whitted validate-trace`` accepts and that the
grader, against goldens built here, gives full credit with no diagnosis.
The kit's writers keep numbers exact, escape names and refuse NaN and
infinity with the ray and the field named.
"""

from __future__ import annotations

import json
import math
import re
import subprocess
import sys

import pytest

from whitted.cli import main

from conftest import ROOT
from kit_helpers import BALL_PROBES, cpp_programs, load_kit, tiny  # noqa: F401  (fixtures)

NO_COURSE_TOOL = """
import runpy, sys
sys.argv = sys.argv[1:]  # the example's path, then its arguments
runpy.run_path(sys.argv[0], run_name="__main__")
loaded = sorted(m for m in sys.modules if m.split(".")[0] in ("pxr", "whitted", "numpy"))
assert not loaded, f"the example imported {loaded}"
"""


def _grade(golden, submission):
    from whitted.grader.golden import load_golden
    from whitted.grader.grade import grade_submission
    from whitted.grader.rubric import make_rubric

    g = load_golden(golden)
    return grade_submission(submission, g, make_rubric(g.rubric))


def _probe_args():
    return [str(v) for probe in BALL_PROBES for v in probe]


def _full_credit(feedback):
    (case,) = feedback["cases"]
    assert case["score"] == case["points"] == 10, case
    assert case["diagnoses"] == [] and feedback["lines"] == []
    assert set(case["concepts"]) >= {"primary", "local", "shadows", "reflection", "depth"}
    assert all(v == 1 for v in case["concepts"].values())


@pytest.fixture(scope="module")
def python_submission(tiny, tmp_path_factory):
    _, _, handout = tiny
    folder = tmp_path_factory.mktemp("python-student") / "submission"
    example = handout / "kit" / "example.py"
    subprocess.run([sys.executable, "-c", NO_COURSE_TOOL, str(example), str(handout / "scenes" / "ball.json"), str(folder), *_probe_args()],
                   check=True, cwd=handout, timeout=120)
    return folder


def test_the_python_example_hands_in_full_marks_without_pxr_or_whitted(tiny, python_submission, capsys):
    _, golden, _ = tiny
    names = sorted(p.name for p in python_submission.iterdir())
    assert names == ["ball.png", "ball.px26_22.tree.json", "ball.px26_26.tree.json"]
    assert main(["validate-trace", *map(str, sorted(python_submission.glob("*.json")))]) == 0
    _full_credit(_grade(golden, python_submission))


def test_the_cpp_example_hands_in_full_marks_and_the_same_trees(tiny, cpp_programs, python_submission, tmp_path):
    _, golden, handout = tiny
    example, _ = cpp_programs
    folder = tmp_path / "submission"
    subprocess.run([str(example), str(handout / "scenes" / "ball.json"), str(folder), *_probe_args()], check=True, timeout=60)
    assert main(["validate-trace", *map(str, sorted(folder.glob("*.json")))]) == 0
    _full_credit(_grade(golden, folder))
    # The same tracer in both languages: the same rays, to the last bit, and the same pixels.
    for x, y in BALL_PROBES:
        name = f"ball.px{x}_{y}.tree.json"
        mine, theirs = (json.loads((f / name).read_text()) for f in (folder, python_submission))
        assert dict(mine, generator="") == dict(theirs, generator="")
    from whitted.core.image_io import read_image

    assert (read_image(folder / "ball.png")[0] == read_image(python_submission / "ball.png")[0]).all()


def test_the_examples_refuse_what_they_do_not_trace(tmp_path):
    from whitted import SceneBuilder
    from whitted.handout.scene_json import write_scene

    builder = SceneBuilder()
    builder.material("glass", kt=0.9, kd=0.1)
    builder.sphere((0, 0, 0), 1, material="glass", name="/Glass")
    builder.point_light((0, 4, 4), name="/Lamp")
    builder.camera((0, 0, 5), (0, 0, 0), name="")
    path = write_scene(tmp_path / "glass.json", builder.build(), case="glass")[-1]
    proc = subprocess.run([sys.executable, str(ROOT / "kit" / "example.py"), str(path), str(tmp_path / "out")], capture_output=True, text=True)
    assert proc.returncode != 0 and "does not handle material glass (kt > 0 or Fresnel)" in proc.stderr


def test_the_python_kit_writes_exact_numbers_and_escaped_names(tmp_path):
    from whitted.core import trace_format

    kit = load_kit()
    snap = kit.Snapshot(generator='my "tracer" \\ \x01')
    probe = snap.probe(3, 4)
    r = probe.ray("primary", [0.1, 1e-300, -2.5e17], [0.0, 0.6, 0.8])
    probe.hit(r, 1e-16, '/World/Odd "name"\n\u00e9', [1 / 3, 2 / 3, 0.1 + 0.2], [0, 0, 1], True)
    probe.shadow(r, "/World/Sun", [0, 0, 1], 0.25, blocked_by="/World/Glass", blocked_t=0.5)
    probe.local(r, [0.1, 0.2, 0.3])
    child = probe.ray("reflected", [1 / 3, 2 / 3, 0.3], [0, 0, 1], weight=0.5, parent=r)
    probe.color(child, [0.01, 0.02, 0.03])
    probe.color(r, [0.105, 0.21, 0.315])
    path = tmp_path / "kit.tree.json"
    snap.write(path)
    data = trace_format.load(path)
    hit = data["probes"][0]["samples"][0]["hit"]
    assert hit["point"] == [1 / 3, 2 / 3, 0.1 + 0.2] and hit["t"] == 1e-16
    assert hit["prim"] == '/World/Odd "name"\n\u00e9' and data["generator"] == 'my "tracer" \\ \x01'
    assert data["probes"][0]["color"] == [0.105, 0.21, 0.315] and data["probes"][0]["pixel"] == [3, 4]
    assert hit["shadows"][0]["length"] is None and hit["shadows"][0]["blocked_by"] == {"prim": "/World/Glass", "t": 0.5}


@pytest.mark.parametrize("mistake, message", [
    (lambda p: p.ray("primary", [0, 0, math.nan], [0, 0, 1]), "origin[2] is nan; JSON has no NaN or infinity"),
    (lambda p: p.hit(p.ray("primary", [0, 0, 0], [0, 0, 1]), math.inf, "/A", [0, 0, 0], [0, 0, 1], True),
     "probe px0_0, ray s0: hit.t is inf"),
    (lambda p: p.ray("primary", [0, 0, 0], [0, 0, 2]), "direction must be a unit vector, got length 2: normalize it"),
    (lambda p: p.ray("reflected", [0, 0, 0], [0, 0, 1], parent=p.ray("primary", [0, 0, 0], [0, 0, 1])),
     "a reflected ray starts at a hit; record the parent's hit first"),
    (lambda p: p.local(p.ray("primary", [0, 0, 0], [0, 0, 1]), [0, 0, 0]), "the local colour belongs to a hit"),
])
def test_the_python_kit_refuses_with_the_ray_and_the_field(mistake, message):
    kit = load_kit()
    probe = kit.Snapshot().probe(0, 0)
    with pytest.raises(kit.KitError, match=re.escape(message)):
        mistake(probe)


def test_the_python_kit_refuses_an_unfinished_tree_when_writing():
    kit = load_kit()
    snap = kit.Snapshot()
    probe = snap.probe(0, 0)
    probe.hit(probe.ray("primary", [0, 0, 0], [0, 0, 1]), 1.0, "/A", [0, 0, 1], [0, 0, 1], True)
    with pytest.raises(kit.KitError, match=r"probe px0_0, ray s0: has no colour; call color\(\) for every ray"):
        snap.dumps()


def test_the_cpp_kit_writes_exact_numbers_escapes_names_refuses_nan_and_reads_the_scene(cpp_programs, tmp_path, tiny):
    from whitted.core import trace_format
    from whitted.core.image_io import read_image

    _, checks = cpp_programs
    _, _, handout = tiny
    out = tmp_path / "checks.json"
    proc = subprocess.run([str(checks), str(out), str(handout / "scenes" / "ball.json")], capture_output=True, text=True, check=True)
    results = {k: v for line in proc.stdout.splitlines() for k, v in json.loads(line).items()}
    data = trace_format.load(out)
    hit = data["probes"][0]["samples"][0]["hit"]
    assert hit["point"] == [1 / 3, 2 / 3, 0.1 + 0.2] and hit["t"] == 1e-16
    assert data["probes"][0]["samples"][0]["origin"] == [0.1, 1e-300, -2.5e17]
    assert hit["prim"] == '/World/Odd "name"\n\u00e9' and data["generator"] == 'checks "quoted" \\ \x01'
    assert hit["shadows"][0] == {"light": "/World/Sun", "direction": [0, 0, 1], "length": None, "transmittance": 0.25,
                                 "blocked_by": {"prim": "/World/Glass", "t": 0.5}}
    assert "origin[2] is not finite" in results["nan"] and "JSON has no NaN or infinity" in results["nan"]
    assert "hit.t is not finite" in results["infinite_t"]
    assert results["unit"].endswith("direction must be a unit vector, got length 2: normalize it")
    assert results["no_colour"] == "probe px0_0, ray s0: has no colour; call color() for every ray"
    scene = json.loads((handout / "scenes" / "ball.json").read_text())
    assert results["width"] == scene["settings"]["width"] and results["eye"] == scene["camera"]["eye"]
    assert results["materials"] == len(scene["materials"])
    png, _ = read_image(f"{out}.png")  # two stored deflate blocks
    assert png.shape == (150, 200, 3) and png[0, 0, 0] == 0 and png[149, 199, 1] == 1


def test_the_cpp_reader_reads_csg_trees_ellipsoids_and_exact_texels(cpp_programs, tmp_path):
    from whitted.handout.scene_json import write_scene
    from whitted.scene_files import load_scene

    from conftest import SCENES

    _, checks = cpp_programs
    kit = load_kit()
    for name in ("csg_lens", "textured_room"):
        scene = load_scene(SCENES / f"{name}.usda")
        path = write_scene(tmp_path / f"{name}.json", scene, case=name)[-1]
        proc = subprocess.run([str(checks), str(tmp_path / f"{name}.tree.json"), str(path)], capture_output=True, text=True, check=True)
        results = {k: v for line in proc.stdout.splitlines() for k, v in json.loads(line).items()}
        assert results["eye"] == scene.camera.eye.tolist() and results["materials"] == len(scene.materials.names)
        assert results["ellipsoids"] == (0 if scene.ellipsoids is None else len(scene.ellipsoids.material))
        if scene.csg is not None:
            assert results["csg_nodes"] == int(scene.csg.root[0] - scene.csg.first_node[0] + 1)
        texture = next((t for t in kit.load_scene(path)["textures"] if t["kind"] == "image"), None)
        if texture is not None:
            image = kit.read_pfm(texture["files"]["pfm"])
            assert results["texel"] == list(image.texel(image.width - 1, 0)) and results["size"] == [image.width, image.height]
