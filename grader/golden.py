"""Reading a golden folder (``whitted golden``'s output): the manifest, each case's image and probe trees.

The layout is the contract of docs/grading.md ("The golden folder"), and the
manifest's keys and checks are declared in :mod:`whitted.core.golden_manifest`:
it lists the cases, each with its points, features, probes and output file
names (plain names inside the folder). A case whose status is not ``ok`` (its golden failed) cannot be
graded: it keeps its points in the maximum, scores 0 for everyone and is shown
as failed, with the reason, so that a broken golden is never silently dropped.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from functools import lru_cache
from pathlib import Path

import numpy as np

from whitted.core import golden_manifest
from whitted.core.golden_manifest import CASE_NAME, ManifestError, manifest_path

from .image_metrics import Reference, normalise, reference


class GoldenError(ManifestError):
    """A golden folder that cannot be graded against; the message names the file and the problem."""


@dataclass(frozen=True)
class GoldenCase:
    """One case of the goldens: ``image`` linear RGB ``(H, W, 3)`` float32, ``trees`` per probe ``(x, y)``,
    ``reference`` the image as every comparison needs it (computed once, when the folder is read)."""

    name: str
    points: float
    features: tuple[str, ...]
    probes: tuple[tuple[int, int], ...]
    image: np.ndarray
    trees: dict
    reference: Reference


@dataclass(frozen=True)
class Golden:
    """A golden folder: its cases that can be graded, the failed ones (``(name, reason, points)``), the manifest's
    rubric table, and ``order``, every case's name in the manifest's order."""

    folder: Path
    cases: tuple[GoldenCase, ...]
    skipped: tuple[tuple[str, str, float], ...]
    rubric: dict
    fingerprint: str = field(default="")
    order: tuple[str, ...] = ()

    @property
    def max_points(self) -> float:
        """Every case's points, failed ones included: a failed golden does not shrink the maximum."""
        return float(sum(case.points for case in self.cases) + sum(points for _, _, points in self.skipped))


def read_manifest(folder: str | Path) -> dict:
    """The manifest of ``folder``, checked for format, version and a list of cases (:mod:`whitted.core.golden_manifest`)."""
    try:
        return golden_manifest.read_manifest(folder)
    except ManifestError as exc:
        raise GoldenError(str(exc)) from None


@lru_cache(maxsize=4)
def _load_golden_cached(folder: str, stamp: tuple) -> Golden:
    return _load_golden(Path(folder))


def load_golden(folder: str | Path) -> Golden:
    """The golden folder, read once per process (again when its manifest changes)."""
    folder = Path(folder).resolve()
    manifest = manifest_path(folder)
    try:
        stat = manifest.stat()
    except OSError as exc:
        raise GoldenError(f"{manifest}: cannot read the golden manifest: {exc.strerror or exc}") from None
    return _load_golden_cached(str(folder), (stat.st_mtime_ns, stat.st_size))


def _load_golden(folder: Path) -> Golden:
    from whitted.core import trace_format
    from whitted.core.image_io import read_image

    manifest = read_manifest(folder)
    cases, skipped, order = [], [], []
    for index, entry in enumerate(manifest["cases"]):
        where = f"{manifest_path(folder)}: cases[{index}]"
        name = entry.get("name") if isinstance(entry, dict) else None
        if not isinstance(name, str) or not CASE_NAME.match(name):
            raise GoldenError(f"{where}: a case name must match [a-z0-9_-]+, got {name!r}")
        order.append(name)
        points = entry.get("points", 1)
        if isinstance(points, bool) or not isinstance(points, (int, float)) or not points >= 0:
            raise GoldenError(f"{where}: points must be a number >= 0, got {points!r}")
        if entry.get("status", "ok") != "ok":
            reason = (f"the golden of case {name} failed ({entry.get('error', 'no reason given')}): it cannot be graded and "
                      f"scores 0 of {float(points):g} until the goldens are rebuilt")
            skipped.append((name, reason, float(points)))
            continue
        outputs = entry.get("outputs") or {}
        exr = _plain(outputs.get("exr"), where)
        try:
            pixels, _ = read_image(folder / exr)
        except OSError as exc:
            raise GoldenError(f"{where}: the golden image {exr}: {exc}") from None
        if pixels.ndim != 3 or pixels.shape[2] < 3:
            raise GoldenError(f"{where}: the golden image {exr} is not RGB (shape {pixels.shape})")
        try:
            probes = tuple((int(x), int(y)) for x, y in entry.get("probes", []))
        except (TypeError, ValueError):
            raise GoldenError(f"{where}: probes must be [x, y] pairs, got {entry.get('probes')!r}") from None
        tree_files = outputs.get("trees") or {}
        trees = {}
        for x, y in probes:
            tree_file = _plain(tree_files.get(f"{x},{y}"), where)
            try:
                trees[(x, y)] = trace_format.load(folder / tree_file)
            except trace_format.TraceFormatError as exc:
                raise GoldenError(f"{where}: the golden tree of probe ({x}, {y}): {exc}") from None
        image = pixels[:, :, :3]
        golden_reference = reference(normalise(image, linear=True))
        cases.append(GoldenCase(name, float(points), tuple(entry.get("features", ())), probes, image, trees, golden_reference))
    rubric = manifest.get("rubric") or {}
    fingerprint = hashlib.sha256(manifest_path(folder).read_bytes()).hexdigest()
    return Golden(folder, tuple(cases), tuple(skipped), rubric, fingerprint, tuple(order))


def _plain(name, where: str) -> str:
    try:
        return golden_manifest.plain_file_name(name, where)
    except ManifestError as exc:
        raise GoldenError(str(exc)) from None
