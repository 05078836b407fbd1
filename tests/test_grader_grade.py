"""Grading a class: scores, feedback, Gradescope's results, grades.csv, resuming, Dask and the command.

The tree side (``whitted.grader.trees.grade_trees``) is another module's job; these tests use a small
stand-in with its interface, put in place for each test only.
"""

from __future__ import annotations

import csv
import json
import os
import re
import sys
import types
import zipfile
from dataclasses import dataclass, field

import numpy as np
import pytest

from whitted.core import trace_format
from whitted.core.colours import srgb_encode
from whitted.core.image_io import write_image
from whitted.grader import grade as grade_module
from whitted.grader.class_grading import grade_batch

PROBES = [(12, 9), (4, 15)]


@dataclass
class StandInDiagnosis:
    concept: str
    code: str
    message: str
    evidence: dict
    case: str = ""


@dataclass
class StandInResult:
    credit: dict
    diagnoses: list = field(default_factory=list)
    matched_rays: int = 0
    golden_rays: int = 0
    ray_status: dict = field(default_factory=dict)


def _kinds(snapshot: dict) -> list[str]:
    return [ray["kind"] for probe in snapshot["probes"] for ray in trace_format.iter_rays(probe)]


def stand_in_grade_trees(golden, student, *, features, tolerances=None):
    """Full credit per concept when the rays' kinds agree, none otherwise or when the tree is missing."""
    concepts = ("primary", "local", "shadows")
    if student is None:
        return StandInResult({c: 0.0 for c in concepts}, golden_rays=len(_kinds(golden)))
    same = _kinds(student) == _kinds(golden)
    diagnoses = [] if same else [StandInDiagnosis("depth", "depth-off-by-one", "rays differ", {"rays": len(_kinds(student))})]
    return StandInResult({c: 1.0 if same else 0.0 for c in concepts}, diagnoses)


@pytest.fixture(autouse=True)
def trees_stand_in(monkeypatch):
    module = types.ModuleType("whitted.grader.trees")
    module.grade_trees = stand_in_grade_trees
    monkeypatch.setitem(sys.modules, "whitted.grader.trees", module)


@pytest.fixture(scope="module")
def scene():
    from conftest import make_ir

    return make_ir(
        spheres=[((0, 0, 0), 1.0, 1)],
        planes=[((0, -1, 0), (4, 0, 0), (0, 0, 4), (0, 1, 0), 0)],
        lights=[("point", (2, 4, 3), (1, 1, 1))],
        materials=({"kd": 0.8}, {"kd": 0.5, "kr": 0.3, "ks": 0.5}),
        width=24, height=18, max_depth=2,
    )


@pytest.fixture(scope="module")
def rendered(scene):
    import whitted

    image = whitted.render(scene).array
    trees = {p: whitted.trace(scene, pixel=p).to_json() for p in PROBES}
    shallow = {p: whitted.trace(scene, pixel=p, depth=1).to_json() for p in PROBES}
    return {"linear": image, "float32": whitted.render(scene, precision="float32").array, "trees": trees, "shallow": shallow}


@pytest.fixture
def golden(tmp_path, rendered):
    folder = tmp_path / "golden"
    folder.mkdir()
    write_image(folder / "c1.exr", rendered["linear"])
    write_image(folder / "c1.png", rendered["linear"])
    trees = {}
    for (x, y), text in rendered["trees"].items():
        name = f"c1.px{x}_{y}.tree.json"
        (folder / name).write_text(text)
        trees[f"{x},{y}"] = name
    cases = [
        {"name": "c1", "points": 10, "features": ["spheres", "planes", "shadows"], "probes": [list(p) for p in PROBES],
         "outputs": {"exr": "c1.exr", "png": "c1.png", "trees": trees}, "status": "ok"},
        {"name": "c2", "points": 5, "status": "failed", "error": "the scene did not compile"},
    ]
    manifest = {"format": "whitted-golden", "version": 1, "rubric": {}, "cases": cases}
    (folder / "manifest.json").write_text(json.dumps(manifest))
    return folder


def _student(root, name, rendered, *, image="png", trees="right", pixels=None):
    folder = root / name
    folder.mkdir(parents=True)
    linear = rendered["linear"] if pixels is None else pixels
    if image == "png":
        write_image(folder / "c1.png", linear)
    elif image == "exr":
        write_image(folder / "c1.exr", linear)
    for (x, y), text in rendered["trees" if trees == "right" else "shallow"].items():
        if trees != "none":
            (folder / f"c1.px{x}_{y}.tree.json").write_text(text)
    return folder


@pytest.fixture
def submissions(tmp_path, rendered):
    root = tmp_path / "submissions"
    _student(root, "alice", rendered)
    _student(root, "bob", rendered, image="exr", pixels=rendered["float32"])
    twice = _student(root, "carol", rendered, image="none")
    from whitted.core.image_io import encode_srgb

    import OpenImageIO as oiio

    codes = np.round(srgb_encode(srgb_encode(rendered["linear"])) * 255).astype(np.uint8)
    out = oiio.ImageOutput.create(str(twice / "c1.png"))
    out.open(str(twice / "c1.png"), oiio.ImageSpec(24, 18, 3, oiio.UINT8))
    out.write_image(codes)
    out.close()
    _student(root, "dave", rendered, trees="none")
    _student(root, "erin", rendered, trees="shallow")
    with zipfile.ZipFile(root / "frank.zip", "w") as archive:
        archive.writestr("../c1.png", b"x")
        archive.writestr("c1.png", encode_srgb(rendered["linear"]).tobytes())  # raw bytes, not a PNG
        archive.writestr("c1.px12_9.tree.json", '{"format": "whitted-ray-tree", "version": 2}')
    (root / "gina").mkdir()
    _student(root, "ivy", rendered, pixels=rendered["linear"][:-2])
    os.symlink(golden_outside := root.parent / "outside", root / "hank")
    golden_outside.mkdir()
    return root


def _by_student(batch):
    return {r["student"]: r for r in batch.results}


def test_a_class_is_graded_with_credit_where_it_is_due(golden, submissions, tmp_path):
    batch = grade_batch(golden, submissions, tmp_path / "report", workers=0, progress=False)
    results = _by_student(batch)
    assert sorted(results) == ["alice", "bob", "carol", "dave", "erin", "frank", "gina", "hank", "ivy"]
    for name in ("alice", "bob"):
        case, failed = results[name]["cases"]
        assert results[name]["total"] == 10 and results[name]["max"] == 15 and case["diagnoses"] == [], name
        assert case["concepts"] == {"encoding": 1.0, "local": 1.0, "primary": 1.0, "shadows": 1.0}
        # A failed golden keeps its points in the maximum: shown as failed, 0 for everyone, never dropped.
        assert failed["case"] == "c2" and failed["status"] == "failed" and failed["score"] == 0 and failed["points"] == 5
    assert "the golden of case c2 failed" in " ".join(results["alice"]["lines"])
    carol, _ = results["carol"]["cases"]
    assert carol["image"]["level"] == "none" and carol["concepts"]["encoding"] == 0.0
    assert [(d["case"], d["concept"], d["code"]) for d in carol["diagnoses"]] == [("c1", "encoding", "encoding")]
    assert results["carol"]["total"] == 5  # the trees are right
    dave, _ = results["dave"]["cases"]
    assert results["dave"]["total"] == 5 and dave["image"]["level"] == "full"
    assert sum("no ray tree for this probe" in line for line in dave["lines"]) == 2
    erin, _ = results["erin"]["cases"]
    assert [d["code"] for d in erin["diagnoses"]] == ["depth-off-by-one"] and erin["diagnoses"][0]["evidence"]["probe"] == [12, 9]
    frank = results["frank"]
    text = "\n".join(frank["lines"] + frank["cases"][0]["lines"])
    assert frank["total"] == 0
    assert "../c1.png: refused" in text and "not a PNG file" in text and "format version 2" in text
    assert results["gina"]["total"] == 0 and "missing" in " ".join(results["gina"]["cases"][0]["lines"])
    assert "symbolic link" in " ".join(results["hank"]["lines"])
    ivy, _ = results["ivy"]["cases"]
    assert ivy["image"]["level"] == "none" and ivy["image"]["reasons"] == [
        "the image is 24 x 16 pixels; the golden is 24 x 18 (never cropped or resized)"
    ]
    assert results["ivy"]["total"] == 5


def test_a_broken_golden_folder_is_bad_input_naming_the_file(golden, submissions, tmp_path, capsys):
    from whitted.cli import main

    (golden / "c1.px4_15.tree.json").write_text("{")
    args = ["grade", "--golden", str(golden), "--submissions", str(submissions), "-o", str(tmp_path / "r"), "--workers", "0"]
    assert main(args) == 2
    assert "the golden tree of probe (4, 15)" in capsys.readouterr().err
    (golden / "manifest.json").write_text(json.dumps({"format": "whitted-golden", "version": 2, "cases": []}))
    assert main(args) == 2
    assert "golden manifest version 2; this whitted reads version 1" in capsys.readouterr().err


def test_the_outputs_feedback_results_and_grades_csv(golden, submissions, tmp_path):
    report = tmp_path / "report"
    grade_batch(golden, submissions, report, workers=0, progress=False)
    feedback = json.loads((report / "carol" / "feedback.json").read_text())
    diagnosis = feedback["cases"][0]["diagnoses"][0]
    assert set(diagnosis) == {"case", "concept", "code", "message", "evidence"}
    results = json.loads((report / "carol" / "results.json").read_text())
    assert results["score"] == 5 and results["tests"][0]["max_score"] == 10
    assert set(results["tests"][0]) == {"name", "score", "max_score", "status", "output", "visibility"}
    assert results["tests"][0]["status"] == "failed" and "[encoding]" in results["tests"][0]["output"]
    with open(report / "grades.csv", newline="") as stream:
        rows = list(csv.DictReader(stream))
    assert [r["student"] for r in rows] == ["alice", "bob", "carol", "dave", "erin", "frank", "gina", "hank", "ivy"]
    alice = rows[0]
    assert (alice["total"], alice["max"], alice["case:c1"], alice["case:c2"], alice["concept:image"], alice["concept:shadows"]) == (
        "10", "15", "10", "0", "1", "1")
    assert rows[2]["concept:encoding"] == "0"
    assert not [p for p in report.rglob(".*")]  # no temporary file left


def test_a_batch_killed_mid_way_and_run_again_loses_nothing_and_counts_nothing_twice(golden, submissions, tmp_path, monkeypatch):
    clean = tmp_path / "clean"
    grade_batch(golden, submissions, clean, workers=0, progress=False)

    report = tmp_path / "report"
    calls = []
    real = grade_module.grade_read_submission

    def killed_on_the_fourth(submission, *args):
        calls.append(submission.student)
        if len(calls) == 4:
            raise KeyboardInterrupt  # what a kill looks like from inside
        return real(submission, *args)

    monkeypatch.setattr(grade_module, "grade_read_submission", killed_on_the_fourth)
    with pytest.raises(KeyboardInterrupt):
        grade_batch(golden, submissions, report, workers=0, progress=False)
    assert not (report / "grades.csv").exists()
    done = sorted(p.parent.name for p in report.glob("*/feedback.json"))
    assert done == ["alice", "bob", "carol"]
    (report / "dave").mkdir(exist_ok=True)
    (report / "dave" / ".feedback.abc.json").write_text("{half")  # a write cut short by a kill

    monkeypatch.setattr(grade_module, "grade_read_submission", real)
    rerun = grade_batch(golden, submissions, report, workers=0, progress=False)
    assert sorted(rerun.reused) == done and len(rerun.graded) == 6
    assert (report / "grades.csv").read_text() == (clean / "grades.csv").read_text()
    for student in ("alice", "dave", "hank"):
        assert (report / student / "feedback.json").read_text() == (clean / student / "feedback.json").read_text()
    assert not (report / "dave" / ".feedback.abc.json").exists()

    # A changed submission is graded again; the unchanged ones are not.
    write_image(submissions / "alice" / "c1.png", np.zeros((18, 24, 3)))
    again = grade_batch(golden, submissions, report, workers=0, progress=False)
    assert again.graded == ["alice"] and _by_student(again)["alice"]["total"] == 5


def test_the_command_grades_on_a_dask_scheduler(golden, submissions, tmp_path, capsys):
    from dask.distributed import LocalCluster

    from whitted.cli import main

    report = tmp_path / "report"
    # Threads in this process, so that the tree stand-in is seen by the workers too.
    with LocalCluster(n_workers=2, processes=False, protocol="tcp", host="127.0.0.1", dashboard_address="127.0.0.1:0") as cluster:
        code = main(["grade", "--golden", str(golden), "--submissions", str(submissions), "-o", str(report),
                     "--scheduler", cluster.scheduler_address, "--quiet"])
    assert code == 0
    assert (report / "grades.csv").read_text() == grade_batch(golden, submissions, tmp_path / "inline", workers=0, progress=False).grades_csv.read_text()
    assert "9 graded" in capsys.readouterr().out


def test_the_default_local_cluster_grades_in_worker_processes(golden, submissions, tmp_path):
    """Worker processes on 127.0.0.1 (a case without probes here: the tree stand-in lives in this process only)."""
    manifest = json.loads((golden / "manifest.json").read_text())
    manifest["cases"][0]["probes"] = []
    (golden / "manifest.json").write_text(json.dumps(manifest))
    batch = grade_batch(golden, submissions, tmp_path / "report", workers=2, progress=False)
    inline = grade_batch(golden, submissions, tmp_path / "inline", workers=0, progress=False)
    assert batch.errors == [] and len(batch.graded) == 9
    assert batch.grades_csv.read_text() == inline.grades_csv.read_text()
    assert _by_student(batch)["alice"]["total"] == 10 and _by_student(batch)["carol"]["total"] == 0


def test_the_command_prints_the_class_table_and_refuses_bad_options(golden, submissions, tmp_path, capsys):
    from whitted.cli import main

    assert main(["grade", "--golden", str(golden), "--submissions", str(submissions), "-o", str(tmp_path / "r"), "--workers", "0"]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    assert lines[1].startswith("alice") and "10 / 15" in lines[1]  # as the report shows scores; the failed case c2 keeps its 5 points
    assert any(line.startswith("carol") and "encoding" in line for line in lines)
    assert "the golden of case c2 failed" in out
    assert main(["grade", "--golden", str(golden), "-o", str(tmp_path / "r")]) == 2
    assert "needs --submissions" in capsys.readouterr().err
    rubric = tmp_path / "bad.toml"
    rubric.write_text("[rubric]\nimage_wieght = 0.5\n")
    assert main(["grade", "--golden", str(golden), "--submissions", str(submissions), "-o", str(tmp_path / "r"),
                 "--workers", "0", "--rubric", str(rubric)]) == 2
    assert "did you mean 'image_weight'" in capsys.readouterr().err


def test_the_manifest_rubric_and_a_rubric_file_change_the_split_of_points(golden, submissions, tmp_path):
    manifest = json.loads((golden / "manifest.json").read_text())
    manifest["rubric"] = {"image_weight": 0.6, "partial_credit": 0.2}
    (golden / "manifest.json").write_text(json.dumps(manifest))
    batch = grade_batch(golden, submissions, tmp_path / "m", workers=0, progress=False)
    assert _by_student(batch)["dave"]["total"] == 6  # the image only: 0.6 of 10
    rubric = tmp_path / "rubric.toml"
    rubric.write_text("image_weight = 0.8\n")
    batch = grade_batch(golden, submissions, tmp_path / "r", rubric_file=rubric, workers=0, progress=False)
    assert _by_student(batch)["dave"]["total"] == 8  # the file wins over the manifest


def test_gradescope_mode_reads_and_writes_under_the_autograder_root(golden, rendered, tmp_path, capsys):
    import shutil

    from whitted.cli import main

    root = tmp_path / "autograder"
    shutil.copytree(golden, root / "source" / "golden")
    _student(root, "submission", rendered, trees="none")
    assert main(["grade", "--gradescope", "--autograder-root", str(root)]) == 0
    results = json.loads((root / "results" / "results.json").read_text())
    assert results["score"] == 5 and [t["name"] for t in results["tests"]] == ["case c1", "case c2"]
    assert results["tests"][0]["visibility"] == "visible" and "no ray tree" in results["tests"][0]["output"]
    assert "score 5 / 15" in capsys.readouterr().out
    assert main(["grade", "--gradescope", "--autograder-root", str(root), "-o", str(tmp_path)]) == 2


def _chromium():
    import shutil

    return shutil.which("chromium") or shutil.which("chromium-browser")


def _screenshot(page, out, size="1300,1400"):
    import subprocess

    subprocess.run(
        [_chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--hide-scrollbars", f"--window-size={size}",
         f"--screenshot={out}", page.as_uri()],
        check=True, capture_output=True, timeout=120,
    )
    from matplotlib.image import imread

    return np.round(imread(out)[..., :3] * 255).astype(int)


def _dom(page):
    import subprocess

    done = subprocess.run([_chromium(), "--headless", "--no-sandbox", "--disable-gpu", "--dump-dom", page.as_uri()],
                          check=True, capture_output=True, text=True, timeout=120)
    return done.stdout


@pytest.mark.skipif(_chromium() is None, reason="needs Chromium (Debian's chromium; make tools installs it)")
def test_the_html_report_shows_the_class_table_and_each_students_images_in_a_browser(golden, submissions, tmp_path):
    report = tmp_path / "report"
    batch = grade_batch(golden, submissions, report, workers=0, progress=False)
    dom = _dom(batch.html)
    students = re.findall(r'<tr class="student">.*?</tr>', dom, re.S)
    assert len(students) == 9 and ">alice<" in students[0] and "encoding" in dom
    assert dom.index(">alice<") < dom.index(">carol<") and dom.index(">bob<") < dom.index(">frank<")  # sorted by score
    shot = _screenshot(batch.html, tmp_path / "class.png")
    bars = np.all(np.abs(shot - [74, 123, 183]) <= 3, axis=2)
    assert bars.sum() > 500  # the histogram's bars are drawn

    page = report / "carol" / "index.html"
    dom = _dom(page)
    assert dom.count("<img") == 3 and ">encoding<" in dom
    # carol's two probes match the golden: each is drawn once, from the golden panel, and said to match
    assert dom.count('<g class="tree golden">') == 2 and dom.count('<g class="tree submitted">') == 0
    assert dom.count("every ray matches the golden tree") == 2
    shot = _screenshot(page, tmp_path / "carol.png")
    from matplotlib.image import imread

    for name in ("../golden/c1.png", "c1.submitted.png"):
        pixels = np.round(imread(page.parent / name)[..., :3] * 255).astype(int)
        colours, counts = np.unique(pixels.reshape(-1, 3), axis=0, return_counts=True)
        common = colours[np.argmax(counts)]
        shown = np.all(np.abs(shot - common) <= 3, axis=2).sum()
        assert shown > 0.5 * counts.max() * (312 / 24) ** 2, name  # drawn 13 times as wide


def test_a_batch_killed_with_sigkill_and_run_again_gives_the_same_report(golden, rendered, tmp_path):
    """A real kill of the command (a case without probes: the tree stand-in lives in this process only)."""
    import signal
    import subprocess
    import time

    manifest = json.loads((golden / "manifest.json").read_text())
    manifest["cases"][0]["probes"] = []
    (golden / "manifest.json").write_text(json.dumps(manifest))
    root = tmp_path / "class"
    for i in range(16):
        _student(root, f"s{i:02d}", rendered, trees="none", pixels=rendered["linear"] * (0.9 + 0.005 * i))
    report = tmp_path / "report"
    command = [sys.executable, "-m", "whitted.cli", "grade", "--golden", str(golden), "--submissions", str(root),
               "-o", str(report), "--workers", "0", "--quiet"]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while len(list(report.glob("*/feedback.json"))) < 2 and time.time() < deadline and process.poll() is None:
        time.sleep(0.02)
    process.send_signal(signal.SIGKILL)
    process.wait()
    finished = len(list(report.glob("*/feedback.json")))
    assert 2 <= finished < 16 and not (report / "grades.csv").exists()
    rerun = grade_batch(golden, root, report, workers=0, progress=False)
    clean = grade_batch(golden, root, tmp_path / "clean", workers=0, progress=False)
    assert len(rerun.reused) == finished and len(rerun.graded) == 16 - finished
    assert rerun.grades_csv.read_text() == clean.grades_csv.read_text()
    assert not [p for p in report.rglob(".*")]
