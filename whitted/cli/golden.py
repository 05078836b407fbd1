"""``whitted golden``: every case of an assignment rendered on Dask into a golden folder for the grader."""

from __future__ import annotations

import argparse
import sys

from .common import EXIT_BAD_INPUT, EXIT_OK, positive_int, writable_folder


def add_parser(sub) -> None:
    p = sub.add_parser("golden", help="render an assignment's cases (images and probe ray trees) into a golden folder")
    p.add_argument("assignment", help="assignment folder (holding assignment.toml)")
    p.add_argument("-o", "--output", required=True, metavar="GOLDEN", help="golden folder to write (resumes what is there)")
    p.add_argument("--workers", type=positive_int, help="worker processes of the local Dask cluster (default: the usable cores)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="use the existing Dask cluster of this scheduler (tcp://HOST:PORT)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    from whitted.batch.assignment import AssignmentError
    from whitted.batch.golden import build_goldens, summary_table

    if args.scheduler and args.workers:
        from .common import refuse

        refuse("--workers", "--scheduler", "the workers are those of the scheduler's cluster")
    writable_folder(Path(args.output))
    try:
        report = build_goldens(args.assignment, args.output, workers=args.workers, scheduler=args.scheduler,
                               progress=not args.quiet)
    except AssignmentError as exc:
        for problem in exc.problems:
            print(f"error: {problem}", file=sys.stderr)
        return EXIT_BAD_INPUT
    for name in report.removed:
        print(f"removed {name} (no longer a case's output)")
    print(summary_table(report))
    for outcome in report.failed:
        print(f"error: case {outcome.name} failed: {outcome.error}", file=sys.stderr)
    if report.failed:
        print(f"error: {len(report.failed)} case(s) failed: {', '.join(o.name for o in report.failed)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    return EXIT_OK
