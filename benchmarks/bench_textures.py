"""The speed/accuracy trade of texture filtering, on scenes/aliasing.usda (make bench).

Renders the receding checker floor at 160x120 with each filter at 1 spp and
with nearest lookup at 4 and 16 spp, and compares each with a 64-spp
nearest-lookup reference: mean squared error (linear RGB) and time relative
to 1 spp nearest, all in one process, side by side. Writes a Markdown table.

    python benchmarks/bench_textures.py --output benchmarks/texture_filters.md
"""

from __future__ import annotations

import argparse
import datetime
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from whitted.compiler import compile_file  # noqa: E402
from whitted.tracer import render  # noqa: E402

CONFIGS = [(1, "nearest"), (1, "bilinear"), (1, "area"), (4, "nearest"), (16, "nearest")]


def best_of(scene, rounds: int):
    times, image = [], None
    for _ in range(rounds):
        started = time.perf_counter()
        image = render(scene, progress=False, tune_process=True).image  # as the whitted command renders
        times.append(time.perf_counter() - started)
    return min(times), image


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", default="benchmarks/texture_filters.md")
    parser.add_argument("--width", type=int, default=160)
    parser.add_argument("--rounds", type=int, default=3)
    args = parser.parse_args()
    scene = compile_file(ROOT / "scenes" / "aliasing.usda").with_settings(width=args.width)
    print("texture filters: rendering the 64-spp reference", file=sys.stderr)
    _, reference = best_of(scene.with_settings(samples_per_pixel=64, texture_filter="nearest"), 1)
    rows = []
    for spp, name in CONFIGS:
        print(f"texture filters: {spp} spp {name}", file=sys.stderr)
        seconds, image = best_of(scene.with_settings(samples_per_pixel=spp, texture_filter=name), args.rounds)
        rows.append((spp, name, seconds, float(np.mean((image - reference) ** 2))))
    base_seconds, base_error = rows[0][2], rows[0][3]
    s = scene.settings
    lines = [
        "# Texture filtering: speed against accuracy",
        "",
        f"Produced by `make bench` (`benchmarks/bench_textures.py`) on {datetime.datetime.now(datetime.timezone.utc):%Y-%m-%d %H:%M} UTC,",
        f"Python {platform.python_version()}, NumPy {np.__version__}. Scene `scenes/aliasing.usda` at {s.width}x{s.height}:",
        "a checker floor receding to the horizon. Error: mean squared error (linear RGB) against a",
        "64-spp render with nearest lookup. Time: best of "
        f"{args.rounds}, relative to 1 spp nearest, measured side by side in this run.",
        "",
        "| spp | filter | MSE vs 64 spp | error relative to 1 spp nearest | time relative to 1 spp nearest |",
        "|---:|---|---:|---:|---:|",
    ]
    for spp, name, seconds, error in rows:
        lines.append(f"| {spp} | {name} | {error:.2e} | {error / base_error:.2f} | {seconds / base_seconds:.2f} |")
    lines += ["", f"(1 spp nearest took {base_seconds:.3f} s here; absolute times depend on the machine and its load.)", ""]
    Path(args.output).write_text("\n".join(lines))
    print(f"wrote {args.output}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
