"""The golden folder's manifest: the contract between ``whitted golden``, which writes it, and its readers
(the grader, ``whitted autograder``, ``whitted handout``), declared once.

``manifest.json`` (format ``whitted-golden``, version 1) is the last file of
a golden folder to be written; beside it, per case, ``<case>.exr``,
``<case>.png`` and one ``<case>.px<X>_<Y>.tree.json`` per probe
(docs/grading.md, *The golden folder*). Its keys:

* ``format``, ``version``, ``generator`` (``"whitted <version>"``);
* ``assignment``: ``{"title", "sha256"}`` of ``assignment.toml``;
* ``rubric``: the ``[rubric]`` table of the assignment (may be empty);
* ``environment``: the versions of Python and of the packages that rendered;
* ``cases``: one record per case, in the assignment's order, with ``name``,
  ``scene``, ``variants``, ``points``, ``settings`` (as rendered),
  ``assigned_settings``, ``features``, ``probes`` (``[x, y]`` pairs),
  ``inputs`` (the scene files and their digests), ``outputs`` (``exr``,
  ``png`` and ``trees``, keyed ``"x,y"``: plain file names inside the
  folder), ``sha256`` (per output file) and ``status``: ``"ok"``, or
  ``"failed"`` with ``error`` (such a case keeps its points in the maximum).

This module knows the file and its checks, nothing of rendering or grading.
"""

from __future__ import annotations

import json
import re
from pathlib import Path

from .files import read_versioned_json

FILE_NAME = "manifest.json"
FORMAT = "whitted-golden"
VERSION = 1
CASE_NAME = re.compile(r"^[a-z0-9_-]+$")
"""What a case name may be: it names the golden's and the students' files."""
PLAIN_NAME = re.compile(r"^[A-Za-z0-9_.,-]+$")
"""What an output file name may be: a plain name inside the golden folder (no separator, no ``..``)."""


class ManifestError(ValueError):
    """A manifest that cannot be read as version :data:`VERSION`; the message names the file and the problem."""


def manifest_path(folder: str | Path) -> Path:
    """Where the manifest of the golden folder ``folder`` is."""
    return Path(folder) / FILE_NAME


def is_golden_folder(folder: str | Path) -> bool:
    """Whether ``folder`` holds a manifest (it may still be unreadable: :func:`read_manifest` says why)."""
    return manifest_path(folder).is_file()


def manifest_document(*, generator: str, assignment: dict, rubric: dict, environment: dict, cases: list[dict]) -> dict:
    """The manifest of a golden folder, keys in the documented order."""
    return {
        "format": FORMAT, "version": VERSION, "generator": generator, "assignment": assignment,
        "rubric": rubric, "environment": environment, "cases": cases,
    }


def dumps(manifest: dict) -> str:
    """The manifest's text: indented JSON, keys in their order, a final newline."""
    return json.dumps(manifest, indent=2, sort_keys=False) + "\n"


def read_manifest(folder: str | Path) -> dict:
    """The manifest of ``folder``, checked for its format, its version and a list of cases."""
    path = manifest_path(folder)
    manifest = read_versioned_json(path, format=FORMAT, version=VERSION, error=ManifestError,
                                   names=("the golden manifest", "a golden manifest", "golden manifest"))
    if not isinstance(manifest.get("cases"), list):
        raise ManifestError(f"{path}: 'cases' must be a list")
    return manifest


def read_manifest_or_none(folder: str | Path) -> dict | None:
    """The manifest of ``folder`` if it reads as this version, else None (a rerun's view of an old folder)."""
    try:
        return read_manifest(folder)
    except ManifestError:
        return None


def plain_file_name(name, where: str) -> str:
    """``name`` if it is a plain file name inside the folder (:data:`PLAIN_NAME`, no leading dot, no ``..``)."""
    if not isinstance(name, str) or not PLAIN_NAME.match(name) or name.startswith(".") or ".." in name:
        raise ManifestError(f"{where}: output file names must be plain names inside the golden folder, got {name!r}")
    return name
