"""Grading throughput (make bench): a class of 300 students x the 12 cases of a3, graded with 1 and 2 workers.

The a3 goldens and the demo class (demo/make_submissions.py: 36
students, whitted's own and the independent tracer's, correct and buggy) are
made once into a temporary folder; the class of ``--students`` (300 by
default) repeats the demo class's folders under new names (hard links: no
copy on disk). Each measurement is a fresh interpreter (``--run-one WORKERS``)
grading the class into an empty report folder with ``whitted grade``'s own
batch (``grade_batch``: every metric, the trees, the HTML pages, the
similarity check), the two worker counts in alternating rounds. Then the
snapshot validators on the class's trees, side by side: jsonschema (pure
Python, which words the problems of an invalid file), jsonschema-rs (Rust,
which decides validity) and fastjsonschema (generated Python); and the profile
of grading the demo class in one process: the functions that cost the time.

    python benchmarks/bench_grading.py --output benchmarks/grading.md [--students 300] [--rounds 1]
"""

from __future__ import annotations

import argparse
import cProfile
import datetime
import io
import json
import os
import platform
import pstats
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
A3 = ROOT / "scenes" / "assignments" / "a3"
WORKERS = (1, 2)
GOAL_STUDENTS, GOAL_SECONDS = 300, 180
PROFILE_ENTRIES = 14


def grade(golden: Path, submissions: Path, workers: int) -> dict:
    """Grade the class into an empty folder: students, cases, seconds."""
    from whitted.grader.class_grading import grade_batch

    with tempfile.TemporaryDirectory(prefix="bench-grading-") as folder:
        started = time.perf_counter()
        batch = grade_batch(golden, submissions, Path(folder) / "report", workers=workers, progress=False)
        seconds = time.perf_counter() - started
    if batch.errors:
        raise SystemExit(f"grading failed: {batch.errors}")
    cases = len(json.loads((golden / "manifest.json").read_text())["cases"])
    return {"students": len(batch.graded), "cases": cases, "seconds": seconds}


def measure(golden: Path, submissions: Path, workers: int) -> dict:
    proc = subprocess.run([sys.executable, __file__, "--run-one", str(workers), str(golden), str(submissions)],
                          capture_output=True, text=True, cwd=ROOT)
    if proc.returncode:
        raise SystemExit(f"--run-one {workers} failed:\n{proc.stderr}")
    return json.loads(proc.stdout.strip().splitlines()[-1])


def make_class(demo: Path, folder: Path, students: int) -> Path:
    """``students`` submission folders repeating the demo class's, as hard links."""
    sources = sorted(p for p in demo.iterdir() if p.is_dir())
    for number in range(students):
        source = sources[number % len(sources)]
        target = folder / f"s{number:03d}-{source.name}"
        target.mkdir(parents=True)
        for file in source.iterdir():
            os.link(file, target / file.name)
    return folder


def validators(golden: Path, submissions: Path) -> list[tuple[str, float]]:
    """(validator, microseconds per snapshot) on every tree of the demo class, each validator on the same parsed files."""
    import fastjsonschema
    import jsonschema
    import jsonschema_rs

    from whitted.core import trace_format

    documents = [json.loads(p.read_text()) for p in sorted(submissions.rglob("*.tree.json"))]
    schema = trace_format.schema()
    slow = jsonschema.Draft202012Validator(schema)
    fast = jsonschema_rs.validator_for(schema)
    generated = fastjsonschema.compile(schema)
    out = []
    for name, check in (("jsonschema 4 (pure Python)", lambda d: slow.is_valid(d)),
                        ("fastjsonschema 2 (generated Python)", lambda d: generated(d)),
                        ("jsonschema-rs 0.66 (Rust)", lambda d: fast.is_valid(d))):
        started = time.perf_counter()
        for document in documents:
            check(document)
        out.append((name, (time.perf_counter() - started) / len(documents) * 1e6))
    return out


def profile(golden: Path, submissions: Path) -> str:
    """The top entries (by own time) of grading the demo class in this process, as a Markdown code block."""
    profiler = cProfile.Profile()
    profiler.runcall(grade, golden, submissions, 0)
    out = io.StringIO()
    pstats.Stats(profiler, stream=out).strip_dirs().sort_stats("tottime").print_stats(PROFILE_ENTRIES)
    lines = [line for line in out.getvalue().splitlines() if line.strip()]
    start = next(i for i, line in enumerate(lines) if line.lstrip().startswith("ncalls"))
    return "\n".join(["```", *lines[start - 1:], "```"])


def table(results: dict[int, list[dict]], checks: list, load_before: float, profile_text: str) -> str:
    best = {w: min(runs, key=lambda r: r["seconds"]) for w, runs in results.items()}
    one, two = best[1], best[2]
    per = {w: r["seconds"] / (r["students"] * r["cases"]) for w, r in best.items()}
    goal = {w: per[w] * GOAL_STUDENTS * one["cases"] for w in best}
    lines = [
        "# Grading throughput", "",
        f"`whitted grade` of a class of {one['students']} students x {one['cases']} cases of a3 (160x120; the demo class's "
        f"36 students repeated), every metric, the trees, the HTML pages and the similarity check, against the a3 goldens; "
        f"{datetime.date.today()}, Python {platform.python_version()}, {os.cpu_count()} cores, load average (1 min) "
        f"{load_before:.1f} before the run and {os.getloadavg()[0]:.1f} after it; the best of "
        f"{len(results[1])} round(s) of each, alternating.", "",
        "| | 1 worker | 2 workers | 2 / 1 |", "|---|---:|---:|---:|",
        f"| students per second | {one['students'] / one['seconds']:.2f} | {two['students'] / two['seconds']:.2f} | "
        f"{one['seconds'] / two['seconds']:.2f}x |",
        f"| whole class (s) | {one['seconds']:.1f} | {two['seconds']:.1f} | |",
        f"| per student and case (ms) | {per[1] * 1e3:.0f} | {per[2] * 1e3:.0f} | |",
        f"| {GOAL_STUDENTS} students x {one['cases']} cases (s) | {goal[1]:.0f} | {goal[2]:.0f} | |",
        "",
        f"Goal: {GOAL_STUDENTS} students x {one['cases']} cases with every metric in at most {GOAL_SECONDS} s on 2 cores "
        f"(2 workers: {'met' if goal[2] <= GOAL_SECONDS else 'not met'}). The whole class includes the cluster's start "
        "(with 1 or 2 workers), once.", "",
        "## The snapshot validators, on the demo class's trees", "",
        "| validator | per snapshot (µs) | against jsonschema |", "|---|---:|---:|",
        *[f"| {name} | {us:,.0f} | {checks[0][1] / us:.0f}x |" for name, us in checks], "",
        "The grader decides validity with jsonschema-rs and asks jsonschema only to word the problems of a file "
        "that is not valid (its messages name the path and the value; a test keeps the two agreeing). Golden-side "
        "work is done once per class and per worker: the golden folder is read and its images' Lab values computed "
        "once (`grader.golden.load_golden`), the golden scenes' surfaces once (`grader.tree_surfaces.surfaces_of`), "
        "and a golden tree's panel without marks is drawn once for the students whose trees match it.", "",
        f"## Where the time goes: grading the demo class in one process (workers=0), top {PROFILE_ENTRIES} by own time", "",
        profile_text,
    ]
    return "\n".join(lines) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", help="Markdown file to write (default: print)")
    parser.add_argument("--students", type=int, default=GOAL_STUDENTS, help=f"students in the class (default {GOAL_STUDENTS})")
    parser.add_argument("--rounds", type=int, default=1, help="rounds of 1 and 2 workers, alternating (default 1)")
    parser.add_argument("--run-one", nargs=3, metavar=("WORKERS", "GOLDEN", "SUBMISSIONS"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    sys.path.insert(0, str(ROOT))
    if args.run_one:
        workers, golden, submissions = args.run_one
        print(json.dumps(grade(Path(golden), Path(submissions), int(workers))))
        return 0
    sys.path.insert(0, str(ROOT / "demo"))
    from make_submissions import make_submissions
    from whitted.batch.golden import build_goldens

    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="bench-grading-") as folder:
        golden, demo = Path(folder) / "golden", Path(folder) / "demo"
        if build_goldens(A3, golden, workers=2, progress=False, say=lambda line: None).failed:
            raise SystemExit("the a3 goldens failed")
        make_submissions(A3, demo, workers=os.cpu_count() or 1)
        klass = make_class(demo, Path(folder) / "class", args.students)
        results: dict[int, list[dict]] = {w: [] for w in WORKERS}
        for _ in range(args.rounds):
            for workers in WORKERS:
                results[workers].append(measure(golden, klass, workers))
                print(f"{workers} worker(s): {results[workers][-1]['seconds']:.1f} s", file=sys.stderr)
        checks = validators(golden, demo)
        profile_text = profile(golden, demo)
    text = table(results, checks, load_before, profile_text)
    if args.output:
        Path(args.output).write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
