"""Several scenes rendered to image files through the Dask scheduler of a golden batch (``whitted render A B ...``)."""

from __future__ import annotations

import uuid
from dataclasses import dataclass
from pathlib import Path

from whitted.core.diagnostics import error_text
from whitted.core.files import write_bytes_atomically

from .golden import Outcome
from .worker import render_image


@dataclass(frozen=True)
class ImageJob:
    """One scene to render: ``name`` (the output file's stem), its file, variants and settings (assignment.toml names)."""

    name: str
    scene_path: Path
    variants: dict
    settings: dict


def render_images(
    jobs: list[ImageJob], folder: Path, *, suffix: str = ".png", bits: int = 8, workers: int | None = None,
    scheduler: str | None = None, progress: bool = True, connect_timeout: float | None = None, check_versions: bool = True,
) -> list[Outcome]:
    """Render every job into ``folder/NAME{suffix}`` (written atomically), one Dask task each; one outcome per job.

    A job that fails is an outcome with ``status = "failed"``; the others are still written. ``scheduler``,
    ``connect_timeout`` and ``check_versions`` as for :func:`whitted.batch.golden.build_goldens`.
    """
    from .scheduler import dask_client, finished, usable_cores

    outcomes: dict[str, Outcome] = {}
    cluster = {"connect_timeout": connect_timeout, "check_versions": check_versions}
    with dask_client(min(workers or usable_cores(), len(jobs)), scheduler, **cluster) as client:
        futures, by_key = [], {}
        for job in jobs:
            task = {
                "name": job.name, "scene_path": str(job.scene_path.resolve()), "scene": str(job.scene_path),
                "variants": job.variants, "settings": job.settings, "output": f"{job.name}{suffix}", "bits": bits,
            }
            future = client.submit(render_image, task, key=f"render-{job.name}-{uuid.uuid4().hex}", pure=False, retries=0)
            futures.append(future)
            by_key[future.key] = job
        for job, result, error in finished(futures, by_key, desc="render", unit="scene", progress=progress):
            if error is not None:
                outcomes[job.name] = Outcome(job.name, "failed", error=error_text(error))
                continue
            for name, data in result["files"].items():
                write_bytes_atomically(folder / name, data)
            outcomes[job.name] = Outcome(
                job.name, "rendered", seconds=result["seconds"], rays=sum(result["rays"].values()),
                size=sum(len(d) for d in result["files"].values()),
            )
    return [outcomes[job.name] for job in jobs]
