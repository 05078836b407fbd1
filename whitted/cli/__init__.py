"""The ``whitted`` command line: one module per command, this one to parse and to report.

Exit codes: 0 success, 2 bad input (scene or arguments), 1 internal error,
130 interrupted (Ctrl-C, one line, no traceback).
Each command imports what it needs when it runs: USD only when a USD file
has to be compiled (rendering an IR file, ``.npz``, never loads ``pxr``), the
tracer only for commands that trace. Options that do not combine are refused
(exit 2, naming both), never silently dropped. Importing this package (which
only the ``whitted`` command does) sets ``OPENBLAS_NUM_THREADS=1`` unless it
is set (see below).

A command is a module of this package with ``add_parser(subparsers)``, which
sets ``run`` on its parser, listed in :data:`COMMANDS`.
"""

from __future__ import annotations

import argparse
import os
import sys

# Every render runs with one BLAS thread (whitted.tracer.tuning), and nothing
# else a command does uses BLAS. Asked for before NumPy loads, OpenBLAS starts no
# thread pool at all; otherwise its idle threads spin while NumPy imports, which
# costs about 0.1 s of CPU per command on two cores. An explicit setting wins.
# (So the imports below come after this statement; ``import whitted`` loads no NumPy.)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from whitted.core.version import __version__  # noqa: E402
from whitted.core.diagnostics import CompileError  # noqa: E402
from whitted.core.ir import IRError  # noqa: E402

from . import (  # noqa: E402  (the command modules)
    autograder, bench, check, compile as compile_command, diff_trace, explore, golden, grade, handout, probes, render, scan,
    schemas, selfcheck, trace, validate,
)
from .common import (  # noqa: E402
    EXIT_BAD_INPUT, EXIT_INTERNAL, EXIT_OK, BadInput, numerical_warnings, printable, report_numerical,
)

COMMANDS = (compile_command, render, trace, scan, explore, validate, diff_trace, check, probes, golden, grade, autograder,
            handout, selfcheck, schemas, bench)
"""The command modules, in the order ``whitted --help`` lists them."""


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="whitted",
        description="Compile USD scenes, render them with a recursive (Whitted) ray tracer, and draw the ray trees of pixels.",
    )
    parser.add_argument("--version", action="version", version=f"whitted {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks of internal errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for command in COMMANDS:
        command.add_parser(sub)
    return parser


EXIT_INTERRUPTED = 130
"""The exit code of a command stopped by Ctrl-C (128 + SIGINT), as shells report it."""


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    with numerical_warnings() as numerical:
        code = _run(args)
    report_numerical(numerical)
    return code


def _run(args: argparse.Namespace) -> int:
    from whitted.scene_files import SceneFileError

    try:
        return args.run(args)
    except KeyboardInterrupt:
        print("interrupted (Ctrl-C): nothing more was written", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        # The reader of our output went away (``whitted ... | head``): not an error.
        # Point stdout at /dev/null so that Python's exit flush does not fail again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except (BadInput, IRError, SceneFileError) as exc:
        print(f"error: {printable(exc)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except CompileError as exc:
        for diagnostic in exc.diagnostics:
            print(f"error: {printable(diagnostic)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:
        # A file we were asked to read or write: the user's path, not whitted's bug.
        print(printable(f"error: {exc.filename or ''}: {exc.strerror or exc}".replace("error: : ", "error: ")), file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as exc:  # noqa: BLE001 - the boundary between whitted and its user
        if args.debug or os.environ.get("WHITTED_DEBUG"):
            import traceback

            traceback.print_exc()
        print(f"internal error: {type(exc).__name__}: {exc} (run with --debug for a traceback)", file=sys.stderr)
        return EXIT_INTERNAL


__all__ = ["main", "build_parser", "COMMANDS", "BadInput", "EXIT_OK", "EXIT_BAD_INPUT", "EXIT_INTERNAL", "EXIT_INTERRUPTED"]
