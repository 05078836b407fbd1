"""``whitted golden``: every case of an assignment rendered on Dask into a golden folder for the grader."""

from __future__ import annotations

import argparse
import sys

from .common import EXIT_BAD_INPUT, EXIT_OK, BadInput, cluster_options, cluster_settings, positive_int, writable_folder


def add_parser(sub) -> None:
    p = sub.add_parser("golden", help="render an assignment's cases (images and probe ray trees) into a golden folder")
    p.add_argument("assignment", help="assignment folder (holding assignment.toml)")
    p.add_argument("-o", "--output", required=True, metavar="GOLDEN", help="golden folder to write (resumes what is there)")
    p.add_argument("--workers", type=positive_int, help="worker processes of the local Dask cluster (default: the usable cores)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="use the existing Dask cluster of this scheduler (tcp://HOST:PORT, tls://HOST:PORT)")
    cluster_options(p)
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.add_argument("--strict", action="store_true", help="warnings are errors: nothing is rendered while the check finds one")
    p.add_argument("--inside-assignment", action="store_true",
                   help="allow a golden folder inside the assignment folder (which students receive; refused otherwise)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from whitted.batch.assignment import AssignmentError
    from whitted.batch.check import check_assignment
    from whitted.batch.golden import build_goldens, summary_table
    from whitted.batch.scheduler import ClusterError

    if args.scheduler and args.workers:
        from .common import refuse

        refuse("--workers", "--scheduler", "the workers are those of the scheduler's cluster")
    cluster = cluster_settings(args)
    writable_folder(Path(args.output), create=False)  # made only once the check passes
    # Every case is checked before anything is rendered: its warnings are shown, its problems stop the run.
    checked = check_assignment(args.assignment, coverage=False)
    for warning in checked.all_warnings():
        print(f"warning: {warning}", file=sys.stderr)
    try:
        report = build_goldens(args.assignment, args.output, workers=args.workers, scheduler=args.scheduler,
                               progress=not args.quiet, strict=args.strict, inside_assignment=args.inside_assignment,
                               checked=checked, **cluster)
    except AssignmentError as exc:
        for problem in exc.problems:
            print(f"error: {problem}", file=sys.stderr)
        if args.strict and checked.all_warnings():
            print(f"error: --strict: the {len(checked.all_warnings())} warning(s) above are errors; nothing was rendered", file=sys.stderr)
        return EXIT_BAD_INPUT
    except ClusterError as exc:
        raise BadInput(str(exc)) from None
    for name in report.removed:
        print(f"removed {name} (no longer a case's output)")
    print(summary_table(report))
    if not args.quiet:
        _print_coverage(Path(args.output))
    for outcome in report.failed:
        print(f"error: case {outcome.name} failed: {outcome.error}", file=sys.stderr)
    if report.failed:
        print(f"error: {len(report.failed)} case(s) failed: {', '.join(o.name for o in report.failed)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    return EXIT_OK


def _print_coverage(folder) -> None:
    """What each case's probes judge, from the golden trees just written (robustness is ``whitted check``'s)."""
    from whitted.grader.coverage import coverage_warnings, describe, probe_coverage
    from whitted.grader.golden import GoldenError, load_golden

    try:
        golden = load_golden(folder)
    except GoldenError:
        return  # the failures are reported below
    for case in golden.cases:
        documents = [case.trees[p] for p in case.probes]
        coverage = [c for document in documents for c in probe_coverage(document, case.features)]
        depth = documents[0].get("scene", {}).get("max_depth") if documents else None
        summary = describe(coverage, depth) if documents else "no probes: the case is graded on its image alone"
        print(f"{case.name}: {summary}")
        merged = dict(documents[0], probes=[p for d in documents for p in d["probes"]]) if documents else None
        for warning in coverage_warnings(merged, coverage, case.features) if merged else ():
            print(f"warning: {case.name}: {warning}", file=sys.stderr)
