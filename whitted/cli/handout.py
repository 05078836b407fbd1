"""``whitted handout``: the folder a student receives for an assignment (scenes, JSON scenes, files to hand in, the kit)."""

from __future__ import annotations

import argparse
import sys

from .common import EXIT_BAD_INPUT, EXIT_OK, BadInput


def add_parser(sub) -> None:
    p = sub.add_parser(
        "handout",
        help="write an assignment's handout: its scenes, each case's scene as JSON, the files to hand in, the student kit",
        description="Write the folder a student receives: the assignment's USD files as given, each case's scene as plain "
        "JSON at the case's settings (with its textures as PFM, PPM and PNG), handin.json and README.md (the exact files "
        "to hand in), the JSON schemas, whitted's USD schemas and the kit. Nothing is rendered and no golden is read.",
    )
    p.add_argument("assignment", help="assignment folder (holding assignment.toml)")
    p.add_argument("-o", "--output", required=True, metavar="FOLDER", help="the handout folder to write (new, or a handout to replace)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from whitted.batch.assignment import AssignmentError
    from whitted.handout.folder import HandoutError, write_handout

    try:
        handout = write_handout(args.assignment, args.output)
    except AssignmentError as exc:
        for problem in exc.problems:
            print(f"error: {problem}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except HandoutError as exc:
        raise BadInput(str(exc)) from None
    for case in handout.cases:
        files = 1 + len(case["files"]["trees"])
        print(f"{case['name']}: {case['json']}, {files} files to hand in")
    print(f"wrote {handout.folder} ({len(handout.files)} files; {len(handout.cases)} cases; see {handout.folder / 'README.md'})")
    return EXIT_OK
