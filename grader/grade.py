"""Grading one student against the goldens: image credit, tree credit per concept, diagnoses, lines.

The result is a JSON-ready dict (what ``feedback.json`` holds)::

    {"student", "fingerprint", "total", "max", "lines": [...],
     "cases": [{"case", "points", "score", "image": {"level", "credit", "metrics", "reasons"},
                "concepts": {concept: credit in [0, 1]}, "diagnoses": [...], "lines": [...]}]}

A case's points are split: ``image_weight`` (rubric) for the image, the rest
in equal shares over the concepts that the tree diff credits
(:func:`whitted.grader.trees.grade_trees`, averaged over the probes that judge each).
The ``encoding`` concept is judged from the image and reported with the
others; its error already costs the image credit, so it costs no more points.
"""

from __future__ import annotations

import hashlib
from pathlib import Path

from . import GRADER_VERSION
from .golden import Golden, GoldenCase
from .image_metrics import compare, normalise
from .rubric import ImageGrade, Rubric, judge_image, no_image
from .submission import Problem, Submission, case_image, case_tree, extra_files, read_submission, tree_name


SPECKLE_CAUSES = frozenset({"self-intersection", "inverted-ratio", "refraction-exit", "no-total-internal-reflection"})
"""Tree diagnoses that explain dark speckles in an image: where the trees file one, the image's ``surface-acne`` is not filed."""


def fingerprint(submission: Submission, golden: Golden, rubric: Rubric) -> str:
    """A digest of everything a grade depends on: the files handed in, the goldens, the rubric, the grader."""
    digest = hashlib.sha256()
    for part in (GRADER_VERSION, golden.fingerprint, repr(sorted(rubric.as_dict().items())), submission.error or ""):
        digest.update(part.encode() + b"\0")
    for name in sorted(submission.files):
        digest.update(name.encode() + b"\0" + hashlib.sha256(submission.files[name]).digest())
    for problem in submission.problems:
        digest.update(str(problem).encode() + b"\0")
    return digest.hexdigest()


def grade_submission(path: str | Path, golden: Golden, rubric: Rubric, student: str | None = None) -> dict:
    """Grade the submission at ``path``; never raises for anything in the submission."""
    submission = read_submission(path, student)
    return grade_read_submission(submission, golden, rubric)


def grade_read_submission(submission: Submission, golden: Golden, rubric: Rubric, assets: dict | None = None) -> dict:
    """Grade a read submission. ``assets``, when given, receives per case what the HTML page draws:
    ``{"golden": srgb, "submitted": srgb or None, "delta": per-pixel dE2000 or None,
    "trees": {probe: (golden tree, student tree or None, ray status, tree grade)}}`` (the tree grade of
    :func:`whitted.grader.trees.grade_trees`, from which the report marks what differs)."""
    lines = [str(p) for p in submission.problems]
    if submission.error:
        lines.insert(0, f"the submission: {submission.error}")
    lines.extend(reason for _, reason, _ in golden.skipped)
    expected = set()
    graded = {}
    for case in golden.cases:
        expected |= {f"{case.name}.png", f"{case.name}.exr"} | {tree_name(case.name, p) for p in case.probes}
        graded[case.name] = grade_case(submission, case, rubric, assets)
    for name, reason, points in golden.skipped:
        expected |= {f"{name}.png", f"{name}.exr"} | {n for n in submission.files if n.startswith(f"{name}.px")}
        graded[name] = failed_case(name, reason, points)
    cases = [graded[name] for name in (golden.order or list(graded)) if name in graded]
    lines.extend(str(p) for p in extra_files(submission, expected))
    total = round(sum(c["score"] for c in cases), 6)
    return {
        "student": submission.student,
        "fingerprint": fingerprint(submission, golden, rubric),
        "total": total,
        "max": golden.max_points,
        "lines": lines,
        "cases": cases,
    }


def failed_case(name: str, reason: str, points: float) -> dict:
    """The record of a case whose golden failed: 0 of its points, shown as failed, with the reason."""
    return {
        "case": name, "points": points, "score": 0.0, "status": "failed",
        "image": {"level": "none", "credit": 0.0, "metrics": {}, "reasons": [reason]},
        "concepts": {}, "diagnoses": [], "lines": [reason],
    }


def grade_case(submission: Submission, case: GoldenCase, rubric: Rubric, assets: dict | None = None) -> dict:
    """One case: the image against the golden, each probe's tree against the golden tree (``assets``: see above)."""
    problems: list[Problem] = []
    drawn = {"golden": None, "submitted": None, "delta": None, "trees": {}}
    if assets is not None:
        assets[case.name] = drawn
    image_grade, metrics = _grade_image(submission, case, rubric, problems, drawn)
    concept_sums: dict[str, float] = {}
    concept_probes: dict[str, int] = {}  # how many probes judged each concept (a probe may reach no glass)
    diagnoses = [dict(d, case=case.name) for d in image_grade.diagnoses]
    by_code: dict[tuple[str, str], dict] = {}
    if case.probes:
        from whitted.grader.trees import grade_trees

        for probe in case.probes:
            student_tree, tree_problems = case_tree(submission, case.name, probe)
            problems.extend(tree_problems)
            result = grade_trees(case.trees[probe], student_tree, features=case.features, tolerances=None)
            drawn["trees"][probe] = (case.trees[probe], student_tree, dict(getattr(result, "ray_status", {}) or {}), result)
            for concept, credit in result.credit.items():
                concept_sums[concept] = concept_sums.get(concept, 0.0) + float(credit)
                concept_probes[concept] = concept_probes.get(concept, 0) + 1
            for diagnosis in result.diagnoses:
                _merge_diagnosis(by_code, case.name, diagnosis, probe)
    _case_root_causes(by_code)
    if {code for _, code in by_code} & SPECKLE_CAUSES:
        # The trees name what speckles the image (rays meeting their own surface, a wrong refraction): that diagnosis says it.
        diagnoses = [d for d in diagnoses if d["code"] != "surface-acne"]
    for merged in by_code.values():
        if merged["code"] == "missing-tree" and len(merged["evidence"]["probes"]) > 1:
            files = ", ".join(tree_name(case.name, tuple(p)) for p in merged["evidence"]["probes"])
            merged["message"] = f"No ray tree was submitted for {len(merged['evidence']['probes'])} probes ({files}), so their tree credit is lost."
        diagnoses.append(merged)
    tree_concepts = {c: s / concept_probes[c] for c, s in sorted(concept_sums.items())}
    image_share = rubric.image_weight if tree_concepts else 1.0
    tree_credit = sum(tree_concepts.values()) / len(tree_concepts) if tree_concepts else 0.0
    score = case.points * (image_share * image_grade.credit + (1 - image_share) * tree_credit)
    # Without an image the encoding is not judged: a missing image is not an encoding error.
    concepts = dict(tree_concepts) if image_grade.encoding_credit is None else dict(tree_concepts, encoding=image_grade.encoding_credit)
    return {
        "case": case.name,
        "points": case.points,
        "score": round(score, 6),
        "image": {"level": image_grade.level, "credit": image_grade.credit, "metrics": metrics, "reasons": image_grade.reasons},
        "concepts": {c: round(v, 6) for c, v in sorted(concepts.items())},
        "diagnoses": sorted(diagnoses, key=lambda d: (d["concept"], d["code"])),
        "lines": [str(p) for p in problems],
    }


def _case_root_causes(by_code: dict) -> None:
    """Root causes first across a case's probes: a concept's fallback is dropped where another probe names its bug,
    and a light's missing shadow rays where another probe shows the direction to the lights reversed (a tracer
    that reverses it traces no shadow ray on the surfaces that face the light)."""
    from .tree_diagnoses import FALLBACK_CODES

    specific = {concept for concept, code in by_code if code not in FALLBACK_CODES.values() and concept != "tree"}
    for concept, code in list(by_code):
        if code == FALLBACK_CODES.get(concept) and concept in specific:
            del by_code[(concept, code)]
    if ("shadows", "light-direction") in by_code and ("shadows", "missing-shadow-rays") in by_code:
        if not by_code[("shadows", "missing-shadow-rays")]["evidence"].get("traced_anywhere", True):
            del by_code[("shadows", "missing-shadow-rays")]


def _merge_diagnosis(by_code: dict, case: str, diagnosis, probe) -> None:
    """One entry per (concept, code) in a case: the first probe's message, every probe that showed it in its evidence."""
    key = (diagnosis.concept, diagnosis.code)
    if key not in by_code:
        by_code[key] = {
            "case": case, "concept": diagnosis.concept, "code": diagnosis.code, "message": diagnosis.message,
            "evidence": dict(diagnosis.evidence, probe=list(probe), probes=[list(probe)]),
        }
    elif list(probe) not in by_code[key]["evidence"]["probes"]:
        by_code[key]["evidence"]["probes"].append(list(probe))


def _grade_image(submission, case: GoldenCase, rubric: Rubric, problems: list, drawn: dict) -> tuple[ImageGrade, dict]:
    golden = case.reference
    drawn["golden"] = golden.srgb
    decoded, image_problems = case_image(submission, case.name)
    problems.extend(image_problems)
    if decoded is None:
        reason = image_problems[-1].reason if image_problems else "no image"
        return no_image(reason), {}
    try:
        submitted = normalise(decoded.pixels, decoded.channel_names, linear=decoded.kind == "exr")
    except ValueError as exc:
        return no_image(f"{case.name}.{decoded.kind}: {exc}"), {}
    drawn["submitted"] = submitted.srgb
    comparison = compare(golden, submitted, pixel_threshold=rubric.pixel_threshold)
    drawn["delta"] = comparison.delta
    return judge_image(comparison, rubric), ({} if comparison.size_mismatch else comparison.metrics())
