"""The demo class of ``make demo`` (demo/make_submissions.py), generated and graded end to end on a few cases.

Right students (whitted itself, float32, 4 spp) must get every point and no
diagnosis; each buggy one (a wrong tracer of demo/wrong_tracers.py) must lose
credit under its concept with its code. ``make demo`` does the same on the
whole of Assignment 3.
"""

from __future__ import annotations

import importlib.util
import json
import shutil
import sys

import pytest

from whitted.cli import main

from conftest import ROOT, a3_subset

A3 = ROOT / "scenes" / "assignments" / "a3"
CASES = ["one-level", "showcase-one", "depth-2"]  # shadows, glass and mirror, a depth: every bug below shows
STUDENTS = ["correct", "spp4", "refraction-exit", "reflection-unweighted", "srgb-twice",
            "independent-correct", "independent-inverted-ratio", "independent-acne"]  # the last three: the tracer written from the docs


def _load_generator():
    spec = importlib.util.spec_from_file_location("make_submissions", ROOT / "demo" / "make_submissions.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules["make_submissions"] = module  # the module puts its folder on sys.path: worker processes import it by this name
    spec.loader.exec_module(module)
    return module


demo = _load_generator()


def graded_class(folder, cases, students):
    """Goldens of the ``cases`` of a3, the ``students`` generated (two processes) and graded: the report folder."""
    assignment = a3_subset(folder / "a3", cases)
    golden, submissions, report = folder / "golden", folder / "submissions", folder / "report"
    assert main(["golden", str(assignment), "-o", str(golden), "--workers", "1", "--quiet"]) == 0
    written = demo.make_submissions(assignment, submissions, students, cases, workers=2)
    assert [p.name for p in written] == students
    assert sorted(p.name for p in written[0].iterdir()) == sorted(
        name for name in (f.name for f in golden.iterdir()) if name.endswith((".png", ".tree.json"))
    )
    quiet = ["--workers", "0", "--quiet"]
    assert main(["grade", "--golden", str(golden), "--submissions", str(submissions), "-o", str(report), *quiet]) == 0
    return report


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    return graded_class(tmp_path_factory.mktemp("demo"), CASES, STUDENTS)


def test_right_students_get_full_credit_and_buggy_ones_lose_it_under_their_concept_with_their_code(report):
    assert demo.check_report(report, STUDENTS) == []
    feedback = {name: json.loads((report / name / "feedback.json").read_text()) for name in STUDENTS}
    assert feedback["correct"]["total"] == feedback["correct"]["max"] == 4 + 10 + 10
    assert feedback["independent-correct"]["total"] == feedback["independent-correct"]["max"]
    for name in ("refraction-exit", "reflection-unweighted", "srgb-twice", "independent-inverted-ratio", "independent-acne"):
        assert feedback[name]["total"] < feedback[name]["max"], name
    codes = {case["case"]: {d["code"] for d in case["diagnoses"]} for case in feedback["independent-acne"]["cases"]}
    assert "surface-acne" in codes["one-level"] or "self-intersection" in codes["one-level"], codes


def test_the_check_names_a_student_graded_otherwise_than_expected(report, tmp_path):
    """Feedback swapped between a right and a buggy student: the check reports both."""
    swapped = tmp_path / "report"
    for mine, theirs in (("correct", "srgb-twice"), ("srgb-twice", "correct")):
        (swapped / mine).mkdir(parents=True)
        shutil.copy(report / theirs / "feedback.json", swapped / mine / "feedback.json")
    problems = demo.check_report(swapped, ["correct", "srgb-twice", "spp4"])
    assert [line.split(":")[0] for line in problems] == ["correct"] * len(CASES) + ["srgb-twice", "spp4"]
    assert "diagnoses: encoding" in problems[0] and "with the diagnosis encoding" in problems[-2] and "no " in problems[-1]


def test_independent_tracers_are_never_flagged_as_similar_submissions(report):
    """whitted's own students and the independent tracer's are independent work: no pair of them is flagged, the two
    right ones least of all (their images are the golden's). The independent tracer's variants are one program, and its
    files say so: it is what a class of copies looks like (docs/grading.md, "Similar submissions")."""
    similar = {name: {f["student"]: f for f in json.loads((report / name / "feedback.json").read_text())["similar"]}
               for name in STUDENTS}
    assert "independent-correct" not in similar["correct"] and "correct" not in similar["independent-correct"]
    for name in STUDENTS:
        own = name.startswith("independent-")
        assert all(other.startswith("independent-") == own for other in similar[name]), (name, sorted(similar[name]))
    for name in ("correct", "spp4", "refraction-exit", "reflection-unweighted", "srgb-twice"):
        assert similar[name] == {}, name
    assert similar["independent-correct"]["independent-inverted-ratio"]["identical_files"]  # the same trees where glass is not met


def test_every_student_has_an_expectation_and_unknown_names_are_refused(tmp_path):
    independent_correct = [f"independent-{v}" for v in demo.CORRECT_VARIANTS]
    assert set(demo.EXPECTED) == {s.name for s in demo.STUDENTS}
    assert len(demo.STUDENTS) == 3 + 9 + 2 + 1 + len(independent_correct) + len(demo.INDEPENDENT_BUGS)
    assert [name for name, expected in demo.EXPECTED.items() if expected is None] == ["correct", "float32", "spp4", *independent_correct]
    with pytest.raises(ValueError, match="no demo student 'nobody'"):
        demo.make_submissions(A3, tmp_path, ["nobody"])
    with pytest.raises(ValueError, match="no case 'nothing'"):
        demo.make_submissions(A3, tmp_path, ["correct"], ["nothing"])


def test_a_4_spp_student_gets_full_credit_on_the_cases_with_glass(tmp_path):
    """The a3 probes sit inside regions: every 16-spp sample of a probe meets what its centre meets.

    A probe pixel crossed by an edge (the slab's face, a sphere's rim seen in a mirror) is ill-posed: a
    correct student's other sampling of it meets another surface. The assignment's probes were chosen so.
    """
    report = graded_class(tmp_path, ["refraction", "walls"], ["spp4"])
    assert demo.check_report(report, ["spp4"]) == []
