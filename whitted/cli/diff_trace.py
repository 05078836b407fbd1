"""``whitted diff-trace MINE THEIRS``: where two ray-tree snapshots differ, ray by ray, in the grader's own terms.

THEIRS is read as the golden tree and MINE as the student's, and both go
through the grader's tree diff and checks (:func:`whitted.grader.trees.grade_trees`):
for each concept the checks that pass out of those judged, every failed
check with its path (``p0/s0/reflected``, ``p0/s0/shadow=/World/Lamp``), its
reason and the values behind it, then the diagnoses. So a student compares
a tree with a worked example (``whitted trace``'s), and a teaching assistant
shows which rays cost a grade. Exit 0 when the trees agree in every check,
1 when they differ, 2 for a file that is not a valid snapshot.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

from .common import EXIT_BAD_INPUT, EXIT_OK, printable

EXIT_DIFFER = 1
SIDES = {"golden": "theirs", "student": "mine"}


def add_parser(sub) -> None:
    p = sub.add_parser(
        "diff-trace",
        help="compare two ray-tree snapshots ray by ray, as the grader does (MINE against THEIRS)",
        description="Compare snapshot MINE with snapshot THEIRS, THEIRS taken as the golden tree: the grader's checks per "
        "concept, each failed one with its ray's path, reason and values, and the grader's diagnoses. "
        "Exit 0 same, 1 differ, 2 bad input.",
    )
    p.add_argument("mine", help="your snapshot (.json)")
    p.add_argument("theirs", help="the snapshot to compare with, e.g. whitted trace's (.json)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(run=run)


def _value(value) -> str:
    """A value from the diff in a few characters: numbers to 6 significant digits, short lists whole."""
    if isinstance(value, bool) or value is None:
        return json.dumps(value)
    if isinstance(value, (int, float)):
        return f"{float(value):.6g}" if math.isfinite(float(value)) else str(value)
    if isinstance(value, (list, tuple)):
        items = [_value(v) for v in value[:6]]
        return "[" + ", ".join(items) + (", ..." if len(value) > 6 else "") + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k}: {_value(v)}" for k, v in value.items()) + "}"
    return str(value)


def _problem_lines(problems: dict) -> list[str]:
    """``field: theirs X, mine Y`` for each problem of a ray or shadow ray."""
    lines = []
    for name, detail in problems.items():
        if isinstance(detail, dict):
            parts = [f"{SIDES.get(k, k.replace('_', ' '))} {_value(v)}" for k, v in detail.items()]
            lines.append(f"{name}: {', '.join(parts)}")
        else:
            lines.append(f"{name}: {_value(detail)}")
    return lines


def _jsonable(value):
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_jsonable(v) for v in value]
    if isinstance(value, (bool, str)) or value is None:
        return value
    if isinstance(value, int):
        return value
    try:
        number = float(value)
    except (TypeError, ValueError):
        return str(value)
    return number if math.isfinite(number) else str(number)


def compare(mine: dict, theirs: dict) -> dict:
    """The grader's verdict on ``mine`` against ``theirs`` (validated snapshot documents), as JSON-ready data."""
    from whitted.grader.trees import grade_trees

    grade = grade_trees(theirs, mine)
    problems = {m.path: m.problems for m in grade.diff.rays if m.problems}
    problems.update({s.path: s.problems for s in grade.diff.shadows if s.problems})
    failed = [
        {"concept": c.concept, "path": c.path, "what": c.what, "reason": c.reason, "problems": _jsonable(problems.get(c.path, {}))}
        for c in grade.failed_checks
    ]
    return {
        "same": not failed and not grade.diagnoses,
        "checks": {concept: list(counts) for concept, counts in grade.checks.items()},
        "unjudged": list(grade.unjudged),
        "failed": failed,
        "diagnoses": [_jsonable(d.to_json()) for d in grade.diagnoses],
        "extra_rays": list(grade.extra_rays),
        "matched_rays": grade.matched_rays,
        "golden_rays": grade.golden_rays,
    }


def describe(result: dict, mine: str, theirs: str) -> list[str]:
    """The lines ``whitted diff-trace`` prints for :func:`compare`'s result."""
    lines = [f"{mine} against {theirs}: {result['matched_rays']} of {result['golden_rays']} of their rays matched"]
    for concept, (passed, judged) in result["checks"].items():
        lines.append(f"  {concept:<11} {passed}/{judged} checks pass")
        for check in (c for c in result["failed"] if c["concept"] == concept):
            lines.append(f"    {check['path']} ({check['what']}): {check['reason']}")
            lines += [f"      {line}" for line in _problem_lines(check["problems"])]
    if result["unjudged"]:
        lines.append(f"  not judged (their trees never reach it): {', '.join(result['unjudged'])}")
    if result["extra_rays"]:
        lines.append(f"  rays only mine has: {', '.join(result['extra_rays'])}")
    if result["diagnoses"]:
        lines.append("diagnoses:")
        lines += [f"  {d['code']} ({d['concept']}): {d['message']}" for d in result["diagnoses"]]
    differ = [concept for concept, (passed, judged) in result["checks"].items() if passed < judged]
    lines.append("same: every check passes" if result["same"] else f"differ: {', '.join(differ) or 'see the diagnoses'}")
    return lines


def run(args: argparse.Namespace) -> int:
    from whitted.core import trace_format

    documents = []
    for name in (args.mine, args.theirs):
        try:
            documents.append(trace_format.load(name))
        except trace_format.TraceFormatError as exc:
            print(f"error: {printable(exc)}", file=sys.stderr)
            return EXIT_BAD_INPUT
    result = compare(*documents)
    if args.json:
        print(json.dumps(result, indent=2))
    else:
        for line in describe(result, args.mine, args.theirs):
            print(printable(line))
    return EXIT_OK if result["same"] else EXIT_DIFFER
