"""The tasks Dask workers run: a case compiled, rendered in tiles, and encoded into its files, as bytes.

A case of a golden batch is a small graph: :func:`prepare_case` compiles the
scene (the assignment folder must be readable at the same path on every
worker) and checks the probes; :func:`render_tile` renders one band of rows
(the tiles of one case may run on different workers); :func:`finish_case`
joins the bands, encodes the EXR and PNG and traces the probe pixels with the
renderer's own code. :func:`render_image` renders a whole scene in one task
(``whitted render`` of several scenes). No task writes a file: the files come
back as bytes, and only the process that runs the batch writes, atomically.
So a cluster needs a shared file system for the assignment, not for the goldens.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

RAY_KINDS = ("primary", "reflected", "refracted", "shadow")


def import_worker_modules() -> None:
    """Import what a case needs (USD, the compiler, the tracer, OpenImageIO) before the first case arrives."""
    import whitted.compiler  # noqa: F401
    import whitted.core.image_io  # noqa: F401
    import whitted.scene_files  # noqa: F401
    import whitted.tracer.probe  # noqa: F401
    import whitted.tracer.snapshot  # noqa: F401


def output_names(case_name: str, probes) -> dict:
    """The files of a case in the golden folder: ``{"exr": ..., "png": ..., "trees": {"X,Y": ...}}``."""
    return {
        "exr": f"{case_name}.exr",
        "png": f"{case_name}.png",
        "trees": {f"{x},{y}": f"{case_name}.px{x}_{y}.tree.json" for x, y in probes},
    }


TILE_PIXELS = 8192
"""A case of more samples than this (width x height x spp) is rendered as several tiles, each a task."""


def tile_count(width: int, height: int, spp: int) -> int:
    """How many bands of rows a case of this size is cut into (at most its height)."""
    return max(1, min(height, -(-width * height * spp // TILE_PIXELS)))


def tile_rows(height: int, index: int, count: int) -> range:
    """The rows of tile ``index`` of ``count``: equal bands of whole rows, top to bottom."""
    return range(index * height // count, (index + 1) * height // count)


def prepare_case(job: dict) -> dict:
    """Compile the case's scene with its variants and settings, and check its probes: the first task of a case.

    ``job`` holds ``name``, ``scene_path`` (absolute), ``scene`` (relative, for
    the metadata), ``variants``, ``settings`` (assignment.toml names) and
    ``probes``. Returns ``scene`` (the SceneIR, settings applied),
    ``settings`` (as rendered: the scene's own values where the assignment
    gives none) and ``seconds``. Raises on any problem; the batch records it
    as the case's failure.
    """
    started = time.perf_counter()
    scene, settings = _prepare(job)
    return {"scene": scene, "settings": settings, "seconds": time.perf_counter() - started}


def render_tile(prepared: dict, index: int, count: int) -> dict:
    """Render tile ``index`` of ``count`` of a prepared case: ``pixels`` ``(rows, width, 3)``, ``stats``, ``seconds``.

    The pixels are those of a whole-image render, bit for bit: tiles are whole
    rows and each row's sample jitter is seeded from (seed, row).
    """
    from whitted.tracer import build_render_scene
    from whitted.tracer.renderer import render_rows
    from whitted.tracer.tuning import one_blas_thread

    import numpy as np

    started = time.perf_counter()
    scene = build_render_scene(prepared["scene"], prepared["settings"]["precision"])
    rows = tile_rows(scene.settings.height, index, count)
    if not rows:  # more tiles were planned than the image has rows
        return {"pixels": np.zeros((0, scene.settings.width, 3), scene.dtype), "stats": {}, "seconds": 0.0}
    with one_blas_thread():
        pixels, stats = render_rows(scene, rows)
    return {"pixels": pixels, "stats": stats, "seconds": time.perf_counter() - started}


def finish_case(job: dict, prepared: dict, *tiles: dict) -> dict:
    """The case's files from its tiles (in order): the image as EXR and PNG, a snapshot per probe; the last task.

    Returns ``settings``, ``features``, ``rays`` (count per kind), ``seconds``
    (the work of all the case's tasks), ``warnings`` and ``files`` (file name
    -> bytes).
    """
    import numpy as np

    from whitted.core import trace_format
    from whitted.tracer.probe import probe_pixels
    from whitted.tracer.snapshot import snapshot
    from whitted.tracer.stats import merge_stats

    started = time.perf_counter()
    scene, settings = prepared["scene"], prepared["settings"]
    image = np.concatenate([tile["pixels"] for tile in tiles])
    if not np.all(np.isfinite(image)):
        raise ValueError(f"{int((~np.isfinite(image)).any(axis=2).sum())} pixels were not finite")
    stats: dict = {}
    for tile in tiles:
        merge_stats(stats, tile["stats"])
    names = output_names(job["name"], job["probes"])
    files = _image_files(job, image, settings, {"exr": names["exr"], "png": names["png"]})
    probes = probe_pixels(scene, [tuple(p) for p in job["probes"]], settings["precision"])
    for probe, (x, y) in zip(probes, job["probes"]):
        files[names["trees"][f"{x},{y}"]] = trace_format.dumps(snapshot(scene, [probe])).encode()
    work = prepared["seconds"] + sum(tile["seconds"] for tile in tiles) + time.perf_counter() - started
    return {
        "name": job["name"],
        "settings": settings,
        "features": list(scene.features),
        "rays": {kind: int(stats.get(kind, 0)) for kind in RAY_KINDS},
        "seconds": work,
        "warnings": list(scene.warnings),
        "files": files,
    }


def render_image(job: dict) -> dict:
    """Render one scene to one image file (``whitted render`` of several scenes).

    ``job`` holds ``name``, ``scene_path``, ``scene`` (for the metadata),
    ``variants``, ``settings`` (assignment.toml names, plus ``background`` and
    ``ambient``), ``output`` (the file name, ``.png`` or ``.exr``) and
    ``bits``. Returns ``settings``, ``rays``, ``seconds``, ``warnings`` and
    ``files`` (the one file name -> bytes).
    """
    started = time.perf_counter()
    scene, result, settings = _render(job)
    kind = Path(job["output"]).suffix.lower().lstrip(".")
    files = _image_files(job, result.image, settings, {kind: job["output"]}, bits=job.get("bits") or 8)
    return {
        "name": job["name"], "settings": settings, "rays": {kind: int(result.stats.get(kind, 0)) for kind in RAY_KINDS},
        "seconds": time.perf_counter() - started, "warnings": list(scene.warnings), "files": files,
    }


def _prepare(job: dict):
    """The job's scene compiled with its variants and settings, its probes checked; and the settings as rendered."""
    from whitted.options import settings_changes
    from whitted.scene_files import load_scene

    asked = dict(job["settings"])
    precision = asked.pop("precision", "float64")
    scene = load_scene(job["scene_path"], job["variants"] or None)
    scene = scene.with_settings(**settings_changes(**asked))
    s = scene.settings
    for x, y in job.get("probes", ()):
        if not (0 <= x < s.width and 0 <= y < s.height):
            raise ValueError(f"probe pixel ({x}, {y}) is outside the {s.width}x{s.height} image")
    settings = {
        "width": s.width, "height": s.height, "spp": s.samples_per_pixel, "depth": s.max_depth,
        "precision": precision, "shadow_rule": s.shadow_rule, "seed": s.seed, "texture_filter": s.texture_filter,
    }
    return scene, settings


def _render(job: dict):
    """Compile the job's scene and render it whole in this process."""
    from whitted.tracer import render

    scene, settings = _prepare(job)
    result = render(scene, precision=settings["precision"], workers=1, progress=False)
    if result.warnings:
        raise ValueError("; ".join(result.warnings))
    return scene, result, settings


def _image_files(job: dict, image, settings: dict, names: dict, bits: int = 8) -> dict[str, bytes]:
    """The image encoded as each of ``names`` (``{"exr": file name, "png": file name}``), as bytes."""
    from whitted.core.image_io import write_image

    # Nothing in the files may vary between runs or machines: the scene is named by
    # its path as given (and write_image leaves out the time of writing).
    metadata = {"ImageDescription": job["scene"], "whitted:settings": settings}
    files = {}
    with tempfile.TemporaryDirectory(prefix="whitted-case-") as folder:
        for kind, name in names.items():
            path = write_image(Path(folder) / f"image.{kind}", image, bits=bits if kind == "png" else 8, metadata=metadata)
            files[name] = path.read_bytes()
    return files
