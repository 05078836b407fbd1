"""Grading throughput (make bench): the demo class of Assignment 3 graded with 1 and 2 Dask workers, side by side.

The a3 goldens and the demo class (tests/data/make_submissions.py: 15
students, every case of a3) are made once into a temporary folder. Each
measurement is a fresh interpreter (``--run-one WORKERS``) grading the class
into an empty report folder with ``whitted grade``'s own batch
(``grade_batch``, every metric, the HTML report included). The table gives
students per second and the projection to 300 students x 10 cases (the time
per student-case times 3000), then the profile of grading the class in one
process (workers=0): the functions that cost the time.

    python benchmarks/bench_grading.py --output benchmarks/grading.md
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
PROJECTED_STUDENTS, PROJECTED_CASES = 300, 10
PROFILE_ENTRIES = 12


def grade(golden: Path, submissions: Path, workers: int) -> dict:
    """Grade the class into an empty folder: students, cases, seconds."""
    from whitted.grader.batch import grade_batch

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


def profile(golden: Path, submissions: Path) -> str:
    """The top entries (by own time) of grading the class in this process, as a Markdown code block."""
    profiler = cProfile.Profile()
    profiler.runcall(grade, golden, submissions, 0)
    out = io.StringIO()
    pstats.Stats(profiler, stream=out).strip_dirs().sort_stats("tottime").print_stats(PROFILE_ENTRIES)
    lines = [line for line in out.getvalue().splitlines() if line.strip()]
    start = next(i for i, line in enumerate(lines) if line.lstrip().startswith("ncalls"))
    return "\n".join(["```", *lines[start - 1:], "```"])


def table(results: dict[int, dict], load_before: float, profile_text: str) -> str:
    one, two = results[1], results[2]
    per_student_case = {w: r["seconds"] / (r["students"] * r["cases"]) for w, r in results.items()}
    projected = {w: s * PROJECTED_STUDENTS * PROJECTED_CASES / 60 for w, s in per_student_case.items()}
    lines = [
        "# Grading throughput", "",
        f"`whitted grade` of the demo class ({one['students']} students x {one['cases']} cases of a3, 160x120, every metric "
        f"and the HTML report) against the a3 goldens; {datetime.date.today()}, Python {platform.python_version()}, "
        f"{os.cpu_count()} cores, load average (1 min) {load_before:.1f} before the run and {os.getloadavg()[0]:.1f} after it.", "",
        "| | 1 worker | 2 workers | 2 / 1 |", "|---|---:|---:|---:|",
        f"| students per second | {one['students'] / one['seconds']:.2f} | {two['students'] / two['seconds']:.2f} | "
        f"{one['seconds'] / two['seconds']:.2f}x |",
        f"| whole class (s) | {one['seconds']:.1f} | {two['seconds']:.1f} | |",
        f"| per student and case (ms) | {per_student_case[1] * 1e3:.0f} | {per_student_case[2] * 1e3:.0f} | |",
        f"| projected: {PROJECTED_STUDENTS} students x {PROJECTED_CASES} cases (min) | {projected[1]:.1f} | {projected[2]:.1f} | |",
        "",
        f"Goal: {PROJECTED_STUDENTS} students x {PROJECTED_CASES} cases in under 10 minutes. The whole class includes the "
        "cluster's start (with 1 or 2 workers), which a class of 300 pays once.", "",
        f"## Where the time goes: grading the class in one process (workers=0), top {PROFILE_ENTRIES} by own time", "",
        profile_text,
    ]
    return "\n".join(lines) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", help="Markdown file to write (default: print)")
    parser.add_argument("--run-one", nargs=3, metavar=("WORKERS", "GOLDEN", "SUBMISSIONS"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    sys.path.insert(0, str(ROOT))
    if args.run_one:
        workers, golden, submissions = args.run_one
        print(json.dumps(grade(Path(golden), Path(submissions), int(workers))))
        return 0
    sys.path.insert(0, str(ROOT / "tests" / "data"))
    from make_submissions import make_submissions
    from whitted.batch.golden import build_goldens

    load_before = os.getloadavg()[0]
    with tempfile.TemporaryDirectory(prefix="bench-grading-") as folder:
        golden, submissions = Path(folder) / "golden", Path(folder) / "submissions"
        if build_goldens(A3, golden, workers=2, progress=False, say=lambda line: None).failed:
            raise SystemExit("the a3 goldens failed")
        make_submissions(A3, submissions, workers=os.cpu_count() or 1)
        results = {}
        for workers in WORKERS:
            results[workers] = measure(golden, submissions, workers)
            print(f"{workers} worker(s): {results[workers]['seconds']:.1f} s", file=sys.stderr)
        profile_text = profile(golden, submissions)
    text = table(results, load_before, profile_text)
    if args.output:
        Path(args.output).write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
