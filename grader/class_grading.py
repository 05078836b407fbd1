"""Grading a class: every submission of a folder, in parallel with Dask, resumable.

Each student is one task. The task reads the submission, computes its
fingerprint (:func:`whitted.grader.grade.fingerprint`: the files handed in,
the goldens, the rubric, the grader's version) and, when the report already
holds a ``feedback.json`` with that fingerprint, hands it back without grading
again; otherwise it grades and writes the student's outputs (atomically:
the HTML page, ``results.json``, then ``feedback.json``, which carries the submission's similarity
signature too). At the end, from every student's result, the similar submissions are found
(:mod:`whitted.grader.similarity`) and written into each student's ``feedback.json`` and page, then
``grades.csv`` and the class page (``index.html``). So a batch killed mid-way and run again grades only the
students it had not finished, and each student appears once.

Workers write into the report folder themselves: with ``--scheduler`` the
workers must see the same file system (the submissions, the goldens, the report).
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

from .golden import Golden, load_golden
from .html_report import write_class_page, write_goldens, write_similar_note, write_student_page
from .outputs import FEEDBACK, read_feedback, report_folder_name, write_grades, write_json, write_student
from .rubric import Rubric, load_rubric_file, make_rubric
from .submission import read_submission, student_entries


@dataclass
class BatchResult:
    """What a batch did: every student's result (sorted by name), who was graded now and who reused."""

    golden: Golden
    results: list[dict] = field(default_factory=list)
    graded: list[str] = field(default_factory=list)
    reused: list[str] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    grades_csv: Path | None = None
    html: Path | None = None


def rubric_for(golden: Golden, rubric_file: str | Path | None) -> Rubric:
    """The manifest's ``[rubric]`` over the defaults, and a ``--rubric`` file's table over both."""
    tables = [golden.rubric]
    if rubric_file is not None:
        tables.append(load_rubric_file(rubric_file))
    return make_rubric(*tables, source=str(rubric_file or "the manifest's rubric"))


def grade_one(entry: str, golden_dir: str, rubric: Rubric, report: str) -> tuple[dict, bool]:
    """Grade one submission (or reuse its earlier result): ``(result, graded_now)``. Runs on a worker."""
    from .grade import fingerprint, grade_read_submission

    golden = load_golden(golden_dir)
    submission = read_submission(entry)
    from .similarity import signature

    earlier = read_feedback(Path(report), submission.student)
    if earlier is not None and earlier.get("fingerprint") == fingerprint(submission, golden, rubric) and "signature" in earlier:
        return earlier, False
    assets: dict = {}
    result = grade_read_submission(submission, golden, rubric, assets)
    result["signature"] = signature(submission, golden, assets)
    write_student_page(Path(report) / report_folder_name(result["student"]), result, assets)
    write_student(Path(report), result)  # feedback.json last: the student is done
    return result, True


def grade_batch(
    golden_dir: str | Path,
    submissions: str | Path,
    report: str | Path,
    *,
    rubric_file: str | Path | None = None,
    workers: int | None = None,
    scheduler: str | None = None,
    client=None,
    progress: bool = True,
) -> BatchResult:
    """Grade every submission in ``submissions`` into ``report``.

    ``workers`` Dask worker processes on a local cluster (127.0.0.1; default:
    the usable cores); 0 grades in this process without Dask. ``scheduler`` is
    the address of a running Dask scheduler to use instead, or ``client`` a
    ``dask.distributed.Client`` already connected to one (``whitted grade
    --scheduler`` connects through ``whitted.batch.scheduler``, which waits and
    checks the workers' versions); it is left open. A progress bar over
    students goes to stderr.
    """
    workers = usable_cores() if workers is None else workers
    from tqdm import tqdm

    golden = load_golden(golden_dir)
    rubric = rubric_for(golden, rubric_file)
    report = Path(report).resolve()
    report.mkdir(parents=True, exist_ok=True)
    entries = student_entries(submissions)
    write_goldens(report, golden)
    batch = BatchResult(golden)
    names: dict[str, str] = {}
    todo = []
    for entry in entries:
        student = entry.stem if entry.suffix.lower() == ".zip" and not entry.is_dir() else entry.name
        folder = report_folder_name(student)
        if folder in names:
            batch.errors.append(f"{entry.name}: refused: its report folder {folder} is also that of {names[folder]}")
            continue
        names[folder] = entry.name
        todo.append(str(entry.resolve() if not entry.is_symlink() else entry.absolute()))
    bar = tqdm(total=len(todo), desc="grading", unit="student", disable=not progress, file=sys.stderr)
    try:
        for outcome in _run(todo, str(golden.folder), rubric, str(report), workers, scheduler, client):
            entry, value = outcome
            bar.update(1)
            if isinstance(value, BaseException):
                batch.errors.append(f"{Path(entry).name}: internal error while grading: {type(value).__name__}: {value}")
                continue
            result, graded_now = value
            batch.results.append(result)
            (batch.graded if graded_now else batch.reused).append(result["student"])
    finally:
        bar.close()
    batch.results.sort(key=lambda r: r["student"])
    mark_similar(report, golden, batch.results)
    batch.grades_csv = write_grades(report, batch.results, list(golden.order) or [case.name for case in golden.cases])
    batch.html = write_class_page(report, batch.results)
    return batch


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity), at least 1: the default number of workers."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


def mark_similar(report: Path, golden: Golden, results: list[dict]) -> None:
    """Find the similar submissions of the class and put them into each student's ``feedback.json`` (``similar``)
    and page; a score never changes."""
    from .similarity import find_similar, golden_digests

    found = find_similar(results, golden_digests(golden))
    for result in results:
        similar = found.get(result["student"], [])
        folder = Path(report) / report_folder_name(result["student"])
        if result.get("similar") != similar or not (folder / FEEDBACK).is_file():
            result["similar"] = similar
            write_json(folder / FEEDBACK, result)
        write_similar_note(folder, result)


def _run(entries: list[str], golden_dir: str, rubric: Rubric, report: str, workers: int, scheduler: str | None, given=None):
    """``(entry, (result, graded_now) or the exception)`` for each entry, as each finishes."""
    if given is None and scheduler is None and workers == 0:
        for entry in entries:
            try:
                yield entry, grade_one(entry, golden_dir, rubric, report)
            except Exception as exc:  # noqa: BLE001 - one student's failure must not stop the class
                yield entry, exc
        return
    from dask.distributed import Client, LocalCluster, as_completed

    cluster = None
    if given is None and scheduler is None:
        # Everything on 127.0.0.1, the dashboard too (on a free port): nothing listens on other interfaces.
        from whitted.core.worker_processes import worker_environment

        with worker_environment():  # large arrays stay in the heap (see the module)
            cluster = LocalCluster(
                n_workers=workers, threads_per_worker=1, processes=True, host="127.0.0.1", dashboard_address="127.0.0.1:0",
            )
    client = given or Client(scheduler or cluster)
    try:
        futures = {client.submit(grade_one, e, golden_dir, rubric, report, key=f"grade-{i}", pure=False): e
                   for i, e in enumerate(entries)}
        for future in as_completed(futures):
            entry = futures[future]
            try:
                yield entry, future.result()
            except Exception as exc:  # noqa: BLE001 - as above
                yield entry, exc
    finally:
        if given is None:
            client.close()
        if cluster is not None:
            cluster.close()
