"""Where a showcase render's time goes, by phase: a cProfile of ``whitted render``, summed per phase.

Run from the repository root::

    python benchmarks/prototypes/profile_phases.py              # 1280x960, depth 5, transmissive shadows
    python benchmarks/prototypes/profile_phases.py --size 640 480

It profiles one whole render in this process (``--workers 1``), then prints
a table of phases in seconds and shares of the profiled time (cProfile's
clock, wall time, inflated by the profiler's own cost per Python call), the
calls that make them, and an estimate of the fixed Python cost of the BVH
walk: the time of one frontier step of a one-ray walk (its NumPy calls on
arrays of one element, i.e. pure per-call overhead) times the number of steps
the render made. The phases nest: the walk and the pairwise tests are parts
of the nearest-hit and shadow phases.
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]

PHASES = [
    # (label, [(file suffix, function name)], "cum" or "tot", caller filter or None)
    ("whole `whitted render` call (profiled)", None, None, None),
    ("  scene compile and load, CLI", None, None, None),
    ("  image written (sRGB encode, PNG)", [("image_io.py", "write_image")], "cum", None),
    ("  render (renderer.render)", [("renderer.py", "render")], "cum", None),
    ("    camera rays", [("camera.py", "row_samples")], "cum", None),
    ("    nearest hits (all generations)", [("intersect.py", "nearest_hits")], "cum", None),
    ("      BVH walk for nearest hits", [("intersect.py", "leaf_pairs")], "cum", "_bvh_nearest"),
    ("      pairwise root tests", [("base.py", "nearest_pairs"), ("plane.py", "nearest_pairs")], "cum", None),
    ("      folding pairs into hits (_keep_nearest)", [("intersect.py", "_keep_nearest")], "cum", None),
    ("    shadow rays (transmittance)", [("shading.py", "transmittance")], "cum", None),
    ("      BVH walk for shadow segments", [("intersect.py", "leaf_pairs")], "cum", "_bvh_crossings"),
    ("      pairwise crossing tests", [("base.py", "crossing_pairs"), ("plane.py", "crossing_pairs")], "cum", None),
    ("      packing crossings", [("intersect.py", "packed_crossings")], "cum", None),
    ("    shading without shadow rays", None, None, None),
    ("    surface points, normals, materials, errors", [("intersect.py", "surface_geometry"), ("intersect.py", "hit_materials"), ("intersect.py", "point_errors")], "cum", None),
    ("    secondary weights (reflect, refract, Fresnel)", [("wavefront.py", "secondary_weights")], "cum", None),
    ("    media stacks", [("media.py", "indices"), ("media.py", "seamless"), ("media.py", "refracted_media")], "cum", None),
    ("    spawning, accumulating, trace's own lines", None, None, None),
]


def _find(stats: dict, file_suffix: str, name: str):
    return [key for key in stats if key[0].endswith(file_suffix) and key[2] == name]


def _seconds(stats: dict, file_suffix: str, name: str, field: str, caller: str | None) -> tuple[float, int]:
    total, calls = 0.0, 0
    for key in _find(stats, file_suffix, name):
        cc, nc, tt, ct, callers = stats[key]
        if caller is None:
            total += ct if field == "cum" else tt
            calls += nc
        else:
            for who, (c_cc, c_nc, c_tt, c_ct) in callers.items():
                if who[2] == caller:
                    total += c_ct if field == "cum" else c_tt
                    calls += c_nc
    return total, calls


def phase_table(stats: dict, whole: float) -> list[tuple[str, float, int]]:
    """``(label, seconds, calls)`` of each phase of :data:`PHASES`; ``whole`` is the profiled call's time."""
    rows = {"whole `whitted render` call (profiled)": (whole, 1)}
    for label, functions, field, caller in PHASES:
        if functions is None:
            continue
        found = [_seconds(stats, suffix, name, field, caller) for suffix, name in functions]
        rows[label] = (sum(s for s, _ in found), sum(c for _, c in found))
    render = rows["  render (renderer.render)"][0]
    rows["  scene compile and load, CLI"] = (whole - render - rows["  image written (sRGB encode, PNG)"][0], 0)
    illumination = _seconds(stats, "shading.py", "local_illumination", "cum", None)
    rows["    shading without shadow rays"] = (illumination[0] - rows["    shadow rays (transmittance)"][0], illumination[1])
    traced = _seconds(stats, "wavefront.py", "trace", "cum", None)[0]
    accounted = sum(rows[label][0] for label in (
        "    nearest hits (all generations)", "    shadow rays (transmittance)", "    shading without shadow rays",
        "    surface points, normals, materials, errors", "    secondary weights (reflect, refract, Fresnel)", "    media stacks"))
    rows["    spawning, accumulating, trace's own lines"] = (traced - accounted, _seconds(stats, "wavefront.py", "trace", "cum", None)[1])
    return [(label, *rows[label]) for label, *_ in PHASES]


def walk_overhead(size, depth) -> tuple[float, int]:
    """``(seconds per frontier step of a one-ray walk, steps of that walk)``: the BVH walk's fixed cost per step."""
    from whitted.options import settings_changes
    from whitted.scene_files import load_scene
    from whitted.tracer import intersect
    from whitted.tracer.camera import row_samples
    from whitted.tracer.scene import build_render_scene

    ir = load_scene(ROOT / "scenes/whitted_1980.usda")
    ir = ir.with_settings(**settings_changes(width=size[0], height=size[1], depth=depth, spp=1))
    scene = build_render_scene(ir)
    origins, directions = row_samples(scene, range(size[1] // 2, size[1] // 2 + 1), range(size[0] // 2, size[0] // 2 + 1))
    steps = 0
    original = intersect.slab_entries

    def counted(*args):
        nonlocal steps
        steps += 1
        return original(*args)

    intersect.slab_entries = counted
    try:
        intersect.nearest_hits(scene, origins, directions)
        one_walk = steps
        repeats = 2000
        started = time.perf_counter()
        for _ in range(repeats):
            intersect.nearest_hits(scene, origins, directions)
        seconds = (time.perf_counter() - started) / repeats
    finally:
        intersect.slab_entries = original
    return seconds / one_walk, one_walk


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--size", type=int, nargs=2, default=(1280, 960), metavar=("WIDTH", "HEIGHT"))
    parser.add_argument("--depth", type=int, default=5)
    args = parser.parse_args()
    from whitted.cli import main as whitted_main

    image = tempfile.NamedTemporaryFile(suffix=".png", delete=False).name
    argv = ["render", "scenes/whitted_1980.usda", "--width", str(args.size[0]), "--height", str(args.size[1]),
            "--depth", str(args.depth), "--spp", "1", "--workers", "1", "--quiet", "--shadow-rule", "transmissive", "-o", image]
    print(f"load: {os.getloadavg()[0]:.2f} (1 min) at the start")
    profiler = cProfile.Profile()
    wall, cpu = time.perf_counter(), time.process_time()
    profiler.runcall(whitted_main, argv)
    wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
    os.unlink(image)
    stats = pstats.Stats(profiler).stats
    print(f"\n{args.size[0]}x{args.size[1]}, depth {args.depth}, transmissive shadows: {wall:.2f} s profiled (wall), {cpu:.2f} s CPU")
    print("| phase | seconds | share | calls |")
    print("|---|---:|---:|---:|")
    for label, seconds, calls in phase_table(stats, wall):
        depth = (len(label) - len(label.lstrip())) // 2
        print(f"| {'· ' * depth}{label.strip()} | {seconds:.2f} | {seconds / wall:.0%} | {calls or ''} |")
    slab, steps = _seconds(stats, "bvh.py", "slab_entries", "tot", None)
    per_step, one_walk = walk_overhead(args.size, args.depth)
    calls = sum(v[1] for v in stats.values())
    print(f"\nBVH walk: {steps} frontier steps (slab tests {slab:.2f} s); a one-ray walk costs {per_step * 1e6:.0f} us per step "
          f"({one_walk} steps), so about {steps * per_step:.2f} s of the walk is fixed per-call cost.")
    print(f"{calls:,} Python-level function calls profiled; load: {os.getloadavg()[0]:.2f} (1 min) at the end")
    return 0


if __name__ == "__main__":
    sys.exit(main())
