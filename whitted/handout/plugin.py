"""Where whitted's USD schemas live, for a ``pxr`` process that does not import whitted.

whitted's codeless schemas (``CsgBoolean``, ``WhittedMaterialAPI``,
``WhittedRenderSettingsAPI``) are a USD resource plugin: a folder holding
``plugInfo.json`` and ``resources/generatedSchema.usda``. Importing
``whitted.compiler`` registers it; any other USD process finds it when the
environment variable ``PXR_PLUGINPATH_NAME`` names that folder (set before
``pxr`` is imported). Without it, USD does not know ``CsgBoolean`` is an
``Xformable``, so a CSG solid's own transform is left out of its operands'
world transforms, and ``GetAppliedSchemas()`` drops the two API schemas.
Nothing here imports ``pxr`` (or NumPy).
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

PLUGIN_VARIABLE = "PXR_PLUGINPATH_NAME"
PLUGIN_FILES = ("plugInfo.json", "resources/generatedSchema.usda", "resources/shaderDefs.usda")


def plugin_folder() -> Path:
    """The folder of whitted's ``plugInfo.json`` (inside the installed ``whitted.compiler`` package), without importing it."""
    spec = importlib.util.find_spec("whitted.compiler")
    if spec is None or not spec.submodule_search_locations:
        raise FileNotFoundError("the whitted.compiler package is not installed")
    folder = Path(next(iter(spec.submodule_search_locations))) / "schemas"
    if not (folder / "plugInfo.json").is_file():
        raise FileNotFoundError(f"{folder}: whitted's plugInfo.json is missing (a broken installation?)")
    return folder.resolve()


def copy_plugin(destination: Path) -> list[Path]:
    """Copy the plugin's files into ``destination`` (a folder that ``PXR_PLUGINPATH_NAME`` may name); return them."""
    source = plugin_folder()
    written = []
    for name in PLUGIN_FILES:
        target = destination / name
        target.parent.mkdir(parents=True, exist_ok=True)
        target.write_bytes((source / name).read_bytes())
        written.append(target)
    return written
