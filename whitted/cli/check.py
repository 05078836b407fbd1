"""``whitted check``: an assignment folder checked before any golden is rendered."""

from __future__ import annotations

import argparse
import sys

from .common import EXIT_BAD_INPUT, EXIT_OK


def add_parser(sub) -> None:
    p = sub.add_parser("check", help="check an assignment folder: assignment.toml, every scene, every probe")
    p.add_argument("assignment", help="assignment folder (holding assignment.toml)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from whitted.batch.assignment import AssignmentError, expand_variants, load_assignment
    from whitted.batch.check import case_coverage, case_scene

    try:
        assignment = expand_variants(load_assignment(args.assignment))
    except AssignmentError as exc:
        for problem in exc.problems:
            print(f"error: {problem}", file=sys.stderr)
        return EXIT_BAD_INPUT
    problems, warnings = [], []
    for case in assignment.cases:
        found, scene = case_scene(assignment, case)
        problems.extend(found)
        if found:
            print(f"{case.name}: {len(found)} problem(s)")
            continue
        report = case_coverage(scene, case)
        print(f"{case.name}: ok; {report.summary}")
        warnings.extend(f"{case.name}: {w}" for w in report.warnings)
    for warning in warnings:
        print(f"warning: {warning}", file=sys.stderr)
    for problem in problems:
        print(f"error: {problem}", file=sys.stderr)
    if problems:
        return EXIT_BAD_INPUT
    print(f"{args.assignment}: {len(assignment.cases)} cases, every scene compiles and passes USD's validators"
          + (f"; {len(warnings)} warning(s)" if warnings else ""))
    return EXIT_OK
