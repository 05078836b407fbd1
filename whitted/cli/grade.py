"""``whitted grade``: grade a class of submissions against the goldens (docs/grading.md), or one on Gradescope."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from whitted.core.golden_manifest import is_golden_folder

from .common import EXIT_INTERNAL, EXIT_OK, BadInput, cluster_options, cluster_settings, non_negative_int, refuse

AUTOGRADER = Path("/autograder")


def add_parser(sub) -> None:
    p = sub.add_parser("grade", help="grade student submissions against golden files (docs/grading.md)")
    p.add_argument("--golden", type=Path, metavar="GOLDEN", help="the golden folder (from whitted golden)")
    p.add_argument("--submissions", type=Path, metavar="DIR", help="one folder or .zip per student")
    p.add_argument("-o", "--output", type=Path, metavar="REPORT", help="report folder: grades.csv, <student>/feedback.json, results.json")
    p.add_argument("--rubric", type=Path, metavar="FILE", help="a TOML rubric overriding the golden manifest's")
    p.add_argument("--workers", type=non_negative_int, default=None,
                   help="Dask worker processes on 127.0.0.1 (default: the usable cores; 0 grades in this process)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="a running Dask scheduler to use instead (tcp://host:port, tls://host:port)")
    cluster_options(p)
    p.add_argument("--gradescope", action="store_true", help="grade ROOT/submission against ROOT/source into ROOT/results/results.json")
    p.add_argument("--autograder-root", type=Path, default=AUTOGRADER, metavar="ROOT", help=f"Gradescope's folder (default {AUTOGRADER})")
    p.add_argument("--quiet", action="store_true", help="no progress bar and no class table")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from whitted.grader.golden import GoldenError
    from whitted.grader.rubric import RubricError

    try:
        return _gradescope(args) if args.gradescope else _class(args)
    except (GoldenError, RubricError) as exc:
        raise BadInput(str(exc)) from None


def _class(args: argparse.Namespace) -> int:
    for option, value in (("--golden", args.golden), ("--submissions", args.submissions), ("-o", args.output)):
        if value is None:
            raise BadInput(f"whitted grade needs {option} (or --gradescope)")
    if args.scheduler and args.workers is not None:
        refuse("--workers", "--scheduler", "the scheduler's cluster decides the workers")
    cluster = cluster_settings(args)
    if not args.submissions.is_dir():
        raise BadInput(f"{args.submissions}: not a folder of submissions")
    batch = _grade_class(args, cluster)
    if not args.quiet:
        print(class_table(batch.results))
        for reason in batch.golden.skipped:
            print(f"note: {reason[1]}")
    for error in batch.errors:
        print(f"error: {error}")
    print(f"report: {batch.html} ({len(batch.graded)} graded, {len(batch.reused)} unchanged since the last run)")
    return EXIT_INTERNAL if any("internal error" in e for e in batch.errors) else EXIT_OK


def _grade_class(args: argparse.Namespace, cluster: dict):
    """``grade_batch`` on a local cluster, or on the cluster of ``--scheduler`` (waited for, its workers checked)."""
    from whitted.grader.class_grading import grade_batch

    options = dict(rubric_file=args.rubric, workers=args.workers, progress=not args.quiet)
    if not args.scheduler:
        return grade_batch(args.golden, args.submissions, args.output, **options)
    from whitted.batch.scheduler import ClusterError, dask_client
    from whitted.grader.golden import load_golden

    load_golden(args.golden)  # a bad golden folder is refused before the cluster is joined
    try:
        with dask_client(address=args.scheduler, **cluster) as client:
            return grade_batch(args.golden, args.submissions, args.output, client=client, **options)
    except ClusterError as exc:
        raise BadInput(str(exc)) from None


def class_table(results: list[dict]) -> str:
    """The class sorted by score (highest first): student, score, and the diagnosis codes."""
    from whitted.grader.report_format import score_text

    rows = sorted(results, key=lambda r: (-r["total"], r["student"]))
    width = max([len("student")] + [len(r["student"]) for r in rows])
    lines = [f"{'student':<{width}}  {'score':>13}  diagnoses"]
    for r in rows:
        codes = sorted({d["code"] for case in r["cases"] for d in case["diagnoses"]})
        others = [f["student"] for f in r.get("similar") or []]
        more = f" and {len(others) - 2} more" if len(others) > 2 else ""
        similar = f"  (similar to {', '.join(others[:2])}{more})" if others else ""
        lines.append(f"{r['student']:<{width}}  {score_text(r['total']):>6} / {score_text(r['max']):<4}  {', '.join(codes) or '-'}{similar}")
    return "\n".join(lines)


def _gradescope(args: argparse.Namespace) -> int:
    """One student on Gradescope: ROOT/submission against the goldens in ROOT/source (or ROOT/source/golden)."""
    from whitted.core.files import atomic_path
    from whitted.grader.class_grading import rubric_for
    from whitted.grader.golden import load_golden
    from whitted.grader.grade import grade_submission
    from whitted.grader.outputs import gradescope_results

    for option, value in (("--golden", args.golden), ("--submissions", args.submissions), ("-o", args.output), ("--scheduler", args.scheduler)):
        if value is not None:
            refuse("--gradescope", option, "Gradescope's folders are under --autograder-root")
    cluster_settings(args)  # refuses the cluster options, which need --scheduler
    root = args.autograder_root
    source = root / "source"
    golden_dir = source / "golden" if is_golden_folder(source / "golden") else source
    golden = load_golden(golden_dir)
    rubric = rubric_for(golden, args.rubric)
    result = grade_submission(root / "submission", golden, rubric, student="submission")
    path = root / "results" / "results.json"
    path.parent.mkdir(parents=True, exist_ok=True)
    with atomic_path(path) as tmp:
        tmp.write_text(json.dumps(gradescope_results(result), indent=2, sort_keys=True) + "\n", encoding="utf-8")
    print(f"score {result['total']:g} / {result['max']:g}: {path}")
    return EXIT_OK
