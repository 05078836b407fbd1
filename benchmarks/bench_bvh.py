"""Render times with and without the BVH: N random diffuse spheres, and shipped scenes, at 320x240.

Each scene renders with the BVH forced off (every ray against every
primitive) and forced on, interleaved in rounds (``--repeat``), and the best
time of the rounds is kept; the BVH's build is timed on its own. The images
of the two are checked to be the same bytes. Brute force is skipped above
``--brute-limit`` spheres (10,000 take minutes).

    python benchmarks/bench_bvh.py                                  # the sphere ladder, 10 .. 100,000
    python benchmarks/bench_bvh.py --counts 4 8 16 32 64 128 256 --scenes whitted_1980.usda   # the crossover
    python benchmarks/bench_bvh.py --page docs/performance.md       # also writes its section there
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import time
from pathlib import Path

import numpy as np

import whitted
from whitted.compiler import compile_file
from whitted.core.files import write_section
from whitted.tracer import scene as render_scene

ROOT = Path(__file__).resolve().parent.parent


def random_spheres(count: int, seed: int = 7, width: int = 320, height: int = 240):
    """``count`` diffuse spheres scattered in a cube whose side grows as ``count ** (1/3)``, all in view, depth 1."""
    rng = np.random.default_rng(seed)
    side = max(4.0, count ** (1 / 3) * 2.0)
    builder = whitted.SceneBuilder(f"spheres_{count}")
    builder.material("matte", diffuse_color=(0.7, 0.5, 0.3), ka=0.1, kd=0.8)
    radius = 0.5 * side / max(count, 1) ** (1 / 3)
    for center, r in zip(rng.uniform(-side / 2, side / 2, (count, 3)), rng.uniform(0.3, 1.0, count) * radius):
        builder.sphere(tuple(center), float(r), material="matte")
    builder.point_light((side, side, 2 * side), intensity=1.0)
    builder.camera(eye=(0, 0, 1.8 * side), target=(0, 0, 0), vertical_fov=40)
    builder.settings(width=width, height=height, depth=1)
    return builder.build()


@contextlib.contextmanager
def bvh_forced(on: bool):
    """Every render scene built meanwhile gets a BVH (``on``) or none, through the threshold."""
    saved = render_scene.BVH_MIN_PRIMITIVES
    render_scene.BVH_MIN_PRIMITIVES = 1 if on else sys.maxsize
    try:
        yield
    finally:
        render_scene.BVH_MIN_PRIMITIVES = saved


def timed_render(ir, on: bool):
    """``(seconds, image)`` of one ``whitted.render`` of ``ir`` with the BVH on or off."""
    with bvh_forced(on):
        started = time.perf_counter()
        image = whitted.render(ir, progress=False).array
        return time.perf_counter() - started, image


def compare(label: str, ir, repeat: int, brute: bool) -> str:
    """One table row: best brute-force and BVH times of interleaved rounds, their ratio, the build time."""
    times: dict[bool, list[float]] = {False: [], True: []}
    images = {}
    for _ in range(repeat):
        for on in ([False] if brute else []) + [True]:
            seconds, images[on] = timed_render(ir, on)
            times[on].append(seconds)
    if brute and not np.array_equal(images[False], images[True]):
        raise SystemExit(f"{label}: the BVH changed the image")
    started = time.perf_counter()
    built = render_scene.build_render_scene(ir, accelerate=True)
    build = time.perf_counter() - started
    primitives = sum(built.kind_counts.values())
    off, on = (min(times[False]) if brute else None), min(times[True])
    ratio = f"{off / on:.1f}" if brute else "-"
    row = f"| {label} | {primitives:,} | {'-' if off is None else f'{off:.2f}'} | {on:.2f} | {ratio} | {build:.2f} |"
    print(row, flush=True)
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--counts", type=int, nargs="*", default=[10, 100, 1000, 10000, 100000])
    parser.add_argument("--scenes", nargs="*", default=[], help="shipped scenes (names in scenes/), at --width x --height, depth 1")
    parser.add_argument("--width", type=int, default=320)
    parser.add_argument("--height", type=int, default=240)
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--brute-limit", type=int, default=10000, help="no brute force above this many spheres")
    parser.add_argument("--page", help="also write the table as the 'bvh' section of this Markdown page")
    args = parser.parse_args()
    header = [
        f"{args.width}x{args.height}, depth 1, best of {args.repeat} interleaved rounds of `whitted.render` (one process); "
        f"load average at the start {os.getloadavg()[0]:.1f}.",
        "",
        "| scene | primitives | brute force s | BVH s | speed-up | BVH build s |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    print("\n".join(header), flush=True)
    rows = []
    for count in args.counts:
        rows.append(compare(f"{count:,} random spheres", random_spheres(count, width=args.width, height=args.height),
                            args.repeat, count <= args.brute_limit))
    for name in args.scenes:
        ir = compile_file(ROOT / "scenes" / name).with_settings(width=args.width, height=args.height, max_depth=1)
        rows.append(compare(name, ir, args.repeat, True))
    if args.page:
        command = "python " + " ".join(["benchmarks/bench_bvh.py", *sys.argv[1:]])
        text = "\n".join(["## BVH", "", f"Generated by `{command}`.", "", *header, *rows])
        write_section(args.page, "bvh", text, title="Performance")


if __name__ == "__main__":
    main()
