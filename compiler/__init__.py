"""whitted.compiler: USD scenes to the flat scene IR. The only package that imports ``pxr``.

Importing it registers whitted's codeless USD schemas (``schemas/``) with USD's
plugin system, so ``WhittedMaterialAPI`` and ``WhittedRenderSettingsAPI``
resolve with their fallbacks on every stage opened afterwards.
"""

from pathlib import Path

from pxr import Plug

Plug.Registry().RegisterPlugins(str(Path(__file__).parent / "schemas"))

from .build import compile_file, compile_stage  # noqa: E402
from .diagnostics import CompileError, Diagnostic  # noqa: E402

__all__ = ["compile_file", "compile_stage", "CompileError", "Diagnostic"]
