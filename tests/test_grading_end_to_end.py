"""The whole loop on Assignment 3: goldens from the assignment, a class graded against them, no stand-ins."""

from __future__ import annotations

import csv
import json
import shutil

import pytest

from whitted.cli import main

from conftest import ROOT

A3 = ROOT / "scenes" / "assignments" / "a3"


@pytest.fixture(scope="module")
def golden(tmp_path_factory):
    folder = tmp_path_factory.mktemp("a3") / "golden"
    assert main(["golden", str(A3), "-o", str(folder), "--workers", "1", "--quiet"]) == 0
    return folder


def test_a_submission_equal_to_the_goldens_gets_full_credit_and_no_diagnosis(golden, tmp_path, capsys):
    manifest = json.loads((golden / "manifest.json").read_text())
    class_folder = tmp_path / "class"
    exact, images_only = class_folder / "exact", class_folder / "images_only"
    exact.mkdir(parents=True)
    images_only.mkdir()
    for case in manifest["cases"]:
        shutil.copy(golden / case["outputs"]["png"], exact)
        shutil.copy(golden / case["outputs"]["png"], images_only)
        for tree in case["outputs"]["trees"].values():
            shutil.copy(golden / tree, exact)
    report = tmp_path / "report"
    assert main(["grade", "--golden", str(golden), "--submissions", str(class_folder), "-o", str(report), "--workers", "0"]) == 0
    capsys.readouterr()
    rows = {row["student"]: row for row in csv.DictReader((report / "grades.csv").open())}
    total = sum(case["points"] for case in manifest["cases"])
    assert float(rows["exact"]["total"]) == pytest.approx(total)
    feedback = json.loads((report / "exact" / "feedback.json").read_text())
    assert [d for case in feedback["cases"] for d in case["diagnoses"]] == []
    assert all(v == 1 for case in feedback["cases"] for v in case["concepts"].values())
    # Without trees only the tree credit is lost, and the feedback says why.
    lacking = json.loads((report / "images_only" / "feedback.json").read_text())
    assert float(rows["images_only"]["total"]) < total
    assert {d["code"] for case in lacking["cases"] for d in case["diagnoses"]} == {"missing-tree"}
