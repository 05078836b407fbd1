"""A student's check of a submission against a handout, without the goldens (``whitted selfcheck HANDOUT SUBMISSION``).

It reads the submission as the grader does (:mod:`whitted.grader.submission`:
the same limits, refusals and lines) and checks, for every case the
handout's ``handin.json`` lists: the image is there, decodes, and has the
case's size (the grader's own message when it does not); every probe's tree
is there and is a valid snapshot (the snapshot reader's problems, as the
grader quotes them) holding a probe of that pixel; and no file is ignored
(with a hint when a name is close to one the assignment expects, such as
``showcase.png`` for the cases ``showcase-one`` and ``showcase-two``). It
cannot say whether anything is right: that needs the goldens.
"""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field
from pathlib import Path


@dataclass
class CaseCheck:
    name: str
    lines: list = field(default_factory=list)  # what the grader would say about this case's files
    notes: list = field(default_factory=list)  # what is worth knowing but costs nothing
    image: str = ""  # what the image is, when it is there and readable

    @property
    def ok(self) -> bool:
        return not self.lines


@dataclass
class SelfCheck:
    cases: list
    lines: list  # about the submission as a whole: refused and ignored files

    @property
    def ok(self) -> bool:
        return not self.lines and all(case.ok for case in self.cases)


def selfcheck(handout: str | Path, submission: str | Path) -> SelfCheck:
    """Check ``submission`` (a folder or a .zip) against the handout folder ``handout``."""
    from whitted.grader.submission import extra_files, read_submission, tree_name

    from .folder import read_handin

    handin = read_handin(handout)
    read = read_submission(submission)
    lines = [f"the submission: {read.error}"] if read.error else []
    lines += [str(p) for p in read.problems]
    cases, expected = [], set()
    for case in handin["cases"]:
        name = case["name"]
        probes = [tuple(p) for p in case["probes"]]
        expected |= {f"{name}.png", f"{name}.exr"} | {tree_name(name, p) for p in probes}
        check = CaseCheck(name)
        _check_image(read, case, check)
        for probe in probes:
            _check_tree(read, case, probe, check)
        cases.append(check)
    for problem in extra_files(read, expected):
        lines.append(str(problem) + _hint(problem.name, expected, handin))
    return SelfCheck(cases, lines)


def _check_image(read, case: dict, check: CaseCheck) -> None:
    from whitted.grader.image_metrics import normalise
    from whitted.grader.rubric import judge_image, make_rubric
    from whitted.grader.image_metrics import Comparison
    from whitted.grader.submission import case_image

    import numpy as np

    name, settings = case["name"], case["settings"]
    decoded, problems = case_image(read, name)
    check.lines += [str(p) for p in problems if not p.reason.startswith("ignored")]
    check.notes += [str(p) for p in problems if p.reason.startswith("ignored")]
    if decoded is None:
        return
    try:
        image = normalise(decoded.pixels, decoded.channel_names, linear=decoded.kind == "exr")
    except ValueError as exc:
        check.lines.append(f"{name}.{decoded.kind}: {exc}")
        return
    height, width = image.shape
    wanted = (settings["width"], settings["height"])
    if (width, height) != wanted:
        grade = judge_image(Comparison(size_mismatch=(wanted, (width, height))), make_rubric())
        check.lines.append(f"{name}.{decoded.kind}: {grade.reasons[0]}")
        return
    bits = {np.dtype(np.uint8): "8-bit", np.dtype(np.uint16): "16-bit"}.get(decoded.pixels.dtype, "float")
    check.image = f"{name}.{decoded.kind} {width} x {height}, {bits}, {decoded.pixels.shape[2]} channels"
    if image.nonfinite:
        check.lines.append(f"{name}.{decoded.kind}: {image.nonfinite} pixels are NaN or infinite (compared as black; at most partial credit)")
    if image.alpha is not None and float(np.max(np.abs(1 - image.alpha))) > make_rubric().alpha_tolerance:
        error = float(np.max(np.abs(1 - image.alpha)))
        check.lines.append(f"{name}.{decoded.kind}: the alpha channel is not opaque (off by up to {error:.3g}; at most partial credit)")
    check.notes += [f"{name}.{decoded.kind}: {note}" for note in image.notes]


def _check_tree(read, case: dict, probe: tuple, check: CaseCheck) -> None:
    from whitted.core.trace_format import iter_rays
    from whitted.grader.submission import case_tree, tree_name

    document, problems = case_tree(read, case["name"], probe)
    check.lines += [str(p) for p in problems]
    if document is None:
        return
    file = tree_name(case["name"], probe)
    missing = _missing_probe(document, probe)
    if missing:
        check.lines.append(f"{file}: {missing}")
        return
    depth = max((ray["depth"] for p in document["probes"] for ray in iter_rays(p)), default=0)
    if depth > case["settings"]["depth"]:
        check.notes.append(f"{file}: holds rays of depth {depth}; the case's depth limit is {case['settings']['depth']}")


def _missing_probe(document: dict, probe: tuple) -> str | None:
    """The grader's words when the snapshot holds no probe it would match to pixel ``probe`` (as a golden tree of that pixel)."""
    from whitted.grader.tree_diagnoses import root_causes
    from whitted.grader.tree_diff import diff_trees

    x, y = probe
    stand_in = {"format": document["format"], "version": document["version"], "probes": [
        {"label": f"px{x}_{y}", "pixel": [x, y], "color": [0.0, 0.0, 0.0], "samples": []}]}
    diff = diff_trees(stand_in, document)
    if not diff.probe_problems:
        return None
    found = [f for f in root_causes(diff, False) if f.diagnosis.code == "missing-probe"]
    return f"{found[0].diagnosis.message} (missing-probe)" if found else diff.probe_problems[0][1]


def _hint(name: str, expected: set, handin: dict) -> str:
    """For an ignored file, the names it may have meant: an expanded case (``showcase`` -> ``showcase-one``), or a near spelling."""
    stem, _, rest = name.partition(".")
    suffix = "." + rest if rest else ""
    expanded = sorted({c["name"] for c in handin["cases"] if c.get("expanded_from", {}).get("name") == stem})
    if expanded:
        names = [c + suffix for c in expanded]
        variant_set = next(c["expanded_from"]["variant_set"] for c in handin["cases"] if c["name"] == expanded[0])
        return (f" (case {stem} of assignment.toml is handed in as one case per variant of {variant_set}: "
                f"{' and '.join(names)})")
    close = difflib.get_close_matches(name, sorted(expected), n=1, cutoff=0.8)
    return f" (did you mean {close[0]}?)" if close else ""


def report(result: SelfCheck) -> list[str]:
    """The lines ``whitted selfcheck`` prints."""
    out = []
    for case in result.cases:
        if case.ok:
            out.append(f"{case.name}: ok ({case.image})" if case.image else f"{case.name}: ok")
        else:
            out.append(f"{case.name}:")
            out += [f"  {line}" for line in case.lines]
        out += [f"  note: {note}" for note in case.notes]
    if result.lines:
        out.append("other files:")
        out += [f"  {line}" for line in result.lines]
    complete = sum(case.ok for case in result.cases)
    out.append(f"{complete} of {len(result.cases)} cases complete"
               + ("" if result.ok else "; the lines above are what the grader would say (it cannot judge what is missing or refused)"))
    return out


__all__ = ["CaseCheck", "SelfCheck", "report", "selfcheck"]
