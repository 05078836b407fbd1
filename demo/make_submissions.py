"""The demo class of Assignment 3: one submission folder per student, written by whitted's own tracer.

``make demo`` runs it after the goldens and grades the class; the tests import
:func:`make_submissions` for a few students and cases. Usage::

    python demo/make_submissions.py [ASSIGNMENT] [-o OUT] [--students NAME ...] [--cases NAME ...]

ASSIGNMENT defaults to ``scenes/assignments/a3`` and OUT to
``out/a3-submissions``. Each student writes, per case of the assignment (its
settings and probes), ``<case>.png`` and ``<case>.px<X>_<Y>.tree.json`` per
probe, as docs/submitting.md asks of a student's tracer:

* ``correct``: whitted at the golden settings; ``float32`` and ``spp4``:
  renders that differ in ways that are not errors (full credit, no diagnosis);
* one student per deliberately wrong tracer of ``demo/wrong_tracers.py``
  (the same patches the grader's tests use), expected to lose credit under
  :data:`EXPECTED`'s concept with its diagnosis code;
* ``independent-<variant>``: the independent tracer of
  ``demo/independent_student/``, written from the student documents only,
  handing in each of its variants: its correct ones (other conventions: epsilon
  offsets, minimal or rounded trees, float32, its own 4-spp jitter) and its bugs.

The generated files are not kept in the repository (they are megabytes):
the repository holds this generator.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import multiprocessing
import os
import shutil
import sys
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# wrong_tracers, the independent student and this module by their names, also in the processes that render
# students (spawned: see make_submissions)
sys.path[:0] = [str(Path(__file__).resolve().parent)]

import wrong_tracers  # noqa: E402
from independent_student.handin import CORRECT_VARIANTS, hand_in  # noqa: E402

DEFAULT_ASSIGNMENT = ROOT / "scenes" / "assignments" / "a3"
DEFAULT_OUTPUT = Path("out") / "a3-submissions"


@dataclass(frozen=True)
class Student:
    """A student of the demo class: render settings changed from the case's (assignment.toml names) and one bug.

    ``bug`` is ``(dotted name of whitted's function, the wrong function)`` or
    ``None``; ``expected`` the ``(concept, code)`` the grader must report
    (``None``: full credit and no diagnosis).
    """

    name: str
    settings: dict = field(default_factory=dict)
    bug: tuple | None = None
    expected: tuple[str, str] | None = None
    independent: str | None = None  # a variant of demo/independent_student instead of whitted's own tracer
    also: tuple[str, ...] = ()  # other codes that name the same bug (where only the image can show it)


# A student per wrong tracer, named for the mistake (the tree bugs in wrong_tracers.BUGS order).
BUG_STUDENT_NAMES = (
    "shadow-self-hits", "reflection-self-hits", "refraction-exit", "no-tir", "reflection-unweighted",
    "depth-too-deep", "depth-too-shallow", "first-light-only", "light-reversed",
)
IMAGE_BUG_STUDENT_NAMES = ("srgb-twice", "srgb-missing")

STUDENTS: tuple[Student, ...] = (
    Student("correct"),
    Student("float32", {"precision": "float32"}),
    Student("spp4", {"spp": 4}),
    *(
        Student(name, bug=(target, wrong), expected=(concept, code), also=("surface-acne",) if code == "self-intersection" else ())
        for name, (_, target, wrong, concept, code) in zip(BUG_STUDENT_NAMES, wrong_tracers.BUGS, strict=True)
    ),
    *(
        Student(name, bug=(target, wrong), expected=(concept, code))
        for name, (target, wrong, concept, code) in zip(IMAGE_BUG_STUDENT_NAMES, wrong_tracers.IMAGE_BUGS, strict=True)
    ),
    Student("no-shadows", bug=("whitted.tracer.shading.transmittance", wrong_tracers.no_shadows), expected=("shadows", "shadow-mismatch")),
)
# The independent tracer's bugs: the concept and code each must be named by.
INDEPENDENT_BUGS = {
    "inverted-ratio": ("refraction", "inverted-ratio"),
    "acne": ("shadows", "self-intersection", ("surface-acne",)),
    "depth-short": ("depth", "depth-off-by-one"),
    "depth-deep": ("depth", "depth-off-by-one"),
    "csg-operand-prim": ("csg", "csg-operand-named"),
    "no-texture": ("textures", "texture-color", ("texture-missing",)),
    "no-area-filter": ("textures", "texture-color", ("texture-missing",)),
    "unweighted-reflection": ("reflection", "reflection-unweighted"),
    "no-shadows": ("shadows", "shadow-mismatch"),
    "light-reversed": ("shadows", "light-direction"),
    "srgb-twice": ("encoding", "encoding"),
    "no-tir": ("refraction", "no-total-internal-reflection"),
    "first-light-only": ("shadows", "missing-shadow-rays"),
}
STUDENTS += (
    *(Student(f"independent-{variant}", independent=variant) for variant in CORRECT_VARIANTS),
    *(Student(f"independent-{variant}", independent=variant, expected=bug[:2], also=bug[2] if len(bug) > 2 else ())
      for variant, bug in INDEPENDENT_BUGS.items()),
)
BY_NAME = {student.name: student for student in STUDENTS}
EXPECTED = {student.name: student.expected for student in STUDENTS}
"""Student name -> ``(concept, code)`` the grader must report, or ``None`` for full credit and no diagnosis."""


def make_submissions(
    assignment: str | Path = DEFAULT_ASSIGNMENT,
    output: str | Path = DEFAULT_OUTPUT,
    students: list[str] | None = None,
    cases: list[str] | None = None,
    workers: int = 1,
) -> list[Path]:
    """Write one folder per student (all of :data:`STUDENTS` unless ``students`` names some) into ``output``.

    Every case of ``assignment`` (after ``expand``), or those ``cases``
    names, is rendered and traced by the tasks of a golden batch
    (``whitted.batch.worker``) at the case's settings, changed by the
    student's, with the student's bug applied; ``workers`` processes render
    students side by side (each applies its own student's bug). A student's
    folder is replaced whole. Returns the folders written, in order. Raises
    ``ValueError`` for an unknown student or case name.
    """
    from whitted.batch.assignment import expand_variants, load_assignment

    chosen = [_student(name) for name in students] if students is not None else list(STUDENTS)
    read = expand_variants(load_assignment(assignment))
    known = {case.name: case for case in read.cases}
    unknown = sorted(set(cases or ()) - set(known))
    if unknown:
        raise ValueError(f"no case {', '.join(map(repr, unknown))} in {assignment} (its cases: {', '.join(known)})")
    selected = [known[name] for name in cases] if cases is not None else list(read.cases)
    # By name: a process finds its student (and the bug's function) in its own STUDENTS.
    jobs = [(read, selected, student.name, Path(output) / student.name) for student in chosen]
    if workers <= 1 or len(jobs) == 1:
        return [_write_student(*job) for job in jobs]
    # Spawned, not forked: a fork of a process that runs threads (Dask, BLAS) may inherit a held lock and hang.
    with ProcessPoolExecutor(max_workers=workers, mp_context=multiprocessing.get_context("spawn")) as pool:
        return list(pool.map(_write_student, *zip(*jobs)))


def _write_student(assignment, cases, name: str, folder: Path) -> Path:
    """Student ``name``'s folder: every case's PNG and probe snapshots, rendered with the student's bug applied."""
    student = BY_NAME[name]
    if folder.exists():
        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    if student.independent is not None:
        hand_in(assignment.folder, folder, student.independent, [case.name for case in cases])
        return folder
    with wrong_tracers.applied(*student.bug) if student.bug else contextlib.nullcontext():
        for case in cases:
            for name, data in _case_files(assignment, case, student).items():
                (folder / name).write_bytes(data)
    return folder


def check_report(report: str | Path, students: list[str] | None = None) -> list[str]:
    """What a grade report of the demo class shows that the class does not expect: one line each, none when all is right.

    ``report`` is the folder of ``whitted grade -o``; ``students`` the names
    graded (default: every one of :data:`STUDENTS`). A student expected to be
    right must get every point of every case and no diagnosis; a buggy one
    must, in at least one case, lose credit under its concept with its code
    (or lose points with its code under another concept, or with a code that
    names the same bug from the image), and every case it loses points in
    must name its bug.
    """
    problems = []
    for student in [_student(name) for name in students] if students is not None else STUDENTS:
        path = Path(report) / student.name / "feedback.json"
        if not path.is_file():
            problems.append(f"{student.name}: no {path}")
            continue
        cases = json.loads(path.read_text())["cases"]
        if student.expected is None:
            for case in cases:
                codes = sorted({d["code"] for d in case["diagnoses"]})
                if case["score"] != case["points"] or codes:
                    lost = sorted(k for k, v in case["concepts"].items() if v < 1)
                    problems.append(
                        f"{student.name}: expected full credit and no diagnosis, {case['case']} got {case['score']:g} / "
                        f"{case['points']:g} (concepts short: {', '.join(lost) or 'none'}; diagnoses: {', '.join(codes) or 'none'})"
                    )
            continue
        concept, code = student.expected
        accepted = {code, *student.also}
        if not any(
            case["concepts"].get(concept, 1) < 1 and (concept, code) in {(d["concept"], d["code"]) for d in case["diagnoses"]}
            or case["score"] < case["points"] and accepted & {d["code"] for d in case["diagnoses"]}
            for case in cases
        ):
            problems.append(f"{student.name}: no case loses {concept} credit with the diagnosis {code}")
        for case in cases:
            codes = {d["code"] for d in case["diagnoses"]}
            if case["score"] < case["points"] and not codes & accepted:
                problems.append(
                    f"{student.name}: {case['case']} loses {case['points'] - case['score']:.3g} points without naming the bug "
                    f"({code}; diagnoses: {', '.join(sorted(codes)) or 'none'})"
                )
    return problems


def _student(name: str) -> Student:
    if name not in BY_NAME:
        raise ValueError(f"no demo student {name!r} (the students: {', '.join(BY_NAME)})")
    return BY_NAME[name]


def _case_files(assignment, case, student: Student) -> dict[str, bytes]:
    """The PNG and the probe snapshots of one case as ``student`` renders it: file name -> bytes."""
    from whitted.batch.worker import finish_case, prepare_case, render_tile

    job = {
        "name": case.name, "scene_path": str(assignment.scene_path(case).resolve()), "scene": case.scene,
        "variants": case.variants, "settings": {**case.settings, **student.settings}, "probes": [list(p) for p in case.probes],
    }
    prepared = prepare_case(job)
    files = finish_case(job, prepared, render_tile(prepared, 0, 1))["files"]
    return {name: data for name, data in files.items() if not name.endswith(".exr")}  # a student hands in the PNG


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("assignment", nargs="?", type=Path, default=DEFAULT_ASSIGNMENT, help="the assignment folder (default: a3)")
    parser.add_argument("-o", "--output", type=Path, default=DEFAULT_OUTPUT, help=f"where the student folders go (default {DEFAULT_OUTPUT})")
    parser.add_argument("--students", nargs="+", metavar="NAME", help=f"only these students (of {', '.join(BY_NAME)})")
    parser.add_argument("--cases", nargs="+", metavar="NAME", help="only these cases of the assignment")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="processes rendering students (default: the cores)")
    parser.add_argument("--check", type=Path, metavar="REPORT", help="instead: check the grade report of the class against what each student expects")
    args = parser.parse_args(argv)
    try:
        if args.check is not None:
            problems = check_report(args.check, args.students)
            for line in problems:
                print(f"unexpected grade: {line}")
            print(f"demo class: {'every student graded as expected' if not problems else f'{len(problems)} unexpected grades'} ({args.check})")
            return 1 if problems else 0
        folders = make_submissions(args.assignment, args.output, args.students, args.cases, args.workers)
    except ValueError as exc:
        print(f"make_submissions: {exc}", file=sys.stderr)
        return 2
    print(f"{len(folders)} submissions written to {args.output}")
    return 0

if __name__ == "__main__":
    sys.exit(main())
