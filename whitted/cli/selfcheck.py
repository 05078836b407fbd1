"""``whitted selfcheck``: a submission checked against a handout, with the grader's reading and messages, without goldens."""

from __future__ import annotations

import argparse

from .common import EXIT_BAD_INPUT, EXIT_OK, BadInput

EXIT_PROBLEMS = 1


def add_parser(sub) -> None:
    p = sub.add_parser(
        "selfcheck",
        help="check a submission against a handout: file names, image sizes and formats, snapshots, probe coverage",
        description="Read SUBMISSION (a folder or a .zip) as the grader reads it and check it against the handout's "
        "handin.json: every case's image (present, decodable, of the case's size), every probe's tree (present, a valid "
        "snapshot, holding that pixel's probe) and the files the grader would ignore. Exit 0 when every file is there "
        "and readable, 1 when the grader would refuse or miss something, 2 for a bad handout or no submission at that path.",
    )
    p.add_argument("handout", help="the handout folder (holding handin.json)")
    p.add_argument("submission", help="your submission: a folder or a .zip file")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from whitted.handout.folder import HandoutError
    from whitted.handout.selfcheck import report, selfcheck

    from .common import printable

    from pathlib import Path

    if not Path(args.submission).exists() and not Path(args.submission).is_symlink():
        raise BadInput(f"{args.submission}: no such folder or .zip file")
    try:
        result = selfcheck(args.handout, args.submission)
    except HandoutError as exc:
        raise BadInput(str(exc)) from None
    for line in report(result):
        print(printable(line))
    return EXIT_OK if result.ok else EXIT_PROBLEMS


__all__ = ["EXIT_BAD_INPUT", "EXIT_PROBLEMS"]
