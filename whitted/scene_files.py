"""A scene from a file: a USD layer (compiled now) or a compiled IR file (``.npz``).

Shared by the Python API and the command line, so both accept the same files
and say the same thing about the others.
"""

from __future__ import annotations

import os
from pathlib import Path

from whitted.core.ir import SceneIR

USD_SUFFIXES = (".usd", ".usda", ".usdc", ".usdz")
IR_SUFFIX = ".npz"


class SceneFileError(ValueError):
    """A file that is neither a USD scene nor an IR file, or options that do not apply to it."""


def is_usd(path: str | os.PathLike) -> bool:
    return Path(path).suffix.lower() in USD_SUFFIXES


def load_scene(path: str | os.PathLike, variants: dict[str, str] | None = None) -> SceneIR:
    """The scene IR of ``path``: a USD file compiled with ``variants`` selected, or an IR file.

    Raises :class:`SceneFileError` for a file of another kind or variants
    given for an IR file, :class:`whitted.core.diagnostics.CompileError` for
    a USD scene with errors and :class:`whitted.core.ir.IRError` for a bad IR
    file. Only a USD file imports the compiler (and ``pxr``).
    """
    suffix = Path(path).suffix.lower()
    if suffix == IR_SUFFIX:
        if variants:
            raise SceneFileError("--variant applies to USD scenes; an IR file is already compiled")
        from whitted.core import ir

        return ir.load(path)
    if suffix not in USD_SUFFIXES:
        raise SceneFileError(f"{path}: expected a USD scene ({', '.join(USD_SUFFIXES)}) or a compiled IR ({IR_SUFFIX})")
    from whitted.compiler import compile_file  # imports pxr

    return compile_file(path, variants)
