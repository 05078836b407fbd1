"""The layout's promises: one top-level package, and imports that flow one way.

USD -> compiler -> IR -> tracer -> images and traces -> files, with the
shared core below every stage and the CLI and public API above them. The
checks read the import statements of every module (static, so a lazy import
inside a function counts too), and the wheel that ``pip`` builds.
"""

from __future__ import annotations

import ast
import subprocess
import sys
import zipfile
from pathlib import Path

import pytest

from conftest import ROOT

# Repository folder -> installed package name.
PACKAGES = {
    "whitted": "whitted",
    "compiler": "whitted.compiler",
    "tracer": "whitted.tracer",
    "grader": "whitted.grader",
}
STAGES = ("whitted.compiler", "whitted.tracer", "whitted.grader", "whitted.simulation")


def _modules():
    """``(module name, path)`` of every module of the project."""
    for folder, package in PACKAGES.items():
        for path in sorted((ROOT / folder).rglob("*.py")):
            relative = path.relative_to(ROOT / folder).with_suffix("")
            parts = [p for p in relative.parts if p != "__init__"]
            yield ".".join([package, *parts]), path


def _imports(module: str, path: Path) -> set[str]:
    """Absolute names of everything ``module`` imports, relative imports resolved."""
    is_package = path.name == "__init__.py"
    names: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names.update(alias.name for alias in node.names)
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = module.split(".")
                base = base if is_package else base[:-1]
                base = base[: len(base) - (node.level - 1)]
                prefix = ".".join(base + ([node.module] if node.module else []))
            else:
                prefix = node.module
            names.add(prefix)
            names.update(f"{prefix}.{alias.name}" for alias in node.names)
    return names


def _imported_by(owner_prefix: str) -> dict[str, set[str]]:
    return {
        module: _imports(module, path)
        for module, path in _modules()
        if module == owner_prefix or module.startswith(owner_prefix + ".")
    }


def _offending(owner_prefix: str, forbidden: tuple[str, ...]) -> list[str]:
    found = []
    for module, names in _imported_by(owner_prefix).items():
        for name in sorted(names):
            if any(name == f or name.startswith(f + ".") for f in forbidden):
                found.append(f"{module} imports {name}")
    return found


def test_only_the_compiler_imports_usd():
    offenders = [
        line
        for module, path in _modules()
        if not module.startswith("whitted.compiler")
        for name in _imports(module, path)
        if name == "pxr" or name.startswith("pxr.")
        for line in [f"{module} imports {name}"]
    ]
    assert offenders == []


def test_the_core_imports_no_stage():
    assert _offending("whitted.core", STAGES + ("whitted.cli", "pxr")) == []


def test_the_tracer_imports_no_compiler_grader_or_drawings():
    assert _offending("whitted.tracer", ("whitted.compiler", "whitted.grader", "whitted.simulation", "whitted.cli", "pxr")) == []


def test_the_grader_reads_files_only():
    assert _offending("whitted.grader", ("whitted.tracer", "whitted.compiler", "whitted.cli", "pxr")) == []


def test_the_drawings_need_no_tracer():
    assert _offending("whitted.simulation", ("whitted.tracer", "whitted.compiler", "whitted.grader", "whitted.cli")) == []


def test_every_package_folder_is_installed():
    """A new sub-package must be listed in pyproject.toml, or the wheel silently lacks it."""
    listed = (ROOT / "pyproject.toml").read_text()
    for module, path in _modules():
        if path.name == "__init__.py":
            assert f'"{module}"' in listed, f"{module} ({path.parent}) is not in [tool.setuptools] packages"


@pytest.mark.slow
def test_the_wheel_has_one_top_level_package(tmp_path):
    proc = subprocess.run(
        [sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q", "-w", str(tmp_path), str(ROOT)],
        capture_output=True,
        text=True,
        cwd=tmp_path,
    )
    assert proc.returncode == 0, proc.stderr
    (wheel,) = tmp_path.glob("whitted-*.whl")
    with zipfile.ZipFile(wheel) as archive:
        names = archive.namelist()
    top = {name.split("/")[0] for name in names if not name.split("/")[0].endswith(".dist-info")}
    assert top == {"whitted"}
    for expected in (
        "whitted/compiler/schemas/plugInfo.json",
        "whitted/compiler/schemas/resources/generatedSchema.usda",
        "whitted/core/schemas/ray-tree.schema.json",
        "whitted/tracer/wavefront.py",
        "whitted/grader/__init__.py",
    ):
        assert expected in names


def test_importing_whitted_loads_no_numpy_until_the_api_is_used():
    """The command sets OpenBLAS's thread count before NumPy loads; ``import whitted`` must not load it first."""
    code = (
        "import sys, whitted; assert 'numpy' not in sys.modules, 'import whitted loaded numpy';"
        "from whitted import SceneBuilder, load; assert 'numpy' in sys.modules and callable(load);"
        "assert whitted.render is whitted.api.render and 'Trace' in dir(whitted)"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


@pytest.mark.parametrize("stage", ["whitted.core", *STAGES])
def test_no_stage_imports_the_layers_above_it(stage):
    """The CLI, the Python API and the batch layer call the stages, never the other way."""
    above = ("whitted.cli", "whitted.batch", "whitted.api", "whitted.results", "whitted.builder", "whitted.scene_files")
    assert _offending(stage, above) == []


@pytest.mark.parametrize("layer", ["whitted.core", *STAGES, "whitted.batch", "whitted.handout", "whitted.cli"])
def test_no_module_below_the_top_package_imports_a_name_from_it(layer):
    """``whitted/__init__.py`` is the API's face; what the layers share (the version) lives in whitted.core."""
    found = [f"{module} imports from whitted itself" for module, names in _imported_by(layer).items() if "whitted" in names]
    assert found == []


def test_no_module_imports_another_modules_private_names():
    """A name with a leading underscore is its module's own: another module that needs it gets a public name."""
    found = set()
    for module, names in _imported_by("whitted").items():
        for name in names:
            owner, _, last = name.rpartition(".")
            if last.startswith("_") and not last.startswith("__") and owner != module:
                found.add(f"{module} imports {name}")
    assert sorted(found) == []
