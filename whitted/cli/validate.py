"""``whitted validate-trace``: check ray-tree snapshot files (whitted's or a student's) against the format."""

from __future__ import annotations

import argparse
import sys

from .common import EXIT_BAD_INPUT, EXIT_OK


def add_parser(sub) -> None:
    p = sub.add_parser("validate-trace", help="check ray-tree snapshot files against the format (docs/trace-format.md)")
    p.add_argument("files", nargs="+", help="snapshot files (.json)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from whitted.core import trace_format

    bad = 0
    for name in args.files:
        try:
            data = trace_format.load(name)
        except trace_format.TraceFormatError as exc:
            print(f"error: {exc}", file=sys.stderr)
            bad += 1
            continue
        rays = sum(1 for probe in data["probes"] for _ in trace_format.iter_rays(probe))
        print(f"{name}: valid ray-tree snapshot, version {data['version']} ({len(data['probes'])} probes, {rays} rays)")
    return EXIT_BAD_INPUT if bad else EXIT_OK
