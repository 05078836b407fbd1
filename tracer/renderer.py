"""Render a whole image: tiles of rows (or of pixels of a row) through the wavefront, optionally in several processes."""

from __future__ import annotations

import contextlib
import os
import signal
import sys
import threading
import time
import warnings
from collections import deque
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, ThreadPoolExecutor, wait
from dataclasses import dataclass, field
import multiprocessing

import numpy as np
from tqdm import tqdm

from whitted.core.ir import SceneIR

from .adaptive import adaptive_pixels
from .camera import rays_through, sample_positions
from .engines import choose_engine
from .precision import precision_warnings
from .scene import RenderScene, build_render_scene
from .stats import RenderStats, merge_stats
from .tuning import one_blas_thread, tune_this_process, tuned_process
from .wavefront import RayBudgetExceeded, radiance

TILE_SAMPLES = 4096
"""About this many primary samples go through the wavefront together (bounds memory).

Small enough that a generation's (rays x primitives) temporaries stay in a
core's cache (4,096 rays x 64 planes x 8 bytes = 2 MiB), large enough that
NumPy's per-call overhead is spread over many rays: on the showcase, tiles of
4,096 samples took some 15% less CPU time than 16,384 and 2,048 a little more
(``make bench``, section 6, sweeps 2,048 to 65,536).
"""

ADAPTIVE_TILE_SPP = 2
"""Tiles of an adaptive render are sized as for this many samples per pixel: large, since the corners on a tile's edge
are traced by both tiles, and adaptive.py bounds each trace call's points itself (CHUNK_POINTS)."""


@dataclass
class RenderResult:
    """A rendered image and what it took."""

    image: np.ndarray  # (height, width, 3) linear RGB, the scene's dtype
    stats: dict = field(default_factory=dict)  # ray counts per kind, seconds, ... (see whitted.tracer.stats)
    seconds: float = 0.0
    warnings: list[str] = field(default_factory=list)

    def summary(self) -> str:
        h, w, _ = self.image.shape
        counts = ", ".join(f"{self.stats.get(k, 0):,} {k}" for k in ("primary", "reflected", "refracted", "shadow"))
        return f"{w}x{h}, {self.stats.get('depth', '?')} deep, {self.stats.get('spp', '?')} spp: {counts} rays in {self.seconds:.2f} s"


def tile_rows(width: int, height: int, spp: int) -> list[range]:
    """Bands of whole rows holding about :data:`TILE_SAMPLES` samples each (one row when a row holds more)."""
    rows_per_tile = max(1, TILE_SAMPLES // max(1, width * spp))
    return [range(start, min(start + rows_per_tile, height)) for start in range(0, height, rows_per_tile)]


def tiles(width: int, height: int, spp: int) -> list[tuple[range, range]]:
    """``(rows, columns)`` of each tile: about :data:`TILE_SAMPLES` samples, whatever the width and spp.

    Bands of whole rows when a row holds at most :data:`TILE_SAMPLES`
    samples; otherwise each row is cut into runs of pixels (at least one
    pixel, so a tile holds at most ``max(TILE_SAMPLES, spp)`` samples).
    """
    if width * spp <= TILE_SAMPLES:
        return [(rows, range(width)) for rows in tile_rows(width, height, spp)]
    run = max(1, TILE_SAMPLES // spp)
    return [(range(row, row + 1), range(start, min(start + run, width))) for row in range(height) for start in range(0, width, run)]


def render_rows(scene: RenderScene, rows: range, columns: range | None = None, compiled=None) -> tuple[np.ndarray, dict]:
    """Linear RGB of pixels ``columns`` (default: all) of ``rows``: ``(len(rows), len(columns), 3)``, averaged over the samples.

    With ``settings.adaptive_threshold`` > 0 the pixels are supersampled
    adaptively (:mod:`whitted.tracer.adaptive`) instead of at ``spp`` samples.
    ``compiled`` (a :class:`whitted.tracer.compiled.CompiledScene` of ``scene``)
    traces with the compiled engine instead of the NumPy wavefront: the same pixels.
    """
    s = scene.settings
    columns = range(s.width) if columns is None else columns
    stats = RenderStats()
    if compiled is not None:  # the engine makes the primary rays itself, as rays_through does
        def radiance_at(x, y):
            return _traced(scene, x, y, stats, rows, compiled)
    else:
        def radiance_at(x, y):
            return _traced(scene, *rays_through(scene, x, y), stats, rows)
    if s.adaptive_threshold > 0:
        pixels = adaptive_pixels(rows, columns, s.adaptive_threshold, radiance_at)
        return pixels.astype(scene.dtype, copy=False), stats.values
    colours = radiance_at(*sample_positions(scene, rows, columns))
    pixels = colours.reshape(len(rows), len(columns), s.samples_per_pixel, 3).mean(axis=2)
    return pixels.astype(scene.dtype, copy=False), stats.values


def _traced(scene: RenderScene, origins: np.ndarray, directions: np.ndarray, stats: RenderStats, rows: range, compiled=None) -> np.ndarray:
    """The wavefront's radiance ``(N, 3)`` for primary rays of ``rows``; running out of memory is a settings error.

    With ``compiled`` the engine traces, and ``origins``, ``directions`` are the
    rays' image positions ``x``, ``y`` (:meth:`whitted.tracer.compiled.CompiledScene.radiance_at`).
    """
    s = scene.settings
    try:
        if compiled is not None:
            return compiled.radiance_at(origins, directions, stats.values)
        return radiance(scene, origins, directions, stats)
    except MemoryError:
        raise RayBudgetExceeded(
            f"settings: the ray trees of rows {rows.start} to {rows.stop - 1} ran out of memory "
            f"(depth {s.max_depth}, min weight {s.min_weight:g}, ray budget {s.ray_budget:,} per sample); "
            "raise the cut-off (--min-weight), lower the depth (--depth) or set a smaller ray budget (--ray-budget)"
        ) from None


_WORKER_SCENE: RenderScene | None = None
_WORKER_COMPILED = None


def _init_worker(scene: RenderScene, parent: int, engine: str = "numpy") -> None:
    """Set up a worker process of :func:`render`: the scene, process tuning (the process is render's own), and its end.

    A worker dies with its parent (Linux ``PR_SET_PDEATHSIG``, checked once
    against a parent that is already gone), so killing the command, even
    with SIGKILL, leaves no worker running; Ctrl-C is the parent's to
    handle (it stops the workers), so a worker ignores SIGINT.
    """
    global _WORKER_SCENE, _WORKER_COMPILED
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    _die_with_parent(parent)
    _WORKER_SCENE = scene
    if engine == "compiled":
        from .compiled import CompiledScene

        _WORKER_COMPILED = CompiledScene(scene)
    tune_this_process()


def _die_with_parent(parent: int) -> None:
    if sys.platform.startswith("linux"):
        import ctypes

        PR_SET_PDEATHSIG = 1
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    if os.getppid() != parent:  # the parent died before the request above
        os._exit(1)


def _render_tile_in_worker(tile: tuple[range, range]):
    """One tile in a worker process (:func:`_render_tile_counting_warnings` with the worker's scene)."""
    return _render_tile_counting_warnings(_WORKER_SCENE, tile, _WORKER_COMPILED)


def _render_tile_counting_warnings(scene: RenderScene, tile: tuple[range, range], compiled=None):
    """One tile; NumPy's RuntimeWarnings come back counted in the stats, for :func:`render` to raise once each.

    (A worker's own stderr would show them raw, once per source line; the
    parent's tiles of a render with workers count theirs the same way, so a
    message says how often it happened in the whole render.)
    """
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always", RuntimeWarning)
        pixels, stats = render_rows(scene, *tile, compiled)
    numerical: dict[str, int] = {}
    for warning in caught:
        if issubclass(warning.category, RuntimeWarning):
            numerical[str(warning.message)] = numerical.get(str(warning.message), 0) + 1
        else:
            warnings.warn_explicit(warning.message, warning.category, warning.filename, warning.lineno)
    if numerical:
        stats = {**stats, WORKER_RUNTIME_WARNINGS: numerical}
    return pixels, stats


WORKER_RUNTIME_WARNINGS = "worker_runtime_warnings"
"""The stats key under which workers return their RuntimeWarnings (message -> count); render raises them again."""


@contextlib.contextmanager
def _workers_ignore_ctrl_c():
    """Ignore SIGINT while worker processes start, so they inherit that (a started Python keeps an ignored SIGINT).

    A Ctrl-C reaches the whole foreground process group; a worker caught in
    its start-up would print a traceback. The parent handles Ctrl-C itself.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGINT, signal.SIG_IGN)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)


def _stop_workers(pool: ProcessPoolExecutor) -> None:
    """End ``pool`` now: queued tiles are dropped and running workers terminated, not awaited."""
    processes = list(getattr(pool, "_processes", {}).values())  # the executor offers no public way to stop them
    pool.shutdown(wait=False, cancel_futures=True)
    for process in processes:
        process.terminate()
    for process in processes:
        process.join(timeout=5)


TILES_QUEUED_PER_WORKER = 2
"""Tiles sent ahead to each worker process, so it has the next one when it finishes one."""


def _render_shared(scene: RenderScene, work: list[tuple[range, range]], processes: int, place, compiled=None) -> None:
    """Render ``work`` in this process and ``processes`` worker processes; ``place(tile, pixels, stats)`` each result.

    This process is one of the renderers: whenever it is not collecting
    results it renders the next tile itself. The workers' start-up (a fresh
    interpreter importing NumPy and the tracer, some 0.3 s, and the scene
    sent once, to the initializer) thus overlaps rendering instead of adding
    to the wall time, and N renderers on N cores leave no core to a parent
    that would only wait. Tiles go out one by one as renderers free up
    (:data:`TILES_QUEUED_PER_WORKER` ahead per worker), so the end of the
    image is balanced to one tile and at most that many results are ever
    held: memory does not grow with the frame.
    """
    context = multiprocessing.get_context("spawn")
    engine = "numpy" if compiled is None else "compiled"
    pool = ProcessPoolExecutor(processes, mp_context=context, initializer=_init_worker, initargs=(scene, os.getpid(), engine))
    queue = deque(work)
    sent: dict = {}  # future -> tile

    def send() -> None:
        while queue and len(sent) < TILES_QUEUED_PER_WORKER * processes:
            tile = queue.popleft()
            sent[pool.submit(_render_tile_in_worker, tile)] = tile

    try:
        with _workers_ignore_ctrl_c():
            send()  # starts the workers
        while queue or sent:
            for future in [f for f in sent if f.done()]:
                place(sent.pop(future), *future.result())
            send()
            if queue:
                tile = queue.popleft()
                place(tile, *_render_tile_counting_warnings(scene, tile, compiled))
            elif sent:
                wait(sent, return_when=FIRST_COMPLETED)
    except BaseException:
        _stop_workers(pool)  # Ctrl-C or an error: the remaining tiles are not rendered
        raise
    pool.shutdown()


def _render_threads(compiled, scene: RenderScene, work: list[tuple[range, range]], threads: int, place) -> None:
    """Render ``work`` with the compiled engine on ``threads`` threads of this process; ``place`` each result here.

    The engine runs without the GIL, so the threads trace at once; only the
    primary rays and the pixel means are NumPy's, under the GIL. Each tile is
    traced alone, as in any process, so the image does not depend on the
    threads; at most :data:`TILES_QUEUED_PER_WORKER` tiles per thread are out
    at once, so memory does not grow with the frame.
    """
    queue = deque(work)
    running: dict = {}  # future -> tile
    with ThreadPoolExecutor(threads, thread_name_prefix="whitted-render") as pool:
        try:
            while queue or running:
                while queue and len(running) < TILES_QUEUED_PER_WORKER * threads:
                    tile = queue.popleft()
                    running[pool.submit(render_rows, scene, *tile, compiled)] = tile
                done, _ = wait(running, return_when=FIRST_COMPLETED)
                for future in done:
                    place(running.pop(future), *future.result())
        except BaseException:
            for future in running:
                future.cancel()
            raise


def render(
    ir: SceneIR,
    *,
    precision: str = "float64",
    workers: int = 1,
    progress: bool = True,
    tune_process: bool = False,
    accelerate: bool | None = None,
    engine: str = "auto",
) -> RenderResult:
    """Render ``ir`` with its settings; the image is linear RGB in ``precision``.

    The result is the same, bit for bit, for any ``workers``: a tile is whole
    rows or a run of one row's pixels (:func:`tiles`), and each row's sample
    jitter is seeded from ``(seed, row)`` whatever part of it a tile takes.
    The render runs with one BLAS thread (:func:`whitted.tracer.tuning.one_blas_thread`;
    the caller's setting is restored when it returns): the bounded-plane
    products are 3 to 4 times slower with OpenBLAS's thread pool.
    ``tune_process=True`` also makes glibc keep freed memory, for good, in the
    calling process (:func:`whitted.tracer.tuning.keep_freed_memory`); by
    default nothing outlives the call. ``workers`` counts the processes that
    render, this one included: ``workers - 1`` worker processes, render's
    own and always tuned, start beside it (:func:`_render_shared`).
    Non-finite pixels (which the math should never produce) are set to 0 and
    reported in ``warnings`` rather than written to a file; NumPy's own
    floating-point warnings are silenced on the render path (their effect, a
    non-finite pixel, is what is reported). In float32, ``warnings`` also
    carries :func:`whitted.tracer.precision.precision_warnings`' advice.
    ``accelerate`` forces the BVH on (``True``) or off (``False``); ``None``
    uses it from :data:`whitted.tracer.scene.BVH_MIN_PRIMITIVES` primitives up.
    The image is the same bytes either way (``tests/test_bvh.py``).
    ``engine`` is ``"auto"``, ``"numpy"`` or ``"compiled"``
    (:func:`whitted.tracer.engines.choose_engine`): the NumPy wavefront or the
    compiled engine, the same bytes (``tests/test_engines.py``). The compiled
    engine renders with ``workers`` threads of this process instead of
    worker processes; ``stats["engine"]`` says which rendered.
    """
    if workers < 1:
        raise ValueError(f"workers must be >= 1, got {workers}")
    started = time.perf_counter()
    scene = build_render_scene(ir, precision, accelerate=accelerate)
    s = scene.settings
    work = tiles(s.width, s.height, ADAPTIVE_TILE_SPP if s.adaptive_threshold > 0 else s.samples_per_pixel)
    image = np.zeros((s.height, s.width, 3), dtype=scene.dtype)
    stats: dict = {}
    choice = choose_engine(scene, engine, s.width * s.height * s.samples_per_pixel)
    compiled = None
    if choice.name == "compiled":
        from .compiled import CompiledScene

        compiled = CompiledScene(scene)
    bar = tqdm(total=len(work), desc="render", unit="tile", delay=1.0, disable=None if progress else True, file=sys.stderr)

    not_finite = 0

    def place(tile: tuple[range, range], pixels: np.ndarray, tile_stats: dict) -> None:
        nonlocal not_finite
        rows, columns = tile
        bad = ~np.isfinite(pixels)  # checked tile by tile: no frame-sized temporary
        if np.any(bad):
            not_finite += int(bad.any(axis=2).sum())
            pixels = np.where(bad, 0, pixels)
        image[rows.start : rows.stop, columns.start : columns.stop] = pixels
        merge_stats(stats, tile_stats)
        bar.update()

    try:
        with tuned_process() if tune_process else one_blas_thread():
            if workers == 1 or len(work) == 1:
                for tile in work:
                    place(tile, *render_rows(scene, *tile, compiled))
            elif compiled is not None:
                _render_threads(compiled, scene, work, min(workers, len(work)), place)
            else:
                _render_shared(scene, work, min(workers, len(work)) - 1, place)
    finally:
        bar.close()
    for message, count in stats.pop(WORKER_RUNTIME_WARNINGS, {}).items():
        warnings.warn(f"{message} ({count} times in the render)", RuntimeWarning, stacklevel=2)
    problems = precision_warnings(ir, precision)
    if not_finite:
        problems.append(f"{not_finite} pixels were not finite and were set to 0")
    stats.update(depth=s.max_depth, spp=s.samples_per_pixel, precision=precision, workers=workers, engine=choice.name)
    return RenderResult(image, stats, time.perf_counter() - started, problems)
