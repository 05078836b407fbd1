"""Render time of N random diffuse spheres at 320x240, depth 1, with and without the BVH.

Each scene is rendered with the acceleration forced off (brute force: every
ray against every primitive) and forced on, interleaved, and the best of
``--repeat`` runs is kept; the BVH build time is measured on its own.

    python benchmarks/bench_bvh.py --counts 10 100 1000 --repeat 2
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import whitted
from whitted.tracer import renderer, scene as render_scene


def random_spheres(count: int, seed: int = 7, width: int = 320, height: int = 240):
    """``count`` diffuse spheres scattered in a cube of volume ~ count, seen whole by the camera."""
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


def timed_render(ir, accelerate) -> float:
    """Seconds of one render of ``ir`` with the BVH forced on (True) or off (False)."""
    original = render_scene.build_render_scene

    def build(ir_, precision="float64", **kwargs):
        return original(ir_, precision, accelerate=accelerate, **kwargs)

    renderer.build_render_scene = build
    try:
        started = time.perf_counter()
        whitted.render(ir, progress=False)
        return time.perf_counter() - started
    finally:
        renderer.build_render_scene = original


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--counts", type=int, nargs="+", default=[10, 100, 1000, 10000, 100000])
    parser.add_argument("--repeat", type=int, default=2)
    parser.add_argument("--brute-limit", type=int, default=20000, help="skip brute force above this many spheres")
    parser.add_argument("--modes", nargs="+", default=["off", "on"], choices=["off", "on"])
    args = parser.parse_args()
    print("| spheres | brute force s | BVH s | ratio | BVH build s |")
    print("|---:|---:|---:|---:|---:|")
    for count in args.counts:
        ir = random_spheres(count)
        times = {"off": [], "on": []}
        for _ in range(args.repeat):
            for mode in args.modes:
                if mode == "off" and count > args.brute_limit:
                    continue
                times[mode].append(timed_render(ir, mode == "on"))
        build = "-"
        if "on" in args.modes and hasattr(render_scene, "bvh_of"):
            started = time.perf_counter()
            render_scene.build_render_scene(ir, accelerate=True)
            build = f"{time.perf_counter() - started:.2f}"
        best = {mode: min(t) if t else None for mode, t in times.items()}
        fmt = lambda s: "-" if s is None else f"{s:.2f}"  # noqa: E731
        ratio = f"{best['off'] / best['on']:.1f}" if best["off"] and best["on"] else "-"
        print(f"| {count} | {fmt(best['off'])} | {fmt(best['on'])} | {ratio} | {build} |", flush=True)


if __name__ == "__main__":
    main()
