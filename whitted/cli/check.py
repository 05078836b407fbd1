"""``whitted check``: an assignment folder checked before any golden is rendered, every problem at once."""

from __future__ import annotations

import argparse
import sys

from .common import EXIT_BAD_INPUT, EXIT_OK


def add_parser(sub) -> None:
    p = sub.add_parser(
        "check",
        help="check an assignment folder: assignment.toml, every scene and its warnings, every probe and what it judges",
        description="Check an assignment before its goldens are built: every key of assignment.toml (and its rubric), "
        "every case's scene (compile errors and warnings, USD's validators, files outside the folder, variants that "
        "change nothing) and probes (inside the image, what each judges, whether it is robust to sampling). Every "
        "problem of every case is reported in one run. Exit 0 when there is no problem, 2 otherwise.",
    )
    p.add_argument("assignment", help="assignment folder (holding assignment.toml), or its assignment.toml")
    p.add_argument("--strict", action="store_true", help="warnings are errors (an attribute that nothing read, a fragile probe, ...)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from whitted.batch.check import check_assignment

    checked = check_assignment(args.assignment)
    report_check(checked)
    problems = checked.all_problems(args.strict)
    warnings = checked.all_warnings()
    if problems:
        for problem in checked.all_problems():
            print(f"error: {problem}", file=sys.stderr)
        if args.strict and warnings:
            print(f"error: --strict: the {len(warnings)} warning(s) above are errors", file=sys.stderr)
        return EXIT_BAD_INPUT
    cases = len(checked.cases)
    print(f"{checked.folder}: {cases} cases, every scene compiles and passes USD's validators"
          + (f"; {len(warnings)} warning(s)" if warnings else ""))
    return EXIT_OK


def report_check(checked) -> None:
    """Print each case's line (ok and what its probes judge, or its problems' count) and every warning."""
    for case in checked.cases:
        if case.problems:
            print(f"{case.case.name}: {len(case.problems)} problem(s)")
        elif case.coverage is not None:
            print(f"{case.case.name}: ok; {case.coverage.summary}")
        else:
            print(f"{case.case.name}: ok")
    sys.stdout.flush()
    for warning in checked.all_warnings():
        print(f"warning: {warning}", file=sys.stderr)
