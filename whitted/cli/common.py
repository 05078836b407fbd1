"""What every command shares: bad-input errors, scene loading with --strict, option types, output folders, NumPy warnings."""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import warnings
from collections import Counter
from pathlib import Path
from typing import NoReturn

from whitted.core.diagnostics import CompileError, Diagnostic
from whitted.core.ir import SETTINGS, SceneIR, Setting

EXIT_OK, EXIT_INTERNAL, EXIT_BAD_INPUT = 0, 1, 2


class BadInput(Exception):
    """A problem with what the user gave us; reported without a traceback."""


def parse_variants(items: list[str] | None) -> dict[str, str]:
    """``--variant SET=NAME`` options as a mapping."""
    variants: dict[str, str] = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        if not sep or not name.strip() or not value.strip():
            raise BadInput(f"--variant must look like SET=NAME, got {item!r}")
        variants[name.strip()] = value.strip()
    return variants


def printable(text: object) -> str:
    """``text`` with control characters (ANSI escapes, carriage returns, ...) shown as ``\\xNN``, never sent raw.

    Messages carry what files said (prim paths, an IR file's warnings), and a
    terminal must not act on what a file said. Tabs are kept, newlines too
    (a message of several lines stays readable).
    """
    return "".join(c if c in "\t\n" or (c.isprintable() and not 0x80 <= ord(c) < 0xA0) else f"\\x{ord(c):02x}"
                   if ord(c) < 0x100 else f"\\u{ord(c):04x}" for c in str(text))


def warn(messages) -> None:
    for message in messages:
        print(f"warning: {printable(message)}", file=sys.stderr)


# NumPy's RuntimeWarnings (overflow, division by zero, invalid values) become one whitted warning, not raw
# lines: the tracer's math should never overflow, and when a scene drives it there (extreme but valid values)
# the user gets one line saying so and how often, instead of NumPy's warnings with whitted's source lines.

@contextlib.contextmanager
def numerical_warnings():
    """Collect the RuntimeWarnings raised meanwhile (text -> count); every other warning is shown as usual."""
    counts: Counter = Counter()
    shown = warnings.showwarning

    def collect(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, RuntimeWarning):
            counts[str(message)] += 1
        else:
            shown(message, category, filename, lineno, file, line)

    with warnings.catch_warnings():
        warnings.simplefilter("always", RuntimeWarning)  # counted each time, not once per source line
        warnings.showwarning = collect
        try:
            yield counts
        finally:
            warnings.showwarning = shown


def report_numerical(counts: Counter) -> None:
    """One ``warning:`` line for the collected RuntimeWarnings, if any."""
    if not counts:
        return
    kinds = ", ".join(f"{text} ({n} times)" if n > 1 else text for text, n in counts.most_common())
    print(f"warning: the arithmetic left the range of floating point ({kinds}); the pixels concerned may be wrong "
          "(look for extreme sizes or distances in the scene)", file=sys.stderr)


def refuse(option: str, other: str, reason: str) -> NoReturn:
    """Stop on two options that do not combine, rather than drop one silently."""
    raise BadInput(f"{option} does not combine with {other}: {reason}")


def load_checked_scene(args: argparse.Namespace) -> SceneIR:
    """The scene of ``args``; with ``--strict``, a compile warning stops here as an error (all of them listed)."""
    from whitted.scene_files import load_scene

    scene = load_scene(args.scene, parse_variants(args.variant))
    if args.strict and scene.warnings:
        count = len(scene.warnings)
        verdict = "the compile warning above is an error" if count == 1 else f"the {count} compile warnings above are errors"
        raise CompileError([Diagnostic(w) for w in scene.warnings] + [Diagnostic(f"--strict: {verdict}")])
    return scene


def apply_overrides(scene: SceneIR, args: argparse.Namespace) -> SceneIR:
    """The scene with the render settings given on the command line (the API's option names, one map)."""
    from whitted.options import SETTING_FIELDS, settings_changes

    return scene.with_settings(**settings_changes(**{name: getattr(args, name, None) for name in SETTING_FIELDS}))


def scene_with_options(args: argparse.Namespace) -> SceneIR:
    """The scene of ``args`` (checked as --strict asks), its compile warnings shown, its settings overridden."""
    scene = apply_overrides(load_checked_scene(args), args)
    warn(scene.warnings)
    return scene


def tune_this_process() -> None:
    """Process tuning for fast renders (whitted.tracer.tuning): this process is the command's own."""
    from whitted.tracer.tuning import tune_this_process as tune

    tune()


def writable_folder(folder: Path, create: bool = True) -> Path:
    """Make ``folder`` (and parents) or say why not, before any long work starts.

    With ``create`` False the folder is only checked: that it could be made (its nearest
    existing ancestor is a writable folder), so that a run that fails early leaves nothing behind.
    """
    if not create:
        existing = folder
        while not existing.exists() and existing != existing.parent:
            existing = existing.parent
        if not existing.is_dir():
            raise BadInput(f"cannot write into {folder}: {existing} is not a folder")
        if not os.access(existing, os.W_OK):
            raise BadInput(f"cannot write into {folder}: permission denied")
        return folder
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BadInput(f"cannot write into {folder}: {exc.strerror or exc}") from None
    if not os.access(folder, os.W_OK):
        raise BadInput(f"cannot write into {folder}: permission denied")
    return folder


def write_text(path: Path, text: str) -> Path:
    from whitted.core.files import atomic_path

    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return path


# --------------------------------------------------------------------------- option types and groups


def whole_number_at_least(minimum: int):
    """An argparse type: a whole number >= ``minimum``, with a message saying what was wrong."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
        if value < minimum:
            raise argparse.ArgumentTypeError(f"must be at least {minimum}, got {value}")
        return value

    return parse


positive_int = whole_number_at_least(1)
non_negative_int = whole_number_at_least(0)


def finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if value != value or value in (float("inf"), float("-inf")):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return value


def finite_number_at_least(minimum: float):
    """An argparse type: a finite number >= ``minimum``, with a message saying what was wrong."""

    def parse(text: str) -> float:
        try:
            value = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
        if not value >= minimum or value == float("inf"):
            raise argparse.ArgumentTypeError(f"must be a finite number >= {minimum:g}, got {text!r}")
        return value

    return parse



def positive_float(text: str) -> float:
    value = finite_float(text)
    if not value > 0:
        raise argparse.ArgumentTypeError(f"must be a number > 0, got {text!r}")
    return value


def cluster_options(p: argparse.ArgumentParser) -> None:
    """How a command joins the cluster of ``--scheduler`` (which the command itself defines)."""
    p.add_argument("--connect-timeout", type=positive_float, metavar="SECONDS",
                   help="with --scheduler: seconds to wait for the scheduler (default 30)")
    p.add_argument("--no-version-check", action="store_true",
                   help="with --scheduler: use workers whose whitted (or numpy, usd-core, ...) version differs from this one")


def cluster_settings(args: argparse.Namespace) -> dict:
    """``connect_timeout`` and ``check_versions`` from :func:`cluster_options`; refused without ``--scheduler``."""
    from whitted.batch.scheduler import CONNECT_TIMEOUT

    if not args.scheduler:
        for option, given in (("--connect-timeout", args.connect_timeout is not None), ("--no-version-check", args.no_version_check)):
            if given:
                raise BadInput(f"{option} needs --scheduler: without one, whitted starts a cluster of this machine's processes")
    timeout = CONNECT_TIMEOUT if args.connect_timeout is None else args.connect_timeout
    return {"connect_timeout": timeout, "check_versions": not args.no_version_check}


def compile_options(p: argparse.ArgumentParser) -> None:
    """How a USD scene is compiled: variant selections, and --strict."""
    p.add_argument("--variant", action="append", metavar="SET=NAME", help="select variant NAME of variant set SET (repeatable)")
    p.add_argument("--strict", action="store_true", help="every compile warning is an error (exit 2, all listed)")


def scene_options(p: argparse.ArgumentParser) -> None:
    """The render settings every command that traces can override (one option per declared setting), and how it traces.

    Each option is made from its declaration (:data:`whitted.core.ir.SETTINGS`):
    its name, help and values. The option's type checks what a value is and
    its lower bound; the whole range is checked where every scene is checked,
    by :func:`whitted.core.ir.validate_settings`. A setting the scene does not
    carry (``--precision``) gets its default here; the others default to the
    scene's own.
    """
    for setting in SETTINGS:
        p.add_argument(setting.flag, **_option_arguments(setting))
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    compile_options(p)


def _option_arguments(setting: Setting) -> dict:
    """The ``add_argument`` keywords of a declared render setting."""
    arguments: dict = {"help": setting.help}
    if setting.field is None:
        arguments["default"] = setting.default
    if setting.kind == "choice":
        arguments["choices"] = setting.choices
    elif setting.kind == "int":
        arguments["type"] = whole_number_at_least(setting.minimum)
    else:
        arguments["type"] = finite_number_at_least(setting.minimum)
    if setting.kind == "colour":
        arguments.update(nargs=3, metavar=("R", "G", "B"))
    elif setting.metavar is not None:
        arguments["metavar"] = setting.metavar
    return arguments


def generated_section_head(title: str, command: str) -> list[str]:
    """The first lines of a generated section of a docs page: its heading and the command that regenerates it."""
    return [f"## {title}", "", "Generated by `make bench`, which runs:", "", "```sh", command, "```", ""]
