"""``whitted compile``: a USD scene to an IR file, with its summary; ``--strict`` adds USD's validators."""

from __future__ import annotations

import argparse
from pathlib import Path

from whitted.core.diagnostics import CompileError, Diagnostic

from .common import EXIT_OK, compile_options, load_checked_scene, parse_variants, tune_this_process


def add_parser(sub) -> None:
    p = sub.add_parser("compile", help="compile a USD scene into a scene IR file (.npz)")
    p.add_argument("scene", help="USD scene (.usda, .usdc, .usdz)")
    p.add_argument("-o", "--output", help="IR file to write (default: out/SCENE.npz)")
    compile_options(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    tune_this_process()  # glibc keeps freed memory: USD's many small allocations of a big stage cost less, as in render
    scene = load_checked_scene(args)
    if args.strict:
        _refuse_usd_validation_errors(args)
    from whitted.core import ir

    output = Path(args.output or Path("out") / (Path(args.scene).stem + ".npz"))
    ir.save(scene, output)
    print(scene.summary())
    print(f"wrote {output}")
    return EXIT_OK


def _refuse_usd_validation_errors(args: argparse.Namespace) -> None:
    """``compile --strict``: the scene must also pass USD's own validators (what usdchecker runs)."""
    from whitted.scene_files import is_usd

    if not is_usd(args.scene):
        return
    from whitted.compiler.stage import open_stage
    from whitted.compiler.validation import usd_validation_errors

    errors = usd_validation_errors(open_stage(args.scene, parse_variants(args.variant)))
    if errors:
        count = len(errors)
        verdict = "USD's validators found this error" if count == 1 else f"USD's validators found these {count} errors"
        raise CompileError(errors + [Diagnostic(f"--strict: {verdict}")])
