"""Registries of modules: each module of a package that defines a given name contributes one entry.

The shape kinds (``tracer/shapes/``) and light kinds (``tracer/lights/``)
are found this way, so adding a kind is adding a module, with no list to edit.
"""

from __future__ import annotations

import importlib
import pkgutil
from collections.abc import Iterable


def defined_in_package(package: str, path: Iterable[str], attribute: str) -> list[tuple[str, object]]:
    """``(module name, value)`` for every module of ``package`` (at ``path``) that defines ``attribute``.

    Modules without it (helpers such as ``base``) are skipped; the order is
    the modules' names, so the result does not depend on the file system.
    """
    found = []
    for module_info in sorted(pkgutil.iter_modules(path), key=lambda info: info.name):
        module = importlib.import_module(f"{package}.{module_info.name}")
        if hasattr(module, attribute):
            found.append((module.__name__, getattr(module, attribute)))
    return found
