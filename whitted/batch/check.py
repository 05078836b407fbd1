"""An assignment checked before anything is rendered: every problem and every warning of every case, in one run.

``whitted check`` prints this; ``whitted golden`` runs it first and renders
nothing while it finds a problem (or, with ``--strict``, a warning). Per case:
the scene compiles with the case's variants and settings (every compile error
of every prim), its compile warnings (attributes that nothing read, with the
nearest valid name; prims whitted skips), USD's validators, files outside the
assignment folder, probes inside the image, variants that change nothing
(a local opinion overriding the variant's), and what the probes judge
(:mod:`whitted.batch.probes`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from .assignment import ASSIGNMENT_FILE, Assignment, Case, read_assignment


@dataclass
class CaseCheck:
    """One case checked: its ``problems`` and ``warnings`` (each a full sentence), the compiled ``scene``, its coverage."""

    case: Case
    problems: list = field(default_factory=list)
    warnings: list = field(default_factory=list)
    scene: object = None
    coverage: object = None  # whitted.batch.probes.ProbeReport


@dataclass
class AssignmentCheck:
    """The whole assignment checked: the problems of ``assignment.toml`` itself and each case's check."""

    folder: Path
    assignment: Assignment | None
    problems: list = field(default_factory=list)
    cases: list = field(default_factory=list)

    def all_problems(self, strict: bool = False) -> list[str]:
        """Every problem; with ``strict``, every warning too (as ``--strict`` makes them errors)."""
        found = list(self.problems) + [p for c in self.cases for p in c.problems]
        if strict:
            found += [w for c in self.cases for w in c.warnings]
        return found

    def all_warnings(self) -> list[str]:
        return [w for c in self.cases for w in c.warnings]


def check_assignment(folder, *, coverage: bool = True) -> AssignmentCheck:
    """Check the assignment at ``folder`` (the folder or its ``assignment.toml``): see the module's docstring.

    ``coverage`` also traces each case's probes for what they judge and whether they are robust.
    Never raises for the assignment's contents.
    """
    assignment, problems = read_assignment(folder)
    result = AssignmentCheck(Path(folder), assignment, list(problems))
    if assignment is None:
        return result
    result.folder = assignment.folder
    for case in assignment.cases:
        checked = check_case(assignment, case)
        if coverage and checked.scene is not None and not checked.problems:
            checked.coverage = case_coverage(checked.scene, case)
            checked.warnings += [f"{ASSIGNMENT_FILE}: {case.key}: {w}" for w in checked.coverage.warnings]
        result.cases.append(checked)
    return result


def case_problems(assignment: Assignment, case: Case) -> list[str]:
    """Every problem of ``case`` found by compiling its scene (see :func:`check_case`)."""
    return check_case(assignment, case).problems


def case_scene(assignment: Assignment, case: Case):
    """``(problems, scene)``: :func:`case_problems`, and the compiled scene at the case's settings (None if it failed)."""
    checked = check_case(assignment, case)
    return checked.problems, checked.scene


def check_case(assignment: Assignment, case: Case) -> CaseCheck:
    """Compile ``case``'s scene and check it: every problem and warning, each naming the case and the value."""
    import warnings as python_warnings

    from whitted.compiler.inputs import ineffective_variants
    from whitted.compiler.stage import open_stage
    from whitted.compiler.validation import usd_validation_errors
    from whitted.core.diagnostics import CompileError
    from whitted.core.ir import IRError
    from whitted.options import settings_changes
    from whitted.scene_files import load_scene

    from .golden import case_inputs

    where = f"{ASSIGNMENT_FILE}: {case.key}"
    checked = CaseCheck(case)
    path = assignment.scene_path(case)
    try:
        with python_warnings.catch_warnings():
            python_warnings.simplefilter("ignore")  # the compile warnings are in scene.warnings, reported below
            scene = load_scene(path, case.variants or None)
        asked = {k: v for k, v in case.settings.items() if k != "precision"}
        scene = scene.with_settings(**settings_changes(**asked))
    except CompileError as exc:
        checked.problems += [f"{where}, scene: {case.scene!r}: {d}" for d in exc.diagnostics]
        return checked
    except IRError as exc:
        checked.problems.append(f"{where}: {exc}")
        return checked
    checked.scene = scene
    checked.warnings += [f"{where}, scene: {case.scene!r}: {w}" for w in scene.warnings]
    stage = open_stage(path, case.variants or None)
    checked.problems += [f"{where}, scene: {case.scene!r}: {d}" for d in usd_validation_errors(stage)]
    for variant_set, message in ineffective_variants(path, tuple(case.variants)):
        checked.warnings.append(f"{where}, variants: {variant_set!r}: {message}")
    try:
        case_inputs(assignment, case)
    except ValueError as exc:
        checked.problems.append(f"{where}, scene: {exc}")
    s = scene.settings
    for x, y in case.probes:
        if not (x < s.width and y < s.height):
            checked.problems.append(f"{where}, probes: [{x}, {y}] is outside the {s.width}x{s.height} image")
    return checked


def case_coverage(scene, case: Case):
    """What the probes of ``case`` judge and whether they are robust (:func:`whitted.batch.probes.case_probe_report`)."""
    from .probes import case_probe_report

    return case_probe_report(scene, [tuple(p) for p in case.probes], scene.features)
