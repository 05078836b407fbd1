"""One case rendered, as a task on a Dask worker: its image files and probe snapshots as bytes.

The worker compiles the case's scene itself (the assignment folder must be
readable at the same path on every worker), renders it with one process and
traces its probe pixels with the renderer's own code. It writes nothing: the
files come back as bytes, and only the process that runs the batch writes the
golden folder, atomically. So a cluster needs a shared file system for the
assignment, not for the goldens.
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


def render_case(job: dict) -> dict:
    """Render one case; ``job`` is made by :func:`whitted.batch.golden.plan`.

    ``job`` holds ``name``, ``scene_path`` (absolute), ``scene`` (relative, for
    the metadata), ``variants``, ``settings`` (assignment.toml names) and
    ``probes``. Returns ``settings`` (as rendered: the scene's own values where
    the assignment gives none), ``features``, ``rays`` (count per kind),
    ``seconds``, ``warnings`` and ``files`` (file name -> bytes). Raises on
    any problem; the batch records it as the case's failure.
    """
    from whitted.core import trace_format
    from whitted.tracer.probe import probe_pixels
    from whitted.tracer.snapshot import snapshot

    started = time.perf_counter()
    scene, result, settings = _render(job)
    names = output_names(job["name"], job["probes"])
    files = _image_files(job, result.image, settings, {"exr": names["exr"], "png": names["png"]})
    probes = probe_pixels(scene, [tuple(p) for p in job["probes"]], settings["precision"])
    for probe, (x, y) in zip(probes, job["probes"]):
        files[names["trees"][f"{x},{y}"]] = trace_format.dumps(snapshot(scene, [probe])).encode()
    return {
        "name": job["name"],
        "settings": settings,
        "features": list(scene.features),
        "rays": {kind: int(result.stats.get(kind, 0)) for kind in RAY_KINDS},
        "seconds": time.perf_counter() - started,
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


def _render(job: dict):
    """Compile the job's scene with its variants and settings and render it in this process."""
    from whitted.options import settings_changes
    from whitted.scene_files import load_scene
    from whitted.tracer import render

    asked = dict(job["settings"])
    precision = asked.pop("precision", "float64")
    scene = load_scene(job["scene_path"], job["variants"] or None)
    scene = scene.with_settings(**settings_changes(**asked))
    s = scene.settings
    for x, y in job.get("probes", ()):
        if not (0 <= x < s.width and 0 <= y < s.height):
            raise ValueError(f"probe pixel ({x}, {y}) is outside the {s.width}x{s.height} image")
    result = render(scene, precision=precision, workers=1, progress=False)
    if result.warnings:
        raise ValueError("; ".join(result.warnings))
    settings = {
        "width": s.width, "height": s.height, "spp": s.samples_per_pixel, "depth": s.max_depth,
        "precision": precision, "shadow_rule": s.shadow_rule, "seed": s.seed, "texture_filter": s.texture_filter,
    }
    return scene, result, settings


def _image_files(job: dict, image, settings: dict, names: dict, bits: int = 8) -> dict[str, bytes]:
    """The image encoded as each of ``names`` (``{"exr": file name, "png": file name}``), as bytes."""
    from whitted.core.image_io import write_image

    # Nothing in the files may vary between runs or machines: the scene is named by
    # its path as given, and OpenImageIO's DateTime tag (the time of writing, in EXR
    # files) is left out.
    metadata = {"ImageDescription": job["scene"], "whitted:settings": settings, "DateTime": ""}
    files = {}
    with tempfile.TemporaryDirectory(prefix="whitted-case-") as folder:
        for kind, name in names.items():
            path = write_image(Path(folder) / f"image.{kind}", image, bits=bits if kind == "png" else 8, metadata=metadata)
            files[name] = path.read_bytes()
    return files
