"""Gradescope's autograder zip: its layout, its scripts, the goldens in it, and its run_autograder run on a submission.

Gradescope unpacks the zip into ``/autograder/source``, runs ``setup.sh`` once
as root (it installs Python packages from PyPI: not run here, only checked)
and ``run_autograder`` per submission. The tests lay a folder out as
Gradescope lays out ``/autograder``, unpack the zip into its ``source/`` as
unzip does (modes kept), put a student's files in ``submission/`` and run
``source/run_autograder`` with the root moved there and with this
interpreter's whitted on PATH, then read ``results/results.json``.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import stat
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from whitted import __version__
from whitted.batch.autograder import build_autograder, pinned_requirements, repack_installed, wheel_version
from whitted.batch.golden import build_goldens
from whitted.cli import main

from conftest import SCENES


@pytest.fixture(scope="module")
def golden(tmp_path_factory) -> Path:
    """Two small cases with probes, as whitted golden writes them."""
    folder = tmp_path_factory.mktemp("assignment")
    (folder / "scenes").mkdir()
    for name in ("shadows.usda", "depth_ladder.usda"):
        shutil.copy(SCENES / name, folder / "scenes" / name)
    (folder / "assignment.toml").write_text(
        'title = "Tiny"\n[defaults]\nwidth = 32\nheight = 24\n'
        '[[cases]]\nname = "shadows"\nscene = "scenes/shadows.usda"\ndepth = 1\nprobes = [[10, 8], [20, 12]]\npoints = 10\n'
        '[[cases]]\nname = "mirrors"\nscene = "scenes/depth_ladder.usda"\ndepth = 3\nprobes = [[16, 12]]\npoints = 5\n'
    )
    out = tmp_path_factory.mktemp("golden") / "golden"
    report = build_goldens(folder, out, workers=1, progress=False, say=lambda line: None)
    assert not report.failed, [(o.name, o.error) for o in report.failed]
    return out


@pytest.fixture(scope="module")
def bundle(golden, tmp_path_factory):
    """The zip, with this whitted's wheel (built from its source: the suite runs from an editable install)."""
    out = tmp_path_factory.mktemp("bundle") / "autograder.zip"
    return build_autograder(golden, out)


def unpack(zip_path: Path, root: Path) -> Path:
    """``root`` laid out as Gradescope's ``/autograder``: the zip unpacked into ``source/`` (modes kept, as unzip does)."""
    source = root / "source"
    with zipfile.ZipFile(zip_path) as archive:
        for info in archive.infolist():
            archive.extract(info, source)
            mode = (info.external_attr >> 16) & 0o777
            if mode:
                os.chmod(source / info.filename, mode)
    (root / "submission").mkdir()
    return root


def run_autograder(root: Path, tmp_path: Path) -> dict:
    """Run ``root/source/run_autograder`` with the root moved to ``root`` and this interpreter's whitted on PATH."""
    shims = tmp_path / "bin"
    shims.mkdir(exist_ok=True)
    shim = shims / "whitted"
    shim.write_text(f'#!/bin/sh\nexec "{sys.executable}" -m whitted.cli "$@"\n')
    shim.chmod(0o755)
    env = {**os.environ, "PATH": f"{shims}{os.pathsep}{os.environ.get('PATH', '')}", "WHITTED_AUTOGRADER_ROOT": str(root)}
    done = subprocess.run([str(root / "source" / "run_autograder")], cwd=root, env=env, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode == 0, done.stderr
    return json.loads((root / "results" / "results.json").read_text())


def hand_in(golden: Path, submission: Path, *, trees: bool = True) -> None:
    """A correct student: the golden PNGs (and trees) under the names docs/submitting.md asks for."""
    manifest = json.loads((golden / "manifest.json").read_text())
    for case in manifest["cases"]:
        shutil.copy(golden / case["outputs"]["png"], submission / case["outputs"]["png"])
        for name in case["outputs"]["trees"].values() if trees else ():
            shutil.copy(golden / name, submission / name)


def test_the_zip_holds_the_scripts_the_wheel_the_pins_and_exactly_the_golden_files(golden, bundle):
    with zipfile.ZipFile(bundle.path) as archive:
        infos = {info.filename: info for info in archive.infolist()}
        top = sorted(name for name in infos if "/" not in name)
        assert top == sorted(["setup.sh", "run_autograder", "autograder.json", "constraints.txt",
                              f"whitted-{__version__}-py3-none-any.whl"])
        goldens = {name[len("golden/"):]: archive.read(name) for name in infos if name.startswith("golden/")}
        assert set(infos) == set(top) | {f"golden/{name}" for name in goldens}
        assert goldens == {p.name: p.read_bytes() for p in golden.iterdir()}  # the folder's files, byte for byte
        for script in ("setup.sh", "run_autograder"):
            assert (infos[script].external_attr >> 16) & 0o777 == 0o755, script
            assert archive.read(script).startswith(b"#!/usr/bin/env bash\n"), script
        about = json.loads(archive.read("autograder.json"))
        constraints = archive.read("constraints.txt").decode().splitlines()
    manifest_sha = hashlib.sha256((golden / "manifest.json").read_bytes()).hexdigest()
    assert about["whitted"] == __version__ == bundle.whitted_version and about["golden"]["manifest_sha256"] == manifest_sha
    assert about["golden"]["cases"] == ["shadows", "mirrors"] and about["golden"]["points"] == 15
    import numpy

    assert f"numpy=={numpy.__version__}" in constraints and not any(line.lower().startswith("whitted") for line in constraints)
    assert [line for line in constraints if not line.startswith("#")] == pinned_requirements()


def test_setup_sh_is_valid_bash_and_installs_the_shipped_wheel_at_the_goldens_version(bundle, tmp_path):
    root = unpack(bundle.path, tmp_path / "autograder")
    setup = root / "source" / "setup.sh"
    subprocess.run(["bash", "-n", str(setup)], check=True)
    subprocess.run(["bash", "-n", str(root / "source" / "run_autograder")], check=True)
    text = setup.read_text()
    wheel = f"whitted-{__version__}-py3-none-any.whl"
    assert f'WHITTED_VERSION="{__version__}"' in text and f'WHITTED_WHEEL="{wheel}"' in text
    assert '--constraint "$SOURCE/constraints.txt" "$SOURCE/$WHITTED_WHEEL"' in text
    assert f'GOLDEN_SHA256="{bundle.manifest_sha256}"' in text and "sha256sum --check" in text
    assert 'if [ "$INSTALLED" != "whitted $WHITTED_VERSION" ]' in text
    assert wheel_version(root / "source" / wheel) == __version__
    # The manifest check setup.sh starts with passes on the unpacked zip (sha256sum, as on Ubuntu).
    if shutil.which("sha256sum"):
        line = f"{bundle.manifest_sha256}  {root / 'source' / 'golden' / 'manifest.json'}\n"
        subprocess.run(["sha256sum", "--check", "--quiet"], input=line, text=True, check=True)


def test_run_autograder_gives_a_correct_submission_full_points_and_an_empty_one_none(golden, bundle, tmp_path):
    root = unpack(bundle.path, tmp_path / "correct")
    hand_in(golden, root / "submission")
    results = run_autograder(root, tmp_path)
    assert results["score"] == 15
    assert [(t["name"], t["score"], t["max_score"], t["status"]) for t in results["tests"]] == [
        ("case shadows", 10, 10, "passed"), ("case mirrors", 5, 5, "passed"),
    ]

    root = unpack(bundle.path, tmp_path / "empty")
    results = run_autograder(root, tmp_path)
    assert results["score"] == 0 and len(results["tests"]) == 2
    for test in results["tests"]:
        assert test["score"] == 0 and test["status"] == "failed" and "missing" in test["output"], test


def test_the_rubric_in_the_zip_is_used_for_every_submission(golden, tmp_path):
    rubric = tmp_path / "rubric.toml"
    rubric.write_text("[rubric]\nimage_weight = 1.0\n")  # the image alone decides
    zip_path = build_autograder(golden, tmp_path / "with-rubric.zip", rubric=rubric,
                                whitted_source=_the_wheel(golden, tmp_path)).path
    root = unpack(zip_path, tmp_path / "autograder")
    assert (root / "source" / "rubric.toml").read_bytes() == rubric.read_bytes()
    hand_in(golden, root / "submission", trees=False)
    assert run_autograder(root, tmp_path)["score"] == 15


def test_run_autograder_writes_a_zero_score_when_whitted_cannot_grade(bundle, tmp_path):
    root = unpack(bundle.path, tmp_path / "autograder")
    (root / "source" / "golden" / "manifest.json").write_text("{")  # whitted exits 2
    shims = tmp_path / "bin"
    shims.mkdir()
    (shims / "whitted").write_text(f'#!/bin/sh\nexec "{sys.executable}" -m whitted.cli "$@"\n')
    (shims / "whitted").chmod(0o755)
    env = {**os.environ, "PATH": f"{shims}{os.pathsep}{os.environ['PATH']}", "WHITTED_AUTOGRADER_ROOT": str(root)}
    done = subprocess.run([str(root / "source" / "run_autograder")], cwd=root, env=env, capture_output=True, text=True)
    assert done.returncode == 2 and "manifest.json: not JSON" in done.stderr
    results = json.loads((root / "results" / "results.json").read_text())
    assert results["score"] == 0 and "could not grade" in results["output"]


def _the_wheel(golden, tmp_path) -> Path:
    """This whitted's wheel, from a zip already made (no second build)."""
    zip_path = tmp_path / "first.zip"
    if not zip_path.exists():
        build_autograder(golden, zip_path)
    with zipfile.ZipFile(zip_path) as archive:
        name = f"whitted-{__version__}-py3-none-any.whl"
        (tmp_path / name).write_bytes(archive.read(name))
    return tmp_path / name


def test_the_same_inputs_give_the_same_zip(golden, bundle, tmp_path):
    wheel = tmp_path / bundle.wheel
    with zipfile.ZipFile(bundle.path) as archive:
        wheel.write_bytes(archive.read(bundle.wheel))
    one = build_autograder(golden, tmp_path / "one.zip", whitted_source=wheel).path.read_bytes()
    two = build_autograder(golden, tmp_path / "two.zip", whitted_source=wheel).path.read_bytes()
    assert one == two and one == bundle.path.read_bytes()


def test_the_installed_files_pack_into_the_wheel_they_came_from(bundle, tmp_path):
    """A non-editable install (pip install of the wheel) packed again gives the same files as the wheel."""
    import importlib.metadata

    wheel = tmp_path / bundle.wheel
    with zipfile.ZipFile(bundle.path) as archive:
        wheel.write_bytes(archive.read(bundle.wheel))
    target = tmp_path / "site"
    subprocess.run([sys.executable, "-m", "pip", "install", "--quiet", "--no-deps", "--no-index", "--target", str(target),
                    str(wheel)], check=True, env={**os.environ, "PIP_DISABLE_PIP_VERSION_CHECK": "1"})
    (dist,) = [d for d in importlib.metadata.distributions(path=[str(target)]) if d.metadata["Name"] == "whitted"]
    (tmp_path / "work").mkdir()
    packed = repack_installed(dist, tmp_path / "work")
    assert packed.name == bundle.wheel and wheel_version(packed) == __version__

    def contents(path):
        with zipfile.ZipFile(path) as archive:
            return {n: archive.read(n) for n in archive.namelist() if not n.endswith("/RECORD")}

    assert contents(packed) == contents(wheel)
    with zipfile.ZipFile(packed) as archive:
        record = archive.read(f"whitted-{__version__}.dist-info/RECORD").decode()
    assert "whitted/cli/autograder.py,sha256=" in record


def _failing(golden: Path, tmp_path: Path, change) -> Path:
    folder = tmp_path / "changed"
    shutil.copytree(golden, folder)
    change(folder)
    return folder


def _set_case(key, value):
    def change(folder):
        manifest = json.loads((folder / "manifest.json").read_text())
        manifest["cases"][1][key] = value
        (folder / "manifest.json").write_text(json.dumps(manifest))
    return change


@pytest.mark.parametrize("change, message", [
    (_set_case("status", "failed"), "1 case(s) failed (mirrors; mirrors: no reason given): every case must be graded"),
    (lambda f: (f / "mirrors.px16_12.tree.json").write_text("{}"), "mirrors.px16_12.tree.json: altered since whitted golden wrote it"),
    (lambda f: (f / "shadows.exr").unlink(), "shadows.exr: missing (case shadows)"),
    (lambda f: (f / ".partial").mkdir(), "a run of whitted golden did not finish"),
    (lambda f: (f / "manifest.json").unlink(), "no manifest.json: not a golden folder"),
    (_set_case("outputs", {"exr": "../shadows.exr"}), "'../shadows.exr' is not a plain file name"),
])
def test_a_golden_folder_students_cannot_be_graded_against_is_refused(golden, tmp_path, capsys, change, message):
    folder = _failing(golden, tmp_path, change)
    out = tmp_path / "autograder.zip"
    out.write_bytes(b"the zip of last term")
    assert main(["autograder", str(folder), "-o", str(out)]) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1, err
    assert out.read_bytes() == b"the zip of last term" and sorted(os.listdir(tmp_path)) == ["autograder.zip", "changed"]


def test_bad_options_and_a_wheel_of_another_version_are_refused(golden, bundle, tmp_path, capsys):
    assert main(["autograder", str(golden), "-o", str(tmp_path / "autograder.tar")]) == 2
    assert "Gradescope takes a .zip file" in capsys.readouterr().err
    rubric = tmp_path / "rubric.toml"
    rubric.write_text("image_wieght = 1\n")
    assert main(["autograder", str(golden), "-o", str(tmp_path / "a.zip"), "--rubric", str(rubric)]) == 2
    assert "image_weight" in capsys.readouterr().err
    other = tmp_path / "whitted-9.9.9-py3-none-any.whl"
    with zipfile.ZipFile(bundle.path) as archive, zipfile.ZipFile(other, "w") as wheel:
        metadata = archive.read(bundle.wheel)
        (tmp_path / "w.whl").write_bytes(metadata)
        with zipfile.ZipFile(tmp_path / "w.whl") as original:
            for name in original.namelist():
                data = original.read(name)
                if name.endswith("/METADATA"):
                    data = data.replace(f"Version: {__version__}".encode(), b"Version: 9.9.9")
                wheel.writestr(name, data)
    assert main(["autograder", str(golden), "-o", str(tmp_path / "a.zip"), "--whitted-source", str(other)]) == 2
    err = capsys.readouterr().err
    assert f"the goldens were made by whitted {__version__}, the wheel is whitted 9.9.9" in err
    assert main(["autograder", str(golden), "-o", str(tmp_path / "a.zip"), "--whitted-source", str(tmp_path / "nothing")]) == 2
    assert "neither a whitted wheel (.whl) nor a source folder" in capsys.readouterr().err
    assert not (tmp_path / "a.zip").exists()


def test_the_command_says_what_it_wrote(golden, bundle, tmp_path, capsys):
    wheel = tmp_path / bundle.wheel
    with zipfile.ZipFile(bundle.path) as archive:
        wheel.write_bytes(archive.read(bundle.wheel))
    assert main(["autograder", str(golden), "-o", str(tmp_path / "autograder.zip"), "--whitted-source", str(wheel)]) == 0
    out = capsys.readouterr().out
    assert f"whitted {__version__}" in out and "2 cases, 15 points" in out and "autograder.zip" in out
    assert stat.S_ISREG(os.stat(tmp_path / "autograder.zip").st_mode)
