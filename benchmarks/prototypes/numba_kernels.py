"""Prototype, not part of the package: the BVH walk of spheres and bounded planes as compiled Numba kernels.

The evidence issue 11 asks for before a compiled dependency is added. Two
kernels walk the scene's own flattened BVH (:class:`whitted.tracer.bvh.BVH`)
one ray at a time with a small stack, with the slab test of
:func:`whitted.tracer.bvh.slab_entries` and the root arithmetic of
:mod:`whitted.tracer.shapes.sphere` and :mod:`whitted.tracer.shapes.plane`
written out operation by operation in the same order, so they give the same
bits:

* :func:`nearest_hits` stands in for :func:`whitted.tracer.intersect.nearest_hits`
  (``t`` and global primitive ids);
* :func:`segment_crossings` for :func:`whitted.tracer.intersect.segment_crossings`
  (the ``opaque`` rule's first blocker, the ``transmissive`` rule's crossings,
  packed per kind as the NumPy path packs them).

Each is compiled twice: serial, and ``parallel=True`` with the rays split
between threads (``prange`` over chunks of rays). Only float64 scenes whose
kinds are all spheres and planes (the showcase's) are handled; others are
refused rather than half done.

Run from the repository root (Numba is not a project dependency)::

    pip install numba
    python benchmarks/prototypes/numba_kernels.py            # check and time the kernels on the showcase's rays
    python benchmarks/prototypes/numba_kernels.py --processes 3   # and whole renders against POV-Ray

The script records every generation's rays and every shadow segment of a
render (an observer), checks that the kernels give the NumPy path's results
bit for bit (exit status 1 if not), times both on the same rays, and with
``--processes N`` renders the image in fresh processes, interleaved: whitted
as shipped (``--workers 2``), whitted with the kernels patched in (2 threads),
and POV-Ray with 2 threads. ``--render`` is that patched render itself: the
rest of the arguments go to ``whitted render``.
"""

from __future__ import annotations

import argparse
import dataclasses
import functools
import os
import shutil
import statistics
import sys
import tempfile
import time
import types
from dataclasses import dataclass
from pathlib import Path

# OpenMP threads that wait spinning for the next kernel call cost 4x the CPU time (and wall time) of the
# serial kernel on a loaded machine (measured: 0.40 s against 0.10 s CPU); waiting passively they cost nothing.
os.environ.setdefault("OMP_WAIT_POLICY", "PASSIVE")

import numba  # noqa: E402
import numpy as np  # noqa: E402
from numba import njit, prange  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(ROOT / "benchmarks"))

from whitted.tracer import intersect, shading, wavefront  # noqa: E402
from whitted.tracer.bvh import ray_pads  # noqa: E402
from whitted.tracer.camera import row_samples  # noqa: E402
from whitted.tracer.intersect import Hits, packed_crossings  # noqa: E402
from whitted.tracer.observers import TraceObserver  # noqa: E402
from whitted.tracer.renderer import tiles  # noqa: E402
from whitted.tracer.scene import build_render_scene, bvh_of  # noqa: E402
from whitted.tracer.shapes.base import Crossings  # noqa: E402

SPHERE, PLANE = 0, 1
KINDS = {"spheres": SPHERE, "planes": PLANE}
"""The kinds the kernels know, by IR table name, and their codes in :func:`flat_scene`'s ``kind`` column."""

STACK = 64
"""Nodes a ray's walk keeps waiting: the tree's depth plus one per level is plenty (the showcase's tree: 7 levels)."""

CHUNK = 256
"""Rays per task of the parallel loop (each task allocates one stack)."""

MAX_CROSSINGS = 16
"""The most surfaces one shadow segment may cross in the kernel's output (more is reported, not truncated)."""

SHOWCASE = "scenes/whitted_1980.usda"
POV_SCENE = "benchmarks/povray/whitted_1980.pov"
SPHERES_POV = "benchmarks/povray/spheres.pov"


@dataclass(frozen=True)
class Workload:
    """A scene and how both tracers render it (as ``benchmarks/bench_peer.py`` does)."""

    scene: Path
    size: tuple[int, int]
    depth: int
    shadow_rule: str | None  # None: the scene's own
    pov_template: str
    pov_library: Path | None = None  # POV-Ray's +L folder (the sphere series' include file)

    def whitted_arguments(self, size=None) -> list[str]:
        width, height = size or self.size
        rule = [] if self.shadow_rule is None else ["--shadow-rule", self.shadow_rule]
        return [str(self.scene), "--width", str(width), "--height", str(height), "--depth", str(self.depth), "--spp", "1",
                "--quiet", *rule]


def showcase(size, depth) -> Workload:
    """The showcase with POV-Ray's shadow rule (``transmissive``), as the peer benchmark renders it."""
    return Workload(ROOT / SHOWCASE, tuple(size), depth, "transmissive", POV_SCENE)


def spheres(count: int, size, folder: Path) -> Workload:
    """The peer benchmark's scene of ``count`` random spheres (depth 1), written into ``folder`` for both tracers."""
    import sphere_scenes

    layout = sphere_scenes.sphere_layout(count)
    scene = sphere_scenes.write_usd(layout, folder / f"spheres_{count}.usdc", width=size[0], height=size[1], max_depth=1)
    sphere_scenes.write_povray_data(layout, folder / "spheres_data.inc", max_depth=1)
    return Workload(Path(scene), tuple(size), 1, None, SPHERES_POV, folder)


# ---------------------------------------------------------------------------
# Kernels: scalar code, one ray at a time; NumPy's operations in NumPy's order
# ---------------------------------------------------------------------------

@njit(inline="always")
def _minimum(a, b):
    """``np.minimum``: NaN if either is NaN."""
    if a != a:
        return a
    if b != b:
        return b
    return a if a < b else b


@njit(inline="always")
def _maximum(a, b):
    if a != a:
        return a
    if b != b:
        return b
    return a if a > b else b


@njit(inline="always")
def _fmax(a, b):
    """``np.fmax``: the other operand where one is NaN."""
    if b != b:
        return a
    if a != a:
        return b
    return a if a > b else b


@njit(inline="always")
def _fmin(a, b):
    if b != b:
        return a
    if a != a:
        return b
    return a if a < b else b


@njit(inline="always")
def _box_kept(lo, hi, node, o0, o1, o2, i0, i1, i2, pad, limit):
    """:func:`whitted.tracer.bvh.slab_entries` and the keep test of ``leaf_pairs`` for one (ray, node) pair."""
    a0 = (lo[node, 0] - pad - o0) * i0
    b0 = (hi[node, 0] + pad - o0) * i0
    a1 = (lo[node, 1] - pad - o1) * i1
    b1 = (hi[node, 1] + pad - o1) * i1
    a2 = (lo[node, 2] - pad - o2) * i2
    b2 = (hi[node, 2] + pad - o2) * i2
    enter = _fmax(_fmax(_minimum(a0, b0), _minimum(a1, b1)), _minimum(a2, b2))
    exit_ = _fmin(_fmin(_maximum(a0, b0), _maximum(a1, b1)), _maximum(a2, b2))
    return not ((enter > exit_) or (exit_ < 0) or (enter > limit))


@njit(inline="always")
def _sphere_roots(o0, o1, o2, d0, d1, d2, center, radius, k):
    """:func:`whitted.tracer.shapes.sphere.sphere_roots` (and ``quadratic_roots`` with ``a = 1``) of one pair."""
    x = o0 - center[k, 0]
    y = o1 - center[k, 1]
    z = o2 - center[k, 2]
    b = x * d0 + y * d1 + z * d2
    f0 = x - b * d0
    f1 = y - b * d1
    f2 = z - b * d2
    r2 = radius[k] * radius[k]
    disc = r2 - (f0 * f0 + f1 * f1 + f2 * f2)
    c = (x * x + y * y + z * z) - r2
    miss = disc < 0
    root = np.sqrt(0.0 if miss else disc)
    q = -(b + np.copysign(root, b))
    t_a = q / 1.0
    t_b = t_a if q == 0 else c / q
    if miss:
        return np.inf, np.inf
    return _minimum(t_a, t_b), _maximum(t_a, t_b)


@njit(inline="always")
def _plane_root(o0, o1, o2, d0, d1, d2, normal, offset, dual_u, center_u, dual_v, center_v, k):
    """:func:`whitted.tracer.shapes.plane.plane_roots` of one pair."""
    denom = d0 * normal[k, 0] + d1 * normal[k, 1] + d2 * normal[k, 2]
    numer = offset[k] - (o0 * normal[k, 0] + o1 * normal[k, 1] + o2 * normal[k, 2])
    parallel = denom == 0
    t = numer / (1.0 if parallel else denom)
    p0 = o0 + t * d0
    p1 = o1 + t * d1
    p2 = o2 + t * d2
    a = (p0 * dual_u[k, 0] + p1 * dual_u[k, 1] + p2 * dual_u[k, 2]) - center_u[k]
    b = (p0 * dual_v[k, 0] + p1 * dual_v[k, 1] + p2 * dual_v[k, 2]) - center_v[k]
    if (np.abs(a) <= 1) and (np.abs(b) <= 1) and not parallel:
        return t
    return np.inf


@njit(inline="always")
def _crossing_count(kind, index, g, o0, o1, o2, d0, d1, d2, t_max, start, inward, sc, sr, pn, po, pu, pcu, pv, pcv):
    """Surfaces of primitive ``g`` (kind code, index within the kind) that the segment ``0 < t < t_max`` crosses."""
    if kind[g] == SPHERE:
        near, far = _sphere_roots(o0, o1, o2, d0, d1, d2, sc, sr, index[g])
        if start == g:  # without_start_pairs
            near = -np.inf
            if not inward:
                far = -np.inf
        return int((near > 0) and (near < t_max)) + int((far > 0) and (far < t_max))
    t = _plane_root(o0, o1, o2, d0, d1, d2, pn, po, pu, pcu, pv, pcv, index[g])
    if start == g:
        t = -np.inf
    return int((t > 0) and (t < t_max))


def _nearest_body(origins, directions, pads, start, inward, lo, hi, first, count, axis, primitives, kind, index,
                  sc, sr, pn, po, pu, pcu, pv, pcv, out_t, out_primitive):
    """Nearest hit of each ray in front of it (``t > 0``), ties to the lower global id; ``(inf, -1)`` for none."""
    n = origins.shape[0]
    for chunk in prange((n + CHUNK - 1) // CHUNK):
        stack = np.empty(STACK, dtype=np.int64)
        for i in range(chunk * CHUNK, min(n, (chunk + 1) * CHUNK)):
            o0, o1, o2 = origins[i, 0], origins[i, 1], origins[i, 2]
            d0, d1, d2 = directions[i, 0], directions[i, 1], directions[i, 2]
            i0, i1, i2 = 1.0 / d0, 1.0 / d1, 1.0 / d2
            best_t, best = np.inf, -1
            stack[0] = 0
            top = 1
            while top > 0:
                top -= 1
                node = stack[top]
                if not _box_kept(lo, hi, node, o0, o1, o2, i0, i1, i2, pads[i], best_t):
                    continue
                if count[node] == 0:
                    second = directions[i, axis[node]] < 0  # the second child is nearer: walk it first
                    stack[top] = first[node] + (0 if second else 1)
                    stack[top + 1] = first[node] + (1 if second else 0)
                    top += 2
                    continue
                for j in range(first[node], first[node] + count[node]):
                    g = primitives[j]
                    if kind[g] == SPHERE:
                        near, far = _sphere_roots(o0, o1, o2, d0, d1, d2, sc, sr, index[g])
                        if start[i] == g:
                            near = -np.inf
                            if not inward[i]:
                                far = -np.inf
                        t = near if near > 0 else (far if far > 0 else np.inf)
                    else:
                        t = _plane_root(o0, o1, o2, d0, d1, d2, pn, po, pu, pcu, pv, pcv, index[g])
                        if start[i] == g:
                            t = -np.inf
                        t = t if t > 0 else np.inf
                    if (t < best_t) or ((t == best_t) and (g < best)):
                        best_t, best = t, g
            out_t[i] = best_t
            out_primitive[i] = best


def _crossings_body(origins, directions, t_max, pads, start, inward, lo, hi, first, count, primitives, kind, index,
                    sc, sr, pn, po, pu, pcu, pv, pcv, opaque, out_primitive, out_count, out_n):
    """Each segment's crossed primitives (global ids, ascending) and counts; the first blocker only if ``opaque``.

    ``out_n[i]`` is how many; more than ``MAX_CROSSINGS`` are counted but not stored.
    """
    n = origins.shape[0]
    width = out_primitive.shape[1]
    for chunk in prange((n + CHUNK - 1) // CHUNK):
        stack = np.empty(STACK, dtype=np.int64)
        for i in range(chunk * CHUNK, min(n, (chunk + 1) * CHUNK)):
            o0, o1, o2 = origins[i, 0], origins[i, 1], origins[i, 2]
            d0, d1, d2 = directions[i, 0], directions[i, 1], directions[i, 2]
            i0, i1, i2 = 1.0 / d0, 1.0 / d1, 1.0 / d2
            found = 0
            stack[0] = 0
            top = 1
            while top > 0 and not (opaque and found > 0):
                top -= 1
                node = stack[top]
                if not _box_kept(lo, hi, node, o0, o1, o2, i0, i1, i2, pads[i], t_max[i]):
                    continue
                if count[node] == 0:
                    stack[top] = first[node]
                    stack[top + 1] = first[node] + 1
                    top += 2
                    continue
                for j in range(first[node], first[node] + count[node]):
                    g = primitives[j]
                    c = _crossing_count(kind, index, g, o0, o1, o2, d0, d1, d2, t_max[i], start[i], inward[i],
                                        sc, sr, pn, po, pu, pcu, pv, pcv)
                    if c == 0:
                        continue
                    if found < width:  # insertion in ascending global id
                        k = found
                        while k > 0 and out_primitive[i, k - 1] > g:
                            out_primitive[i, k] = out_primitive[i, k - 1]
                            out_count[i, k] = out_count[i, k - 1]
                            k -= 1
                        out_primitive[i, k] = g
                        out_count[i, k] = c
                    found += 1
                    if opaque:
                        break
            out_n[i] = found


def _compiled(body, parallel: bool):
    """``body`` compiled serial or parallel (``prange`` is ``range`` when serial), cached on disk under its own name.

    A copy of the function per variant: Numba's cache is keyed by the
    function's name and signature, not by ``parallel``.
    """
    name = f"{body.__name__}_{'parallel' if parallel else 'serial'}"
    copy = types.FunctionType(body.__code__, body.__globals__, name)
    copy.__qualname__ = name
    return njit(parallel=parallel, error_model="numpy", cache=True)(copy)


KERNELS = {
    (name, parallel): _compiled(body, parallel)
    for name, body in (("nearest", _nearest_body), ("crossings", _crossings_body))
    for parallel in (False, True)
}
"""The kernels by (name, parallel)."""


# ---------------------------------------------------------------------------
# The stand-ins for intersect.nearest_hits and intersect.segment_crossings
# ---------------------------------------------------------------------------

class FlatScene:
    """A render scene's BVH and primitives as the kernels' arguments (float64, spheres and planes only).

    A scene too small for a BVH of its own (brute force in NumPy) gets one
    here: the kernels always walk a tree.
    """

    def __init__(self, scene):
        if scene.dtype != np.float64 or not set(scene.primitives) <= set(KINDS):
            raise SystemExit(f"the kernels handle float64 scenes of spheres and planes, not {scene.dtype.__name__} {sorted(scene.primitives)}")
        total = sum(scene.kind_counts.values())
        self.kind = np.zeros(total, dtype=np.int64)
        self.index = np.zeros(total, dtype=np.int64)
        for name, offset in scene.kind_offsets.items():
            n = scene.kind_counts[name]
            self.kind[offset : offset + n] = KINDS[name]
            self.index[offset : offset + n] = np.arange(n)
        empty3, empty = np.zeros((1, 3)), np.zeros(1)
        s = scene.primitives.get("spheres")
        p = scene.primitives.get("planes")
        self.shapes = (
            (s.center, s.radius) if s is not None else (empty3, empty)
        ) + (
            (p.normal, p.offset, p.dual_u, p.center_u, p.dual_v, p.center_v) if p is not None else (empty3, empty, empty3, empty, empty3, empty)
        )
        b = scene.bvh if scene.bvh is not None else bvh_of(scene.primitives, scene.dtype)
        self.tree = (b.lo, b.hi, b.first, b.count, b.axis.astype(np.int64), b.primitives)
        self.scene = scene
        self.walked = dataclasses.replace(scene, bvh=b)
        """The scene with the tree: its NumPy walk packs crossings as the kernel's stand-in does (brute force does not)."""


def _starts(leaving, n):
    if leaving is None:
        return np.full(n, -1, dtype=np.int64), np.zeros(n, dtype=np.bool_)
    return np.ascontiguousarray(leaving.primitive, dtype=np.int64), np.ascontiguousarray(leaving.inward, dtype=np.bool_)


def nearest_hits(flat: FlatScene, origins, directions, leaving=None, parallel=False) -> Hits:
    """:func:`whitted.tracer.intersect.nearest_hits` by the kernel (scenes without parts: ``leaf``, ``flip`` are None)."""
    n = origins.shape[0]
    start, inward = _starts(leaving, n)
    t = np.empty(n)
    primitive = np.empty(n, dtype=np.int64)
    lo, hi, first, count, axis, primitives = flat.tree
    KERNELS["nearest", parallel](
        np.ascontiguousarray(origins), np.ascontiguousarray(directions), ray_pads(origins), start, inward,
        lo, hi, first, count, axis, primitives, flat.kind, flat.index, *flat.shapes, t, primitive,
    )
    return Hits(t, primitive, None, None)


def segment_crossings(flat: FlatScene, origins, directions, t_max, leaving=None, parallel=False):
    """Yield the :class:`Crossings` :func:`whitted.tracer.intersect.segment_crossings` yields, computed by the kernel."""
    scene = flat.scene
    n = origins.shape[0]
    start, inward = _starts(leaving, n)
    opaque = not scene.transmissive_shadows
    out_primitive = np.empty((n, MAX_CROSSINGS), dtype=np.int64)
    out_count = np.empty((n, MAX_CROSSINGS), dtype=np.int8)
    out_n = np.empty(n, dtype=np.int64)
    lo, hi, first, count, _, primitives = flat.tree
    KERNELS["crossings", parallel](
        np.ascontiguousarray(origins), np.ascontiguousarray(directions), np.ascontiguousarray(t_max), ray_pads(origins),
        start, inward, lo, hi, first, count, primitives, flat.kind, flat.index, *flat.shapes, opaque,
        out_primitive, out_count, out_n,
    )
    if opaque:
        yield Crossings((out_n > 0)[:, None].astype(np.int8), np.zeros(1, dtype=np.int64))
        return
    if out_n.max(initial=0) > MAX_CROSSINGS:
        raise RuntimeError(f"a shadow segment crosses {out_n.max()} surfaces, more than the kernel keeps ({MAX_CROSSINGS})")
    stored = np.arange(MAX_CROSSINGS)[None, :] < out_n[:, None]
    ray = np.nonzero(stored)[0]
    primitive, crossed = out_primitive[stored], out_count[stored]
    for name, offset in scene.kind_offsets.items():  # registry order, as the NumPy path yields
        mine = (primitive >= offset) & (primitive < offset + scene.kind_counts[name])
        if mine.any():
            index = primitive[mine] - offset
            material = scene.primitives[name].material[index]
            yield packed_crossings(n, ray[mine], [index, np.zeros_like(index)], crossed[mine], material)


# ---------------------------------------------------------------------------
# Recording a render's rays, checking and timing
# ---------------------------------------------------------------------------

class Recorder(TraceObserver):
    """Keeps every generation's rays and every light's shadow segments (copies; the trace's arrays are not touched)."""

    def __init__(self):
        self.generations: list[tuple] = []  # (depth, origins, directions, leaving)
        self.shadows: list[tuple] = []  # (origins, directions, t_max, leaving)

    def intersected(self, depth, rays, hits, seconds):
        from whitted.tracer.intersect import Leaving

        self.generations.append((depth, rays.origin.copy(), rays.direction.copy(), Leaving(rays.leaving.copy(), rays.inward.copy())))

    def shadow_rays(self, shadows, seconds):
        self.shadows.append((shadows.origin.copy(), shadows.direction.copy(), shadows.length.copy(), shadows.leaving))


def render_scene(workload: Workload, shadow_rule: str | None):
    """The workload's float64 render scene, with ``shadow_rule`` (None: the scene's own)."""
    from whitted.options import settings_changes
    from whitted.scene_files import load_scene

    ir = load_scene(workload.scene)
    width, height = workload.size
    ir = ir.with_settings(**settings_changes(width=width, height=height, depth=workload.depth, spp=1, shadow_rule=shadow_rule))
    return build_render_scene(ir, "float64")


def record(scene) -> Recorder:
    """Trace the whole image tile by tile as the renderer does, recording the rays."""
    recorder = Recorder()
    s = scene.settings
    with np.errstate(all="ignore"):
        for rows, columns in tiles(s.width, s.height, s.samples_per_pixel):
            wavefront.radiance(scene, *row_samples(scene, rows, columns), recorder)
    return recorder


def _same_crossings(a: list, b: list) -> bool:
    """Whether two lists of :class:`Crossings` are the same, bit for bit, but for ones that count no crossing.

    The NumPy path also yields an all-zero :class:`Crossings` for a kind whose
    primitives were tested but not crossed; it multiplies the light by 1.
    """
    a, b = ([x for x in crossings if x.count.any()] for crossings in (a, b))
    return len(a) == len(b) and all(
        x.count.shape == y.count.shape and np.array_equal(x.count, y.count) and np.array_equal(x.material, y.material)
        for x, y in zip(a, b)
    )


def check(flat: FlatScene, recorder: Recorder) -> list[str]:
    """Where the kernels (serial and parallel) and the NumPy path disagree, bit for bit: a list of messages."""
    scene = flat.scene
    problems = []
    with np.errstate(all="ignore"):
        for number, (depth, o, d, leaving) in enumerate(recorder.generations):
            want = intersect.nearest_hits(scene, o, d, leaving)
            for parallel in (False, True):
                got = nearest_hits(flat, o, d, leaving, parallel)
                if not (np.array_equal(want.primitive, got.primitive) and np.array_equal(want.t.view(np.int64), got.t.view(np.int64))):
                    wrong = np.flatnonzero((want.primitive != got.primitive) | (want.t != got.t))
                    problems.append(f"generation {number} (depth {depth}), parallel={parallel}: {wrong.size} of {o.shape[0]} rays differ")
        for number, (o, d, t_max, leaving) in enumerate(recorder.shadows):
            want = list(intersect.segment_crossings(flat.walked, o, d, t_max, leaving))
            want_passed = shading.transmittance(scene, o, d, t_max, leaving)
            for parallel in (False, True):
                got = list(segment_crossings(flat, o, d, t_max, leaving, parallel))
                if not _same_crossings(want, got):
                    problems.append(f"shadow batch {number}, parallel={parallel}: crossings differ")
                with patched(flat, parallel):
                    got_passed = shading.transmittance(scene, o, d, t_max, leaving)
                if not np.array_equal(want_passed.view(np.int64), got_passed.view(np.int64)):
                    problems.append(f"shadow batch {number}, parallel={parallel}: transmittance differs")
    return problems


class patched:
    """Within the block, the wavefront and the shadow rays call the kernels (the whole render path of this scene)."""

    def __init__(self, flat: FlatScene, parallel: bool):
        self.flat, self.parallel = flat, parallel

    def __enter__(self):
        flat, parallel = self.flat, self.parallel
        self.saved = wavefront.nearest_hits, shading.segment_crossings
        wavefront.nearest_hits = lambda scene, o, d, leaving=None: nearest_hits(flat, o, d, leaving, parallel)
        shading.segment_crossings = lambda scene, o, d, t_max, leaving=None: segment_crossings(flat, o, d, t_max, leaving, parallel)

    def __exit__(self, *exc):
        wavefront.nearest_hits, shading.segment_crossings = self.saved


def _cpu():
    return time.process_time()


def time_paths(flat: FlatScene, recorder: Recorder, rounds: int) -> dict:
    """Seconds (wall and process CPU, medians of interleaved rounds) of each path over all the recorded rays."""
    scene = flat.scene

    def nearest_numpy():
        for _, o, d, leaving in recorder.generations:
            intersect.nearest_hits(scene, o, d, leaving)

    def shadow_numpy():
        for o, d, t_max, leaving in recorder.shadows:
            shading.transmittance(scene, o, d, t_max, leaving)

    def kernel(parallel, threads):
        def nearest():
            numba.set_num_threads(threads)
            for _, o, d, leaving in recorder.generations:
                nearest_hits(flat, o, d, leaving, parallel)

        def shadow():
            numba.set_num_threads(threads)
            with patched(flat, parallel):
                for o, d, t_max, leaving in recorder.shadows:
                    shading.transmittance(scene, o, d, t_max, leaving)

        return nearest, shadow

    paths = {"NumPy": (nearest_numpy, shadow_numpy), "kernel, 1 thread": kernel(False, 1), "kernel parallel, 2 threads": kernel(True, 2)}
    times = {(path, part): [] for path in paths for part in ("nearest", "shadow")}
    with np.errstate(all="ignore"):
        for _ in range(rounds):
            for path, (nearest, shadow) in paths.items():
                for part, run in (("nearest", nearest), ("shadow", shadow)):
                    wall, cpu = time.perf_counter(), _cpu()
                    run()
                    times[path, part].append((time.perf_counter() - wall, _cpu() - cpu))
    return {key: (statistics.median(w for w, _ in v), statistics.median(c for _, c in v)) for key, v in times.items()}


def whole_render_seconds(scene) -> tuple[float, float]:
    """(wall, CPU) seconds of tracing the image in this process with the NumPy path, as :func:`record` does."""
    s = scene.settings
    wall, cpu = time.perf_counter(), _cpu()
    with np.errstate(all="ignore"):
        for rows, columns in tiles(s.width, s.height, s.samples_per_pixel):
            wavefront.radiance(scene, *row_samples(scene, rows, columns))
    return time.perf_counter() - wall, _cpu() - cpu


# ---------------------------------------------------------------------------
# Whole processes: whitted, whitted with the kernels, POV-Ray, interleaved
# ---------------------------------------------------------------------------

def _init_patched_worker(scene, parent: int, threads: int) -> None:
    """A worker process of ``render(workers > 1)``: the renderer's own set-up, then the kernels patched in."""
    from whitted.tracer import renderer

    renderer._init_worker(scene, parent)
    numba.set_num_threads(threads)
    patched(FlatScene(scene), threads > 1).__enter__()  # for the rest of the worker's life


def patched_render(argv: list[str], threads: int) -> int:
    """``whitted render argv`` with the kernels patched in (float64, spheres and planes), ``threads`` Numba threads.

    With ``--workers N`` in ``argv`` each worker process patches them in too,
    through the renderer's worker initializer.
    """
    from whitted.cli import main
    from whitted.tracer import renderer

    numba.set_num_threads(threads)
    build = renderer.build_render_scene
    init = functools.partial(_init_patched_worker, threads=threads)

    def build_and_patch(ir, precision="float64", **options):
        scene = build(ir, precision, **options)
        patched(FlatScene(scene), threads > 1).__enter__()  # for the rest of this process
        renderer._init_worker = init  # render() looks it up when it starts its workers
        return scene

    renderer.build_render_scene = build_and_patch
    return main(["render", *argv])


def processes(rounds: int, workload: Workload, folder: Path) -> dict:
    """Whole-process wall and CPU seconds of each command, ``rounds`` interleaved rounds; images into ``folder``."""
    from processes import child_environment, povray_executable, run_process, whitted_script

    width, height = workload.size
    common = workload.whitted_arguments()
    kernels = [sys.executable, __file__, "--render", "--threads"]
    commands = {
        "whitted, `--workers 1`": [whitted_script(), "render", *common, "--workers", "1", "-o", str(folder / "numpy1.png")],
        "whitted, `--workers 2`": [whitted_script(), "render", *common, "--workers", "2", "-o", str(folder / "numpy.png")],
        "whitted + kernels, 1 thread": [*kernels, "1", "--", *common, "-o", str(folder / "kernel1.png")],
        "whitted + kernels, 2 threads": [*kernels, "2", "--", *common, "-o", str(folder / "kernel.png")],
        "whitted + kernels, `--workers 2`, 1 thread each": [*kernels, "1", "--", *common, "--workers", "2", "-o", str(folder / "kernel_w2.png")],
    }
    tiny = workload.whitted_arguments((8, 6))
    startup = {
        "start-up: whitted, 8x6 image": [whitted_script(), "render", *tiny, "-o", str(folder / "tiny.png")],
        "start-up: whitted + kernels, 8x6 image": [*kernels, "1", "--", *tiny, "-o", str(folder / "tiny_kernel.png")],
    }
    povray = povray_executable()
    if povray:
        library = [] if workload.pov_library is None else [f"+L{workload.pov_library}"]
        for threads in (1, 2):
            commands[f"POV-Ray, {threads} thread{'s' if threads > 1 else ''}"] = [
                povray, f"+I{workload.pov_template}", *library, f"+O{folder / 'povray.png'}", f"+W{width}", f"+H{height}",
                f"+WT{threads}", "-A", "-D", "-V", "-GA", "Output_File_Type=N", "File_Gamma=sRGB",
            ]
    env = child_environment()
    for threads in ("1", "2"):  # fill Numba's cache, so that no round pays for compiling
        run_process([*kernels, threads, "--", *tiny, "-o", str(folder / "tiny_kernel.png")], env)
    commands.update(startup)
    runs = {name: [] for name in commands}
    for _ in range(rounds):
        for name, argv in commands.items():
            runs[name].append(run_process(argv, env))
    from whitted.core.image_io import read_image

    reference = read_image(folder / "numpy.png")[0]
    same = all(np.array_equal(reference, read_image(folder / name)[0]) for name in ("numpy1.png", "kernel1.png", "kernel.png", "kernel_w2.png"))
    return {"runs": runs, "same_image": same}


def _ratio_text(runs: list[dict], reference: list[dict] | None) -> str:
    """**median** (lowest-highest) of the per-round wall time ratios, or empty without a reference."""
    if not reference:
        return ""
    ratios = [a["wall"] / b["wall"] for a, b in zip(runs, reference)]
    return f"**{statistics.median(ratios):.2f}** ({min(ratios):.2f}-{max(ratios):.2f})"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--render", action="store_true", help="render with the kernels patched in; the arguments after -- go to `whitted render`")
    parser.add_argument("--threads", type=int, default=2, help="Numba threads of --render")
    parser.add_argument("--spheres", type=int, metavar="COUNT", help="the peer benchmark's scene of COUNT spheres instead of the showcase")
    parser.add_argument("--size", type=int, nargs=2, metavar=("WIDTH", "HEIGHT"), help="default 1280 960 (showcase), 320 240 (spheres)")
    parser.add_argument("--depth", type=int, default=5, help="the showcase's depth (the sphere scenes: 1)")
    parser.add_argument("--rounds", type=int, default=3, help="interleaved timing rounds on the recorded rays")
    parser.add_argument("--processes", type=int, default=0, metavar="N", help="also N interleaved rounds of whole renders")
    parser.add_argument("rest", nargs="*", help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.render:
        return patched_render(args.rest, args.threads)

    print(f"load: {os.getloadavg()[0]:.2f} (1 min) at the start; Numba {numba.__version__}, NumPy {np.__version__}, {os.cpu_count()} CPUs")
    folder = Path(tempfile.mkdtemp(prefix="whitted_numba_prototype_"))
    try:
        return measure(args, folder)
    finally:
        shutil.rmtree(folder)


def measure(args: argparse.Namespace, folder: Path) -> int:
    """Check and time the kernels on the workload ``args`` name; scenes and images go into ``folder``."""
    if args.spheres:
        workload = spheres(args.spheres, args.size or (320, 240), folder)
    else:
        workload = showcase(args.size or (1280, 960), args.depth)
    print(f"{workload.scene.name}, {workload.size[0]}x{workload.size[1]}, depth {workload.depth}, "
          f"shadow rule {workload.shadow_rule or 'of the scene'}")
    scene = render_scene(workload, workload.shadow_rule)
    flat = FlatScene(scene)
    started = time.perf_counter()
    recorder = record(scene)
    print(f"recorded {len(recorder.generations)} generations ({sum(g[1].shape[0] for g in recorder.generations):,} rays) and "
          f"{len(recorder.shadows)} shadow batches ({sum(s[0].shape[0] for s in recorder.shadows):,} segments) "
          f"in {time.perf_counter() - started:.1f} s")
    started = time.perf_counter()
    numba.set_num_threads(2)
    for parallel in (False, True):  # compile (or load from Numba's cache) before timing
        nearest_hits(flat, *recorder.generations[0][1:3], recorder.generations[0][3], parallel)
        list(segment_crossings(flat, *recorder.shadows[0], parallel))
    print(f"kernels compiled or loaded in {time.perf_counter() - started:.1f} s")
    problems = check(flat, recorder)
    other = "opaque" if scene.transmissive_shadows else "transmissive"  # the other rule's walk too, on the same segments
    other_scene = render_scene(workload, other)
    other_flat = FlatScene(other_scene)
    with np.errstate(all="ignore"):
        for o, d, t_max, leaving in recorder.shadows:
            want = list(intersect.segment_crossings(other_flat.walked, o, d, t_max, leaving))
            for parallel in (False, True):
                if not _same_crossings(want, list(segment_crossings(other_flat, o, d, t_max, leaving, parallel))):
                    problems.append(f"{other} rule, parallel={parallel}: crossings differ")
    if problems:
        print("MISMATCH between the kernels and the NumPy path:\n  " + "\n  ".join(problems[:20]))
        return 1
    print("bit-identical: t and primitive of every generation's rays, crossings and transmittance of every shadow batch, "
          f"and the {other} rule's crossings of the same segments, serial and parallel")

    render_wall, render_cpu = whole_render_seconds(scene)
    times = time_paths(flat, recorder, args.rounds)
    print(f"\nSeconds over all recorded rays, median of {args.rounds} interleaved rounds (wall / process CPU):")
    print("| path | nearest hits | shadow rays | both | speed-up (wall) |")
    print("|---|---:|---:|---:|---:|")
    base = times["NumPy", "nearest"][0] + times["NumPy", "shadow"][0]
    for path in ("NumPy", "kernel, 1 thread", "kernel parallel, 2 threads"):
        (nw, nc), (sw, sc) = times[path, "nearest"], times[path, "shadow"]
        print(f"| {path} | {nw:.2f} / {nc:.2f} | {sw:.2f} / {sc:.2f} | {nw + sw:.2f} / {nc + sc:.2f} | {base / (nw + sw):.1f}x |")
    numpy_cpu = times["NumPy", "nearest"][1] + times["NumPy", "shadow"][1]
    rest = render_cpu - numpy_cpu
    print(f"\nWhole trace in this process with NumPy: {render_wall:.2f} s wall, {render_cpu:.2f} s CPU; intersection "
          f"(nearest + shadows) is {numpy_cpu / render_cpu:.0%} of its CPU time, the rest {rest:.2f} s.")
    for path in ("kernel, 1 thread", "kernel parallel, 2 threads"):
        kernel_cpu = times[path, "nearest"][1] + times[path, "shadow"][1]
        print(f"Estimated trace CPU time with {path}: {rest:.2f} s (the rest) + {kernel_cpu:.2f} s = {rest + kernel_cpu:.2f} s "
              f"({render_cpu / (rest + kernel_cpu):.1f}x less)")
    print(f"load: {os.getloadavg()[0]:.2f} (1 min) at the end of the ray timings")

    if args.processes:
        result = processes(args.processes, workload, folder)
        runs = result["runs"]
        print(f"\nWhole processes, {args.processes} interleaved rounds (medians; ratio: median of per-round ratios, lowest-highest):")
        print("| command | wall s | CPU s | wall / POV-Ray 1 thread | wall / POV-Ray 2 threads |")
        print("|---|---:|---:|---|---|")
        for name, measured in runs.items():
            ratios = [_ratio_text(measured, runs.get(pov)) for pov in ("POV-Ray, 1 thread", "POV-Ray, 2 threads")]
            print(f"| {name} | {statistics.median(r['wall'] for r in measured):.2f} | {statistics.median(r['cpu'] for r in measured):.2f} | "
                  f"{' | '.join(ratios)} |")
        print(f"images of the kernels identical to the NumPy ones: {result['same_image']}")
        print(f"load: {os.getloadavg()[0]:.2f} (1 min) at the end")
        if not result["same_image"]:
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
