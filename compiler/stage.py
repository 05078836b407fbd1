"""Opening a USD stage: composition, variant selections, composition errors."""

from __future__ import annotations

import contextlib
import os
import re
import sys
import tempfile
from pathlib import Path

from pxr import Tf, Usd

from whitted.core.files import not_a_file

from .diagnostics import CompileError, Diagnostic

TIME = Usd.TimeCode.EarliestTime()
"""The time whitted reads: the first time sample, or the default value."""


def parse_variant(text: str) -> tuple[str, str]:
    """``"SET=NAME"`` -> ``("SET", "NAME")``; raise ``ValueError`` otherwise."""
    set_name, sep, variant = text.partition("=")
    if not sep or not set_name.strip() or not variant.strip():
        raise ValueError(f"variant selection must look like SET=NAME, got {text!r}")
    return set_name.strip(), variant.strip()


def open_stage(path: str | Path, variants: dict[str, str] | None = None) -> Usd.Stage:
    """Open ``path`` (.usda, .usdc, .usdz) with every layer it composes.

    ``variants`` maps a variant-set name to the variant to select on every prim
    that has that set; the selections are authored in the session layer, so
    the files on disk are never touched.

    Raises
    ------
    CompileError
        The file cannot be read, a composed layer is missing or broken, or a
        variant set or variant does not exist.
    """
    path = Path(path)
    problem = not_a_file(path)
    if problem is not None:
        raise CompileError([Diagnostic("no such scene file" if problem == "no such file" else problem, str(path))])
    usd_text: list[str] = []
    try:
        with captured_stderr(usd_text):
            stage = Usd.Stage.Open(str(path), Usd.Stage.LoadAll)
    except Tf.ErrorException as exc:
        raise CompileError([Diagnostic(f"cannot read the layer: {first_line(exc)}", str(path))]) from None
    if stage is None:
        _pass_on(usd_text)
        raise CompileError([Diagnostic("cannot read the layer", str(path))])
    if variants:
        _select_variants(stage, path, variants)
    errors = [_composition_error(path, err) for err in stage.GetCompositionErrors()]
    if errors:
        raise CompileError(errors)  # USD's own printout of them is dropped: these name the file and prim
    _pass_on(usd_text)
    return stage


def _composition_error(path: Path, error) -> Diagnostic:
    """One line naming the prim: USD's several lines of layer identifiers (and the session layer) condensed."""
    text = " ".join(str(error).split())
    text = re.sub(r",@anon:[^@]*@", "", text)  # whitted's session layer is not the author's
    site = re.search(r"<(/[^>]*)>", str(getattr(error, "rootSite", "")) or text)
    return Diagnostic(f"composition error: {text}", str(path), site.group(1) if site else "")


@contextlib.contextmanager
def captured_stderr(lines: list[str]):
    """Collect what C++ libraries print to file descriptor 2 meanwhile into ``lines`` (see :func:`_pass_on`).

    USD writes composition errors, and libpng its complaints about a damaged
    file, straight to file descriptor 2, so Python's ``sys.stderr`` cannot
    catch them; whitted reports those problems itself, naming the file.
    """
    sys.stderr.flush()
    saved = os.dup(2)
    with tempfile.TemporaryFile(mode="w+b") as capture:
        os.dup2(capture.fileno(), 2)
        try:
            yield lines
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            capture.seek(0)
            lines.extend(line for line in capture.read().decode(errors="replace").splitlines() if line.strip())


def _pass_on(lines: list[str]) -> None:
    """Print what USD said that whitted does not report itself (not its composition-error printout)."""
    for line in lines:
        if "_ReportErrors" not in line:
            print(line, file=sys.stderr)


def _select_variants(stage: Usd.Stage, path: Path, variants: dict[str, str]) -> None:
    stage.SetEditTarget(Usd.EditTarget(stage.GetSessionLayer()))
    remaining = dict(variants)
    seen_sets: dict[str, set[str]] = {}
    # A selection can reveal prims with more variant sets, so repeat until stable.
    changed = True
    while changed:
        changed = False
        for prim in stage.Traverse():
            variant_sets = prim.GetVariantSets()
            for set_name in variant_sets.GetNames():
                names = variant_sets.GetVariantSet(set_name).GetVariantNames()
                seen_sets.setdefault(set_name, set()).update(names)
                if set_name in variants:
                    wanted = variants[set_name]
                    if wanted not in names:
                        raise CompileError(
                            [
                                Diagnostic(
                                    f"variant set {set_name!r} has no variant {wanted!r} "
                                    f"(it has: {', '.join(sorted(names))})",
                                    str(path),
                                    str(prim.GetPath()),
                                )
                            ]
                        )
                    if variant_sets.GetVariantSelection(set_name) != wanted:
                        variant_sets.SetSelection(set_name, wanted)
                        changed = True
                    remaining.pop(set_name, None)
    if remaining:
        known = ", ".join(f"{k} ({', '.join(sorted(v))})" for k, v in sorted(seen_sets.items())) or "none"
        raise CompileError(
            [
                Diagnostic(f"no prim has a variant set named {name!r}; variant sets in this scene: {known}", str(path))
                for name in remaining
            ]
        )


def first_line(exc: object) -> str:
    """The useful part of a USD error: its message, without USD's own source location."""
    text = str(exc).strip()
    match = re.search(r"Error in '[^']*' at line \d+ in file [^:]*: '(.*)'", text, re.S)
    if match:
        text = match.group(1)
    line = next((line.strip() for line in text.splitlines() if line.strip()), text)
    # The text parser names the grammar rule that failed in C++ template syntax: the place says enough.
    return re.sub(r"parse error matching \S*pegtl\S*.*? at '", "parse error (unterminated or malformed text) at '", line)


__all__ = ["TIME", "captured_stderr", "first_line", "open_stage", "parse_variant"]
