"""Gradescope's autograder zip for a golden folder: ``whitted autograder GOLDEN -o autograder.zip``.

Gradescope unpacks the zip into ``/autograder/source`` of an Ubuntu image,
runs its ``setup.sh`` once, as root, when it builds the image, and its
``run_autograder`` for every submission, which must write
``/autograder/results/results.json``. The zip holds, at its top level:

* ``setup.sh``: finds or installs Python 3.11 or newer, makes a virtual
  environment in ``/autograder/whitted-venv`` and installs into it the whitted
  wheel shipped beside it (whitted is not on PyPI), with its dependencies from
  PyPI at the versions of ``constraints.txt``; it checks the golden manifest's
  SHA-256 and the installed whitted's version;
* ``run_autograder``: ``whitted grade --gradescope`` (docs/grading.md);
* the wheel, ``whitted-<version>-py3-none-any.whl``: built from whitted's
  source when this whitted runs from its source tree (an editable install),
  else its installed files packed again, or the wheel or source tree
  ``whitted_source`` names; it must be the version that made the goldens;
* ``constraints.txt``: every distribution whitted needs, pinned at the version
  installed here;
* ``golden/``: the golden folder's files (the manifest and the files it
  names, each checked against its SHA-256), so the grader finds them in
  ``/autograder/source/golden``;
* ``rubric.toml`` when a rubric file is given, and ``autograder.json``, what the
  zip holds (versions, the manifest's SHA-256, the cases).

A golden folder with a failed case, an unfinished run, a missing or altered
file, or made by another whitted version is refused (:class:`AutograderError`,
one line). The zip is written atomically, its entries in a fixed order with
fixed times, so the same inputs give the same bytes.
"""

from __future__ import annotations

import base64
import csv
import email.parser
import hashlib
import importlib.metadata
import io
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile
import tomllib
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

from whitted.core.golden_manifest import FILE_NAME as MANIFEST
from whitted.core.golden_manifest import is_golden_folder, manifest_path
from whitted.core.version import __version__

FORMAT, VERSION = "whitted-autograder", 1
ROOT_VARIABLE = "WHITTED_AUTOGRADER_ROOT"
"""The environment variable that moves ``/autograder`` elsewhere (a test, a trial run on a laptop)."""
VENV = "whitted-venv"
"""The virtual environment ``setup.sh`` makes, inside the autograder root."""
GOLDEN = "golden"
RUBRIC = "rubric.toml"
CONSTRAINTS = "constraints.txt"
METADATA = "autograder.json"
ZIP_TIME = (1980, 1, 1, 0, 0, 0)
_PLAIN = re.compile(r"^[A-Za-z0-9_.,-]+$")
_WHEEL_NAME = re.compile(r"^whitted-(?P<version>[^-]+)-[^-]+-[^-]+-[^-]+\.whl$")


class AutograderError(Exception):
    """An input the autograder zip cannot be made from; the message is one line naming the file and the problem."""


@dataclass
class Bundle:
    """What :func:`build_autograder` wrote."""

    path: Path
    whitted_version: str
    wheel: str
    wheel_origin: str
    manifest_sha256: str
    cases: list[str]
    points: float
    size: int = 0
    notes: list[str] = field(default_factory=list)


# --------------------------------------------------------------------------- the golden folder


def golden_files(folder: Path) -> tuple[dict, list[str]]:
    """``(manifest, file names)`` of a golden folder that students can be graded against, or :class:`AutograderError`.

    Every case must be ``ok``; the names are ``manifest.json`` and every output
    the manifest names, each present and matching its recorded SHA-256.
    """
    from whitted.grader.golden import GoldenError, load_golden, read_manifest

    if not folder.is_dir():
        raise AutograderError(f"{folder}: not a folder (give the golden folder that whitted golden wrote)")
    if not is_golden_folder(folder):
        raise AutograderError(f"{folder}: no manifest.json: not a golden folder, or whitted golden has not finished it")
    if (folder / ".partial").exists():
        raise AutograderError(f"{folder}: a run of whitted golden did not finish (.partial is there): run it again to the end")
    try:
        manifest = read_manifest(folder)
    except GoldenError as exc:
        raise AutograderError(str(exc)) from None
    where = manifest_path(folder)
    cases = manifest["cases"]
    if not cases:
        raise AutograderError(f"{where}: no cases")
    failed = [c for c in cases if not isinstance(c, dict) or c.get("status", "ok") != "ok"]
    if failed:
        first = failed[0] if isinstance(failed[0], dict) else {}
        names = ", ".join(str(c.get("name") if isinstance(c, dict) else c) for c in failed)
        raise AutograderError(
            f"{where}: {len(failed)} case(s) failed ({names}; {first.get('name')}: {first.get('error', 'no reason given')}): "
            "every case must be graded; fix them and run whitted golden again"
        )
    names = [MANIFEST]
    for case in cases:
        outputs = case.get("outputs") or {}
        digests = case.get("sha256") or {}
        listed = [outputs.get("exr"), outputs.get("png"), *(outputs.get("trees") or {}).values(), *digests]
        for name in listed:
            if name is None or name in names:
                continue
            if not isinstance(name, str) or not _PLAIN.match(name) or name.startswith(".") or ".." in name:
                raise AutograderError(f"{where}: case {case.get('name')}: {name!r} is not a plain file name in the folder")
            path = folder / name
            if not path.is_file():
                raise AutograderError(f"{path}: missing (case {case.get('name')}); run whitted golden again")
            if name in digests and hashlib.sha256(path.read_bytes()).hexdigest() != digests[name]:
                raise AutograderError(f"{path}: altered since whitted golden wrote it (its SHA-256 differs from the manifest's)")
            names.append(name)
    try:
        load_golden(folder)  # what the grader will read: images and trees
    except GoldenError as exc:
        raise AutograderError(str(exc)) from None
    return manifest, names


def golden_version(manifest: dict) -> str | None:
    """The whitted version that made the goldens: the manifest's ``environment``, else its ``generator``."""
    version = (manifest.get("environment") or {}).get("whitted")
    if not version and str(manifest.get("generator", "")).startswith("whitted "):
        version = manifest["generator"].split(" ", 1)[1]
    return version or None


# --------------------------------------------------------------------------- the wheel


def wheel_version(path: Path) -> str:
    """The version in a whitted wheel's metadata, or :class:`AutograderError`."""
    try:
        with zipfile.ZipFile(path) as archive:
            metadata = [n for n in archive.namelist() if re.fullmatch(r"[^/]+\.dist-info/METADATA", n)]
            if len(metadata) != 1:
                raise AutograderError(f"{path}: not a wheel (no single .dist-info/METADATA)")
            headers = email.parser.Parser().parsestr(archive.read(metadata[0]).decode("utf-8"), headersonly=True)
    except (OSError, zipfile.BadZipFile) as exc:
        raise AutograderError(f"{path}: not a wheel ({exc})") from None
    if (headers.get("Name") or "").lower() != "whitted":
        raise AutograderError(f"{path}: a wheel of {headers.get('Name')!r}, not of whitted")
    return headers.get("Version") or ""


def whitted_wheel(source: Path | None, workdir: Path) -> tuple[Path, str]:
    """``(wheel, where it came from)``: of ``source`` (a wheel or a source tree), else of the running whitted."""
    if source is not None:
        if source.is_file() and source.suffix == ".whl":
            if not _WHEEL_NAME.match(source.name):
                raise AutograderError(f"{source}: not a whitted wheel's file name (whitted-VERSION-py3-none-any.whl)")
            wheel_version(source)
            return source, f"the wheel {source}"
        if source.is_dir():
            return build_wheel(source, workdir), f"built from {source}"
        raise AutograderError(f"--whitted-source {source}: neither a whitted wheel (.whl) nor a source folder")
    from importlib import resources

    package = Path(str(resources.files("whitted"))).resolve()  # where this whitted is installed (or its source)
    tree = package.parent
    if _is_whitted_source(tree):  # an editable install, or a checkout on the path: whitted runs from its source
        return build_wheel(tree, workdir), f"built from this whitted's source, {tree}"
    for dist in importlib.metadata.distributions(name="whitted"):
        files = dist.files or []
        if not any(f.parts and f.parts[0].endswith(".dist-info") for f in files):
            continue  # not a wheel's install (an .egg-info)
        if Path(dist.locate_file("whitted/__init__.py")).resolve() == package / "__init__.py":
            if dist.version != __version__:
                raise AutograderError(f"the installed whitted says {dist.version} but runs as {__version__}: give --whitted-source")
            return repack_installed(dist, workdir), "packed from this whitted's installed files"
    raise AutograderError(f"cannot find the distribution this whitted ({package}) was installed from: give --whitted-source")


def _is_whitted_source(tree: Path) -> bool:
    try:
        config = tomllib.loads((tree / "pyproject.toml").read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError):
        return False
    return (config.get("project") or {}).get("name") == "whitted"


def build_wheel(tree: Path, workdir: Path) -> Path:
    """A wheel of the whitted source ``tree``, built by pip from a clean copy of what the wheel is made of.

    Only ``pyproject.toml``, the readme, the licence files and the package folders
    are copied, so neither a stale ``build/`` nor anything else of the tree gets in.
    Built without build isolation (no network) when the build requirements are installed here.
    """
    pyproject = tree / "pyproject.toml"
    try:
        config = tomllib.loads(pyproject.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as exc:
        raise AutograderError(f"{pyproject}: cannot read it as a whitted source tree's pyproject.toml ({exc})") from None
    project = config.get("project") or {}
    folders = ((config.get("tool") or {}).get("setuptools") or {}).get("package-dir") or {}
    if project.get("name") != "whitted" or not folders:
        raise AutograderError(f"{pyproject}: not whitted's (project.name whitted, tool.setuptools.package-dir)")
    staging = workdir / "source"
    staging.mkdir(parents=True)
    readme = project.get("readme")
    readme = readme.get("file") if isinstance(readme, dict) else readme
    files = ["pyproject.toml"] + ([readme] if readme else [])
    files += [p.relative_to(tree).as_posix() for pattern in project.get("license-files", []) for p in tree.glob(pattern)]
    for name in files:
        (staging / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copy2(tree / name, staging / name)
    for folder in sorted(set(folders.values())):
        shutil.copytree(tree / folder, staging / folder, ignore=shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info"))
    out = workdir / "wheel"
    command = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet", "-w", str(out), str(staging)]
    if _build_requirements_met(config.get("build-system") or {}):
        command[4:4] = ["--no-build-isolation", "--no-index"]
    env = {**os.environ, "PIP_DISABLE_PIP_VERSION_CHECK": "1", "SOURCE_DATE_EPOCH": "315532800"}
    done = subprocess.run(command, capture_output=True, text=True, env=env, cwd=workdir)
    wheels = sorted(out.glob("whitted-*.whl"))
    if done.returncode != 0 or len(wheels) != 1:
        last = (done.stderr.strip().splitlines() or ["no wheel was written"])[-1]
        raise AutograderError(f"cannot build a wheel of {tree} with pip: {last}")
    return wheels[0]


def _build_requirements_met(build_system: dict) -> bool:
    from packaging.requirements import InvalidRequirement, Requirement

    for text in build_system.get("requires", []):
        try:
            requirement = Requirement(text)
            installed = importlib.metadata.version(requirement.name)
        except (InvalidRequirement, importlib.metadata.PackageNotFoundError):
            return False
        if not requirement.specifier.contains(installed, prereleases=True):
            return False
    return True


def repack_installed(dist, workdir: Path) -> Path:
    """The installed whitted's files packed again as the wheel they came from (``RECORD`` written anew).

    Only the package and its ``.dist-info`` go in, without byte code and without
    what installing added (``INSTALLER``, ``REQUESTED``, ``direct_url.json``).
    """
    info = next((f.parts[0] for f in dist.files or [] if f.parts[0].endswith(".dist-info")), None)
    if info is None:
        raise AutograderError("the installed whitted lists no .dist-info: give --whitted-source")
    wheel_file = email.parser.Parser().parsestr(dist.read_text("WHEEL") or "", headersonly=True)
    tags = wheel_file.get_all("Tag") or []
    if wheel_file.get("Root-Is-Purelib", "").lower() != "true" or len(tags) != 1:
        raise AutograderError("the installed whitted is not a pure-Python wheel's install: give --whitted-source")
    skipped = {f"{info}/{name}" for name in ("RECORD", "INSTALLER", "REQUESTED", "direct_url.json")}
    members = []
    for path in dist.files:
        name = path.as_posix()
        if path.parts[0] not in ("whitted", info) or "__pycache__" in path.parts or name.endswith(".pyc") or name in skipped:
            continue
        members.append((name, Path(dist.locate_file(path)).read_bytes()))
    if not any(name == "whitted/__init__.py" for name, _ in members):
        raise AutograderError("the installed whitted's files are not beside its metadata (an editable install?): give --whitted-source")
    members.sort()
    record = io.StringIO()
    writer = csv.writer(record, lineterminator="\n")
    for name, data in members:
        digest = base64.urlsafe_b64encode(hashlib.sha256(data).digest()).rstrip(b"=").decode()
        writer.writerow([name, f"sha256={digest}", len(data)])
    writer.writerow([f"{info}/RECORD", "", ""])
    path = workdir / f"whitted-{dist.version}-{tags[0]}.whl"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as archive:
        for name, data in [*members, (f"{info}/RECORD", record.getvalue().encode())]:
            archive.writestr(_entry(name, 0o644), data)
    return path


# --------------------------------------------------------------------------- the pins


def pinned_requirements(name: str = "whitted") -> list[str]:
    """``NAME==VERSION`` of every distribution ``name`` needs (its extras followed), as installed here, by name."""
    from packaging.requirements import Requirement
    from packaging.utils import canonicalize_name

    pins: dict[str, str] = {}
    todo = [(name, frozenset())]
    seen: set[tuple[str, frozenset]] = set()
    while todo:
        current, extras = todo.pop()
        if (canonicalize_name(current), extras) in seen:
            continue
        seen.add((canonicalize_name(current), extras))
        try:
            dist = importlib.metadata.distribution(current)
        except importlib.metadata.PackageNotFoundError:
            continue  # not needed on this platform; the installer resolves it there
        if canonicalize_name(current) != canonicalize_name(name):
            pins[canonicalize_name(current)] = f"{dist.metadata['Name']}=={dist.version}"
        for text in dist.requires or []:
            requirement = Requirement(text)
            wanted = requirement.marker is None or any(requirement.marker.evaluate({"extra": e}) for e in (extras or {""}))
            if wanted:
                todo.append((requirement.name, frozenset(requirement.extras)))
    return [pins[key] for key in sorted(pins)]


# --------------------------------------------------------------------------- the scripts


def setup_script(*, version: str, wheel: str, manifest_sha256: str, title: str, python: str | None) -> str:
    """``setup.sh``: Python 3.11+, a virtual environment, the shipped wheel with pinned dependencies, and checks."""
    preferred = " ".join(dict.fromkeys(([f"python{python}"] if python else []) + ["python3.11", "python3.12", "python3.13", "python3"]))
    return f"""#!/usr/bin/env bash
# Gradescope runs this once, as root, when it builds the autograder's image
# (Ubuntu 22.04 or newer). It installs whitted {version}, the version that made the
# goldens, from the wheel beside this script (whitted is not on PyPI), and its
# dependencies from PyPI at the versions of {CONSTRAINTS}, into a virtual
# environment that run_autograder uses.
# Made by `whitted autograder` for {_shell_comment(title)}.
set -euo pipefail

WHITTED_VERSION="{version}"
WHITTED_WHEEL="{wheel}"
GOLDEN_SHA256="{manifest_sha256}"
ROOT="${{{ROOT_VARIABLE}:-/autograder}}"
SOURCE="$ROOT/source"
VENV="$ROOT/{VENV}"

# The goldens are the ones this zip was made with.
echo "$GOLDEN_SHA256  $SOURCE/{GOLDEN}/manifest.json" | sha256sum --check --quiet

# Python 3.11 or newer: the image's own, else Ubuntu's python3.11 package.
PYTHON=""
for candidate in {preferred}; do
  if command -v "$candidate" >/dev/null 2>&1 && "$candidate" -c 'import sys; sys.exit(sys.version_info < (3, 11))'; then
    PYTHON="$(command -v "$candidate")"
    break
  fi
done
export DEBIAN_FRONTEND=noninteractive
if [ -z "$PYTHON" ]; then
  apt-get update -qq
  if ! apt-get install -y -qq python3.11 python3.11-venv; then
    echo "setup.sh: no Python 3.11 or newer here, and apt cannot install python3.11: choose the Ubuntu 22.04 base image or a newer one" >&2
    exit 1
  fi
  PYTHON="$(command -v python3.11)"
fi
PYVER="$("$PYTHON" -c 'import sys; print("%d.%d" % sys.version_info[:2])')"
if ! "$PYTHON" -c 'import ensurepip, venv' >/dev/null 2>&1; then
  apt-get update -qq
  apt-get install -y -qq "python$PYVER-venv"
fi

rm -rf "$VENV"
"$PYTHON" -m venv "$VENV"
"$VENV/bin/python" -m pip install --quiet --upgrade "pip>=24"
"$VENV/bin/python" -m pip install --quiet --constraint "$SOURCE/{CONSTRAINTS}" "$SOURCE/$WHITTED_WHEEL"

# What was installed is what the goldens were made with, and the grader loads.
INSTALLED="$("$VENV/bin/whitted" --version)"
if [ "$INSTALLED" != "whitted $WHITTED_VERSION" ]; then
  echo "setup.sh: installed $INSTALLED, but the goldens were made with whitted $WHITTED_VERSION" >&2
  exit 1
fi
"$VENV/bin/python" -m pip check
"$VENV/bin/python" -c 'import whitted.grader.grade, whitted.grader.trees'
echo "setup.sh: whitted $WHITTED_VERSION with Python $PYVER in $VENV"
"""


def run_script(*, version: str, rubric: bool) -> str:
    """``run_autograder``: grade ``ROOT/submission`` into ``ROOT/results/results.json`` with the installed whitted."""
    rubric_option = f' --rubric "$ROOT/source/{RUBRIC}"' if rubric else ""
    return f"""#!/usr/bin/env bash
# Gradescope runs this for every submission (as /autograder/run_autograder, in
# /autograder): whitted {version} grades /autograder/submission against the
# goldens in /autograder/source/{GOLDEN} and writes /autograder/results/results.json.
# {ROOT_VARIABLE} moves /autograder elsewhere (a trial run); the whitted of
# setup.sh's environment is used, else the one on PATH.
set -uo pipefail

ROOT="${{{ROOT_VARIABLE}:-/autograder}}"
if [ -x "$ROOT/{VENV}/bin/whitted" ]; then
  PATH="$ROOT/{VENV}/bin:$PATH"
fi
mkdir -p "$ROOT/results"
rm -f "$ROOT/results/results.json"

status=0
whitted grade --gradescope --autograder-root "$ROOT"{rubric_option} || status=$?

if [ ! -s "$ROOT/results/results.json" ]; then
  # No results (an internal error, a broken installation): a score of 0 that says so, never Gradescope's bare failure.
  cat > "$ROOT/results/results.json" <<'JSON'
{{"score": 0, "output": "The autograder could not grade this submission; your instructor can see why in the autograder's log. Nothing you handed in was the cause of this message.", "visibility": "visible", "tests": []}}
JSON
fi
exit "$status"
"""


def _shell_comment(text: str) -> str:
    return json.dumps(" ".join(str(text).split()))[:200]


# --------------------------------------------------------------------------- the zip


def _entry(name: str, mode: int) -> zipfile.ZipInfo:
    info = zipfile.ZipInfo(name, ZIP_TIME)
    info.create_system = 3  # Unix, so that unzip restores the mode
    info.external_attr = (0o100000 | mode) << 16
    info.compress_type = zipfile.ZIP_DEFLATED
    return info


def build_autograder(
    golden: str | Path, output: str | Path, *, rubric: str | Path | None = None, whitted_source: str | Path | None = None,
) -> Bundle:
    """Write Gradescope's autograder zip for the golden folder ``golden`` to ``output`` (see the module's docstring)."""
    from whitted.core.files import atomic_path
    from whitted.grader.class_grading import rubric_for
    from whitted.grader.golden import GoldenError, load_golden
    from whitted.grader.rubric import RubricError

    folder, output = Path(golden), Path(output)
    if output.suffix.lower() != ".zip":
        raise AutograderError(f"-o {output}: Gradescope takes a .zip file")
    manifest, names = golden_files(folder)
    made_by = golden_version(manifest)
    if rubric is not None:
        try:
            rubric_for(load_golden(folder), rubric)
        except (GoldenError, RubricError) as exc:
            raise AutograderError(str(exc)) from None
    notes = []
    with tempfile.TemporaryDirectory(prefix="whitted-autograder-") as work:
        wheel, origin = whitted_wheel(Path(whitted_source) if whitted_source is not None else None, Path(work))
        version = wheel_version(wheel)
        if made_by is None:
            raise AutograderError(f"{folder / 'manifest.json'}: records no whitted version (environment.whitted): "
                                  "make the goldens with whitted golden")
        if made_by != version:
            raise AutograderError(
                f"{folder / 'manifest.json'}: the goldens were made by whitted {made_by}, the wheel is whitted {version}: "
                "make the goldens again with this whitted, or give --whitted-source of that version"
            )
        pins = pinned_requirements()
        pinned = {line.split("==")[0].lower(): line.split("==")[1] for line in pins}
        for package, used in sorted((manifest.get("environment") or {}).items()):
            if package.lower() in pinned and used and pinned[package.lower()] != used:
                notes.append(f"the goldens were made with {package} {used}; the autograder installs {package} "
                             f"{pinned[package.lower()]}, as installed here")
        manifest_sha = hashlib.sha256(manifest_path(folder).read_bytes()).hexdigest()
        python = ".".join(str((manifest.get("environment") or {}).get("python", "")).split(".")[:2]) or None
        title = (manifest.get("assignment") or {}).get("title", "")
        cases = [case["name"] for case in manifest["cases"]]
        points = float(sum(case.get("points", 1) for case in manifest["cases"]))
        about = {
            "format": FORMAT, "version": VERSION, "whitted": version, "wheel": wheel.name, "python": ">=3.11",
            "golden": {"title": title, "manifest_sha256": manifest_sha, "cases": cases, "points": points},
            "rubric": RUBRIC if rubric is not None else None, "constraints": CONSTRAINTS,
        }
        members = [
            ("setup.sh", 0o755, setup_script(version=version, wheel=wheel.name, manifest_sha256=manifest_sha, title=title,
                                             python=python if python and re.fullmatch(r"3\.\d+", python) else None).encode()),
            ("run_autograder", 0o755, run_script(version=version, rubric=rubric is not None).encode()),
            (METADATA, 0o644, (json.dumps(about, indent=2) + "\n").encode()),
            (CONSTRAINTS, 0o644, ("# whitted's dependencies, pinned at the versions the autograder was made with\n"
                                  + "".join(f"{line}\n" for line in pins)).encode()),
            (wheel.name, 0o644, wheel.read_bytes()),
        ]
        if rubric is not None:
            members.append((RUBRIC, 0o644, Path(rubric).read_bytes()))
        members += [(f"{GOLDEN}/{name}", 0o644, (folder / name).read_bytes()) for name in sorted(names)]
        output.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(output) as tmp:
            with zipfile.ZipFile(tmp, "w") as archive:
                for name, mode, data in members:
                    archive.writestr(_entry(name, mode), data)
    return Bundle(output, version, wheel.name, origin, manifest_sha, cases, points, output.stat().st_size, notes)


__all__ = ["AutograderError", "Bundle", "build_autograder", "golden_files", "pinned_requirements", "setup_script", "run_script"]
