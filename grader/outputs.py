"""The grader's outputs, each written atomically: per student ``feedback.json`` and Gradescope's ``results.json``,
and the class's ``grades.csv``.

``feedback.json`` is the student's full result (:func:`whitted.grader.grade.grade_read_submission`)
and is written last: its presence, with a fingerprint that still matches, is what marks a
student as done when a batch is run again. A batch adds the submission's ``signature`` and, once
the whole class is graded, the ``similar`` submissions (:mod:`whitted.grader.similarity`).
``grades.csv`` keeps the scores to four decimals (the pages show two, cut).
"""

from __future__ import annotations

import csv
import io
import json
import re
from pathlib import Path

from whitted.core.files import atomic_path

FEEDBACK = "feedback.json"
RESULTS = "results.json"
GRADES = "grades.csv"
SAFE_NAME = re.compile(r"[^A-Za-z0-9._@+-]")


def report_folder_name(student: str) -> str:
    """A student's folder name in the report: their name with anything but ``A-Za-z0-9._@+-`` made ``_``."""
    name = SAFE_NAME.sub("_", student).lstrip(".") or "_"
    return name[:120]


def write_json(path: Path, data) -> Path:
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(data, indent=2, sort_keys=True, allow_nan=False) + "\n", encoding="utf-8")
    return path


def gradescope_results(result: dict) -> dict:
    """Gradescope's ``results.json``: the score, and one test per case (name, score, max_score, status, output, visibility)."""
    tests = []
    for case in result["cases"]:
        output = [f"image: {case['image']['level']} credit"] + [f"  {r}" for r in case["image"]["reasons"]]
        output += [f"{concept}: {credit:.0%}" for concept, credit in case["concepts"].items()]
        output += [f"[{d['code']}] {d['message']}" for d in case["diagnoses"]]
        output += case["lines"]
        tests.append({
            "name": f"case {case['case']}",
            "score": case["score"],
            "max_score": case["points"],
            "status": "passed" if case["score"] >= case["points"] else "failed",
            "output": "\n".join(output),
            "visibility": "visible",
        })
    return {
        "score": result["total"],
        "output": "\n".join(result["lines"]) or "all files read",
        "tests": tests,
        "visibility": "visible",
    }


def write_student(report: Path, result: dict) -> Path:
    """Write ``REPORT/<student>/results.json`` then ``feedback.json`` (the done marker), each atomically."""
    folder = Path(report) / report_folder_name(result["student"])
    folder.mkdir(parents=True, exist_ok=True)
    for stale in folder.glob(".*"):  # temporary files of a run killed while writing
        if stale.is_file():
            stale.unlink(missing_ok=True)
    write_json(folder / RESULTS, gradescope_results(result))
    write_json(folder / FEEDBACK, result)
    return folder


def read_feedback(report: Path, student: str) -> dict | None:
    """A student's earlier ``feedback.json``, or ``None`` when there is none (or it cannot be read)."""
    path = Path(report) / report_folder_name(student) / FEEDBACK
    try:
        return json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None


def grades_table(results: list[dict], case_names: list[str]) -> str:
    """``grades.csv``: one row per student (sorted by name): total, max, each case's score, each concept's mean credit,
    and ``similar``: the students whose submissions are flagged as similar (``;``-separated; for the instructor)."""
    concepts = sorted({c for r in results for case in r["cases"] for c in case["concepts"]} | {"image"})
    header = ["student", "total", "max"] + [f"case:{name}" for name in case_names] + [f"concept:{c}" for c in concepts] + ["similar"]
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(header)
    for result in sorted(results, key=lambda r: r["student"]):
        scores = {case["case"]: case["score"] for case in result["cases"]}
        credits: dict[str, list[float]] = {}
        for case in result["cases"]:
            if case.get("status") == "failed":
                continue  # its golden failed: it counts 0 in the total, and judges no concept
            credits.setdefault("image", []).append(case["image"]["credit"])
            for concept, credit in case["concepts"].items():
                credits.setdefault(concept, []).append(credit)
        row = [result["student"], _number(result["total"]), _number(result["max"])]
        row += [_number(scores[name]) if name in scores else "" for name in case_names]
        row += [_number(sum(credits[c]) / len(credits[c])) if c in credits else "" for c in concepts]
        row.append("; ".join(f["student"] for f in result.get("similar") or []))
        writer.writerow(row)
    return out.getvalue()


def write_grades(report: Path, results: list[dict], case_names: list[str]) -> Path:
    path = Path(report) / GRADES
    with atomic_path(path) as tmp:
        tmp.write_text(grades_table(results, case_names), encoding="utf-8")
    return path


def _number(value: float) -> str:
    return f"{value:.4f}".rstrip("0").rstrip(".") if value != int(value) else str(int(value))
