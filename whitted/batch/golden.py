"""Golden folders: every case of an assignment rendered on Dask, resumably, into files the grader reads.

The folder's layout is the contract with the grader (``docs/assignments.md``):
per case ``<case>.exr``, ``<case>.png`` and ``<case>.px<X>_<Y>.tree.json`` per
probe, and ``manifest.json``, written last. Every file is written atomically
by this process (the workers return bytes). A finished case is recorded at
once in ``.partial/<case>.json``, so a batch stopped at any point resumes; a
rerun renders only the cases whose scene files, settings, probes or whitted
version changed, or whose outputs are missing or altered, and says why.
Outputs are byte-identical for any number of workers and across runs.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import json
import platform
import re
import shutil
import time
import uuid
from dataclasses import dataclass, field
from pathlib import Path

from whitted.core.version import __version__

from whitted.core.diagnostics import error_text
from whitted.core.files import write_bytes_atomically
from whitted.core.golden_manifest import FILE_NAME as MANIFEST
from whitted.core.golden_manifest import dumps, manifest_document, read_manifest_or_none

from .assignment import Assignment, AssignmentError, Case
from .worker import finish_case, import_worker_modules, output_names, prepare_case, render_tile, tile_count

PARTIAL = ".partial"
GENERATOR = f"whitted {__version__}"
# atomic_path's temporary files: ".<stem>.<random><suffix>" beside the file.
_TEMPORARY = re.compile(r"^\..+\.(exr|png|json)$")


@dataclass
class Outcome:
    """What happened to one case: ``status`` is ``rendered``, ``reused`` or ``failed``."""

    name: str
    status: str
    reason: str = ""
    seconds: float = 0.0
    rays: int = 0
    size: int = 0
    error: str = ""


@dataclass
class GoldenReport:
    folder: Path
    outcomes: list[Outcome] = field(default_factory=list)
    removed: list[str] = field(default_factory=list)
    seconds: float = 0.0  # the whole batch
    startup_seconds: float = 0.0  # connecting to (or starting) the cluster, and the workers' imports
    render_seconds: float = 0.0  # from the first case sent to the last case written

    @property
    def failed(self) -> list[Outcome]:
        return [o for o in self.outcomes if o.status == "failed"]


def environment() -> dict:
    """Versions of whitted and of what its outputs depend on."""
    versions = {"whitted": __version__, "python": platform.python_version()}
    for name in ("numpy", "usd-core", "OpenImageIO", "dask", "distributed"):
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def sha256_file(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def case_inputs(assignment: Assignment, case: Case) -> dict[str, str]:
    """``{path in the folder: sha256}`` of every layer and texture the case's scene composes.

    Raises ``ValueError`` for a file outside the assignment folder.
    """
    from whitted.compiler.inputs import composed_files

    root = assignment.folder.resolve()
    inputs = {}
    for path in composed_files(assignment.scene_path(case), case.variants or None):
        if not path.is_relative_to(root):
            raise ValueError(f"{case.scene} uses {path}, which is outside the assignment folder {root}; copy it into the "
                             "folder (students receive only what is inside it)")
        inputs[path.relative_to(root).as_posix()] = sha256_file(path)
    return inputs


def _job(assignment: Assignment, case: Case, inputs: dict) -> dict:
    return {
        "name": case.name, "scene_path": str(assignment.scene_path(case).resolve()), "scene": case.scene,
        "variants": case.variants, "settings": case.settings, "probes": [list(p) for p in case.probes],
        "inputs": inputs,
    }


def why_render(job: dict, previous: dict | None, folder: Path) -> str:
    """Why ``job`` must be rendered again given its ``previous`` record, or ``""`` when its outputs stand."""
    if previous is None:
        return "new case"
    if previous.get("status") != "ok":
        return "it failed last time"
    if previous.get("generator") != GENERATOR:
        return f"whitted changed ({previous.get('generator')} -> {GENERATOR})"
    if previous.get("scene") != job["scene"] or previous.get("variants") != job["variants"]:
        return "its scene or variant selection changed"
    old_inputs = previous.get("inputs", {})
    changed = sorted(k for k in set(old_inputs) | set(job["inputs"]) if old_inputs.get(k) != job["inputs"].get(k))
    if changed:
        return f"inputs changed: {', '.join(changed)}"
    old_settings = previous.get("assigned_settings", {})
    changed = sorted(k for k in set(old_settings) | set(job["settings"]) if old_settings.get(k) != job["settings"].get(k))
    if changed:
        return "settings changed: " + ", ".join(f"{k} {old_settings.get(k)!r} -> {job['settings'].get(k)!r}" for k in changed)
    if previous.get("probes") != job["probes"]:
        return "probes changed"
    for name, digest in previous.get("sha256", {}).items():
        path = folder / name
        if not path.is_file():
            return f"{name} is missing"
        if sha256_file(path) != digest:
            return f"{name} was altered"
    return ""


def _read_json(path: Path) -> dict | None:
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None


def previous_records(folder: Path) -> dict[str, dict]:
    """Each case's last record: the manifest's, overridden by those of a batch that did not finish."""
    records: dict[str, dict] = {}
    manifest = read_manifest_or_none(folder)
    for entry in manifest["cases"] if manifest else []:
        if isinstance(entry, dict):
            records[entry.get("name")] = {**entry, "generator": manifest.get("generator")}
    for path in sorted((folder / PARTIAL).glob("*.json")):
        if path.name.startswith("."):  # a record being written when the batch stopped
            continue
        record = _read_json(path)
        if record and "name" in record:
            records[record["name"]] = record
    return records


def _entry(case: Case, job: dict, result: dict | None, error: str = "") -> dict:
    """The manifest's record of a case (the golden-folder contract), plus ``assigned_settings``."""
    entry = {"name": case.name, "scene": case.scene, "variants": case.variants, "points": case.points}
    if result is None:
        entry.update(settings=None, assigned_settings=case.settings, probes=job["probes"], inputs=job.get("inputs", {}),
                     status="failed", error=error)
        return entry
    names = output_names(case.name, case.probes)
    entry.update(
        settings=result["settings"], assigned_settings=case.settings, features=result["features"], probes=job["probes"],
        inputs=job["inputs"], outputs=names,
        sha256={name: hashlib.sha256(data).hexdigest() for name, data in sorted(result["files"].items())},
        status="ok",
    )
    return entry


def build_goldens(
    assignment_folder: str | Path, golden_folder: str | Path, *, workers: int | None = None,
    scheduler: str | None = None, progress: bool = True, say=print, strict: bool = False,
    inside_assignment: bool = False, checked=None, connect_timeout: float | None = None, check_versions: bool = True,
) -> GoldenReport:
    """Render every case of the assignment into ``golden_folder``; see the module's docstring.

    The assignment is checked first, every case (:func:`whitted.batch.check.check_assignment`;
    ``checked`` is that check when the caller has made it): nothing is rendered while it
    finds a problem, or with ``strict`` a warning. ``workers`` processes of a LocalCluster
    on 127.0.0.1 (default: the usable cores), or the cluster of the Dask ``scheduler`` at
    ``tcp://HOST:PORT`` (waited for ``connect_timeout`` seconds, default 30, its workers'
    versions checked unless ``check_versions`` is false: :func:`whitted.batch.scheduler.connect`).
    ``say`` receives one line per case rendered again and why. ``golden_folder`` inside the
    assignment folder (which students receive) is refused unless ``inside_assignment``.
    Raises :class:`whitted.batch.assignment.AssignmentError` for a bad assignment, before any
    file is written, and :class:`whitted.batch.scheduler.ClusterError` for a cluster that
    cannot be used; a case that fails while rendering is recorded as failed and the others
    go on. A run that fails before writing anything leaves no folder behind.
    """
    from .check import check_assignment

    started = time.perf_counter()
    checked = checked if checked is not None else check_assignment(assignment_folder, coverage=False)
    problems = checked.all_problems(strict)
    assignment = checked.assignment
    folder = Path(golden_folder)
    if assignment is not None and folder.resolve().is_relative_to(assignment.folder.resolve()) and not inside_assignment:
        problems.append(
            f"{folder}: the golden folder would be inside the assignment folder {assignment.folder}, which students "
            "receive: the goldens are the answers. Give -o a folder outside it (or --inside-assignment if you mean it)"
        )
    if problems:
        raise AssignmentError(problems)
    created = not folder.exists()
    try:
        cluster = {"connect_timeout": connect_timeout, "check_versions": check_versions}
        return _build(assignment, folder, workers, scheduler, progress, say, started, cluster)
    except BaseException:
        _remove_if_empty(folder, created)
        raise


def _remove_if_empty(folder: Path, created: bool) -> None:
    """A golden folder this run created and wrote nothing into (a failure before the first case) is removed."""
    if not created or not folder.is_dir():
        return
    partial = folder / PARTIAL
    if partial.is_dir() and not any(partial.iterdir()):
        partial.rmdir()
    if not any(folder.iterdir()):
        folder.rmdir()


def _build(assignment: Assignment, folder: Path, workers, scheduler, progress, say, started: float, cluster: dict) -> GoldenReport:
    folder.mkdir(parents=True, exist_ok=True)
    for leftover in folder.iterdir():  # the temporary files of a batch that was killed
        if leftover.is_file() and _TEMPORARY.match(leftover.name):
            leftover.unlink()
    previous = previous_records(folder)
    report = GoldenReport(folder)
    entries: dict[str, dict] = {}
    jobs: dict[str, dict] = {}
    to_render: list[Case] = []
    for case in assignment.cases:
        try:
            job = _job(assignment, case, case_inputs(assignment, case))
        except Exception as exc:  # noqa: BLE001 - one bad case is reported in its own row
            jobs[case.name] = _job(assignment, case, {})
            entries[case.name] = _entry(case, jobs[case.name], None, error_text(exc))
            report.outcomes.append(Outcome(case.name, "failed", error=error_text(exc)))
            continue
        jobs[case.name] = job
        reason = why_render(job, previous.get(case.name), folder)
        if reason:
            say(f"{case.name}: rendering ({reason})")
            to_render.append(case)
        else:
            old = previous[case.name]
            entries[case.name] = {k: v for k, v in old.items() if k != "generator"} | {"points": case.points}
            size = sum((folder / n).stat().st_size for n in old.get("sha256", {}))
            report.outcomes.append(Outcome(case.name, "reused", "unchanged", size=size))
    if to_render:
        _render_cases(assignment, to_render, jobs, entries, report, folder, workers, scheduler, progress, cluster)
    order = {case.name: i for i, case in enumerate(assignment.cases)}
    report.outcomes.sort(key=lambda o: order[o.name])
    manifest = manifest_document(
        generator=GENERATOR, assignment={"title": assignment.title, "sha256": assignment.sha256},
        rubric=assignment.rubric, environment=environment(), cases=[entries[case.name] for case in assignment.cases],
    )
    # The files of cases that are gone go before the new manifest is written: stopped in
    # between, the old manifest still names them, so the next run removes them again.
    kept = {MANIFEST} | {name for entry in entries.values() for name in entry.get("sha256", {})}
    stale = {name for record in previous.values() for name in record.get("sha256", {})} - kept
    for name in sorted(stale):
        if Path(name).name == name and (folder / name).is_file():
            (folder / name).unlink()
            report.removed.append(name)
    write_bytes_atomically(folder / MANIFEST, dumps(manifest).encode())
    shutil.rmtree(folder / PARTIAL, ignore_errors=True)
    report.seconds = time.perf_counter() - started
    return report


def _render_cases(assignment, cases, jobs, entries, report, folder, workers, scheduler, progress, cluster) -> None:

    from .scheduler import dask_client, finished, usable_cores

    by_key = {}
    started = time.perf_counter()
    tasks = sum(planned_tiles(case.settings) for case in cases)  # no more workers than there are tiles
    with dask_client(min(workers or usable_cores(), tasks), scheduler, **cluster) as client:
        client.run(import_worker_modules)  # on every worker at once, not in the first case of each
        report.startup_seconds = time.perf_counter() - started
        started = time.perf_counter()
        futures = []
        for case in cases:
            job = {k: v for k, v in jobs[case.name].items() if k != "inputs"}
            futures.append(_submit_case(client, job, case))
            by_key[futures[-1].key] = case
        for case, result, error in finished(futures, by_key, desc="golden", unit="case", progress=progress):
            if error is not None:
                entries[case.name] = _entry(case, jobs[case.name], None, error_text(error))
                report.outcomes.append(Outcome(case.name, "failed", error=error_text(error)))
                continue
            for name, data in result["files"].items():
                write_bytes_atomically(folder / name, data)
            entry = _entry(case, jobs[case.name], result)
            write_bytes_atomically(folder / PARTIAL / f"{case.name}.json", dumps({**entry, "generator": GENERATOR}).encode())
            entries[case.name] = entry
            report.outcomes.append(Outcome(
                case.name, "rendered", seconds=result["seconds"], rays=sum(result["rays"].values()),
                size=sum(len(d) for d in result["files"].values()),
            ))
        report.render_seconds = time.perf_counter() - started


def planned_tiles(settings: dict) -> int:
    """The tiles of a case, planned before its scene is compiled: from its assigned size (else 640x480, 1 spp)."""
    width, height = settings.get("width"), settings.get("height")
    if width is None and height is None:
        width, height = 640, 480
    width = width or max(1, height * 4 // 3)
    height = height or max(1, width * 3 // 4)
    return tile_count(width, height, settings.get("spp", 1))


def _submit_case(client, job: dict, case: Case):
    """A case's task graph: compile, render each tile (on any worker), assemble and encode; the last task's future."""
    tag = f"{case.name}-{uuid.uuid4().hex}"
    prepared = client.submit(prepare_case, job, key=f"golden-prepare-{tag}", pure=False, retries=0)
    count = planned_tiles(case.settings)
    tiles = [
        client.submit(render_tile, prepared, index, count, key=f"golden-tile-{index}-{tag}", pure=False, retries=0)
        for index in range(count)
    ]
    return client.submit(finish_case, job, prepared, *tiles, key=f"golden-case-{tag}", pure=False, retries=0)


def summary_table(report: GoldenReport) -> str:
    """The end-of-batch table: case, status, time, rays, output size."""
    rows = [("case", "status", "time (s)", "rays", "output")]
    for o in report.outcomes:
        rows.append((o.name, o.status, f"{o.seconds:.2f}" if o.status == "rendered" else "-",
                     f"{o.rays:,}" if o.status == "rendered" else "-", _size(o.size) if o.status != "failed" else "-"))
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    lines = ["  ".join(cell.ljust(w) if i < 2 else cell.rjust(w) for i, (cell, w) in enumerate(zip(row, widths))) for row in rows]
    lines.insert(1, "  ".join("-" * w for w in widths))
    rendered = sum(o.status == "rendered" for o in report.outcomes)
    reused = sum(o.status == "reused" for o in report.outcomes)
    lines.append(f"{rendered} rendered, {reused} reused, {len(report.failed)} failed in {report.seconds:.1f} s -> {report.folder}")
    return "\n".join(lines)


def _size(size: int) -> str:
    return f"{size / 1024:.1f} KiB" if size < 1024**2 else f"{size / 1024**2:.2f} MiB"


__all__ = ["GoldenReport", "Outcome", "build_goldens", "summary_table", "why_render", "environment", "MANIFEST"]
