"""Problems found in a scene, named by where they are: layer file, prim path, attribute.

Kept free of ``pxr`` so that every stage (and the CLI) can report them.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Diagnostic:
    """One problem. ``layer`` is the file that authored the offending opinion."""

    message: str
    layer: str = ""
    prim: str = ""
    attribute: str = ""
    value: object = None

    def __str__(self) -> str:
        where = self.prim + (f".{self.attribute}" if self.attribute else "")
        if self.value is not None:
            value = self.value.item() if hasattr(self.value, "item") and callable(self.value.item) else self.value
            where = f"{where} = {value!r}" if where else repr(value)
        return ": ".join(part for part in (self.layer, where, self.message) if part)


class CompileError(Exception):
    """A scene that cannot be compiled; ``diagnostics`` lists every error found."""

    def __init__(self, diagnostics: list[Diagnostic]):
        self.diagnostics = list(diagnostics)
        super().__init__("\n".join(str(d) for d in self.diagnostics))


def error_text(exc: BaseException) -> str:
    """One line for a user on what went wrong: a :class:`CompileError`'s diagnostics joined by "; ",
    any other error's message (its type's name when it has none)."""
    if isinstance(exc, CompileError):
        return "; ".join(str(d) for d in exc.diagnostics)
    return str(exc) or type(exc).__name__
