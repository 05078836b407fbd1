"""A diagnosis: one finding about a submission, in plain words, under a stable code.

Every part of the grader (images, ray trees, the rubric) reports what it finds
as :class:`Diagnosis` records, and ``feedback.json`` holds them as written by
:meth:`Diagnosis.to_json`. ``code`` is stable (a test, a rubric or a teaching
assistant's script may rely on it); ``message`` is for the student.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace


@dataclass(frozen=True)
class Diagnosis:
    """What was found, where, and the evidence for it.

    ``case``: the assignment case (``""`` until the caller knows it, see
    :meth:`for_case`); ``concept``: the credit concept it costs (``primary``,
    ``local``, ``shadows``, ``reflection``, ``refraction``, ``depth``,
    ``csg``, ``textures``, ``encoding``, or ``tree`` for a tree as a whole);
    ``code``: a stable identifier (lower case, words joined by ``-``);
    ``message``: plain words naming the bug and how to look for it;
    ``evidence``: JSON-ready facts (counts, ray paths, values) behind it.
    """

    case: str
    concept: str
    code: str
    message: str
    evidence: dict = field(default_factory=dict)

    def for_case(self, case: str) -> "Diagnosis":
        """The same diagnosis filed under ``case``."""
        return replace(self, case=case)

    def to_json(self) -> dict:
        """``{"case", "concept", "code", "message", "evidence"}``, as ``feedback.json`` holds it."""
        return {"case": self.case, "concept": self.concept, "code": self.code, "message": self.message, "evidence": self.evidence}
