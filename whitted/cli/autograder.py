"""``whitted autograder``: Gradescope's autograder zip (setup.sh, run_autograder, whitted's wheel, the goldens)."""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import EXIT_OK, BadInput


def add_parser(sub) -> None:
    p = sub.add_parser("autograder", help="write Gradescope's autograder zip for a golden folder (docs/grading.md)")
    p.add_argument("golden", type=Path, metavar="GOLDEN", help="the golden folder (from whitted golden, every case ok)")
    p.add_argument("-o", "--output", type=Path, required=True, metavar="ZIP", help="the zip to write (autograder.zip)")
    p.add_argument("--rubric", type=Path, metavar="FILE", help="a TOML rubric, shipped in the zip and used for every submission")
    p.add_argument("--whitted-source", type=Path, metavar="PATH",
                   help="the whitted to ship: its source folder or a wheel (default: this whitted)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from whitted.batch.autograder import AutograderError, build_autograder

    try:
        bundle = build_autograder(args.golden, args.output, rubric=args.rubric, whitted_source=args.whitted_source)
    except AutograderError as exc:
        raise BadInput(str(exc)) from None
    for note in bundle.notes:
        print(f"note: {note}")
    size = bundle.size / 1024**2
    print(f"whitted {bundle.whitted_version} ({bundle.wheel}, {bundle.wheel_origin})")
    print(f"{len(bundle.cases)} cases, {bundle.points:g} points; golden manifest sha256 {bundle.manifest_sha256[:16]}")
    print(f"wrote {bundle.path} ({size:.2f} MiB): upload it as the assignment's autograder on Gradescope "
          "(zip file upload, Ubuntu 22.04 or newer base image)")
    return EXIT_OK
