"""Golden throughput (make bench): the a3 assignment's cases per second with 1 and 2 Dask workers, side by side.

Each measurement is a fresh interpreter (``--run-one WORKERS``) that builds
the a3 goldens into an empty temporary folder with a LocalCluster of that many
workers and prints its timings as JSON: the whole batch, the cluster's start
(with the workers' imports of USD and the tracer) and the render phase (first
case sent to last case written). The rounds interleave 1 and 2 workers
(``--repeats``, default 3), so both are measured under the same load; the
table gives the best of the rounds. Writes a Markdown table.

    python benchmarks/bench_golden.py --output benchmarks/golden.md
"""

from __future__ import annotations

import argparse
import datetime
import json
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
A3 = ROOT / "scenes" / "assignments" / "a3"
WORKERS = (1, 2)


def run_one(workers: int) -> dict:
    sys.path.insert(0, str(ROOT))
    from whitted.batch.golden import build_goldens

    with tempfile.TemporaryDirectory(prefix="bench-golden-") as folder:
        report = build_goldens(A3, Path(folder) / "golden", workers=workers, progress=False, say=lambda line: None)
    if report.failed:
        raise SystemExit(f"cases failed: {[(o.name, o.error) for o in report.failed]}")
    import resource

    # The cluster's processes have ended and were waited for: their CPU time is in RUSAGE_CHILDREN.
    cpu = sum(r.ru_utime + r.ru_stime for r in (resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)))
    return {"cases": len(report.outcomes), "batch": report.seconds, "startup": report.startup_seconds, "render": report.render_seconds,
            "cpu": cpu}


def measure(workers: int) -> dict:
    started = time.perf_counter()
    proc = subprocess.run([sys.executable, __file__, "--run-one", str(workers)], capture_output=True, text=True, cwd=ROOT)
    if proc.returncode:
        raise SystemExit(f"--run-one {workers} failed:\n{proc.stderr}")
    result = json.loads(proc.stdout.strip().splitlines()[-1])
    result["command"] = time.perf_counter() - started
    return result


def table(best: dict[int, dict], repeats: int, load_before: float) -> str:
    one, two = best[1], best[2]
    rows = [
        ("render phase: cases per second", one["cases"] / one["render"], two["cases"] / two["render"]),
        ("whole batch: cases per second", one["cases"] / one["batch"], two["cases"] / two["batch"]),
        ("render phase (s)", one["render"], two["render"]),
        ("cluster start and workers' imports (s)", one["startup"], two["startup"]),
        ("whole batch (s)", one["batch"], two["batch"]),
        ("whole command, interpreter included (s)", one["command"], two["command"]),
        ("CPU time of all the batch's processes (s)", one["cpu"], two["cpu"]),
    ]
    lines = [
        "# Golden throughput", "",
        f"`whitted golden scenes/assignments/a3` ({one['cases']} cases, 160x120, 1 spp), best of {repeats} interleaved rounds; "
        f"{datetime.date.today()}, Python {platform.python_version()}, {os.cpu_count()} cores, "
        f"load average (1 min) {load_before:.1f} before the run and {os.getloadavg()[0]:.1f} after it.", "",
        "| | 1 worker | 2 workers | 2 / 1 |", "|---|---:|---:|---:|",
    ]
    for label, a, b in rows:
        ratio = b / a if "per second" in label or "CPU" in label else a / b
        lines.append(f"| {label} | {a:.2f} | {b:.2f} | {ratio:.2f}x |")
    lines += [
        "", "The ratio is the speed-up of 2 workers (times: 1 worker's over 2 workers'; for CPU time, 2 workers' over 1's: the work added).",
        "Goal: 2 workers >= 1.7x one in the render phase.",
        "A load average above the number of cores means other processes shared the cores: then 2 workers cannot run side by side",
        "and the ratio says nothing about whitted; run again on a quiet machine.",
    ]
    return "\n".join(lines) + "\n"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", help="Markdown file to write (default: print)")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--run-one", type=int, metavar="WORKERS", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.run_one:
        print(json.dumps(run_one(args.run_one)))
        return 0
    load_before = os.getloadavg()[0]
    best: dict[int, dict] = {}
    for round_ in range(args.repeats):
        for workers in WORKERS:
            result = measure(workers)
            print(f"round {round_ + 1}, {workers} worker(s): render {result['render']:.2f} s, batch {result['batch']:.2f} s", file=sys.stderr)
            if workers not in best or result["render"] < best[workers]["render"]:
                best[workers] = result
    text = table(best, args.repeats, load_before)
    if args.output:
        Path(args.output).write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
