"""The checks of a case that need its scene: it compiles, passes USD's validators, its files and probes fit."""

from __future__ import annotations

from .assignment import ASSIGNMENT_FILE, Assignment, Case


def case_problems(assignment: Assignment, case: Case) -> list[str]:
    """Every problem of ``case`` found by compiling its scene, each naming the case's key and the value.

    The scene must compile (with the case's variants and settings), pass USD's
    validators (each error names its validator), read no file outside the
    assignment folder, and every probe must be a pixel of the image.
    """
    return case_scene(assignment, case)[0]


def case_scene(assignment: Assignment, case: Case):
    """``(problems, scene)``: :func:`case_problems`, and the compiled scene at the case's settings (None if it failed)."""
    from whitted.compiler.validation import usd_validation_errors
    from whitted.compiler.stage import open_stage
    from whitted.core.diagnostics import CompileError
    from whitted.core.ir import IRError
    from whitted.options import settings_changes
    from whitted.scene_files import load_scene

    from .golden import case_inputs

    where = f"{ASSIGNMENT_FILE}: {case.key}"
    path = assignment.scene_path(case)
    try:
        scene = load_scene(path, case.variants or None)
        asked = {k: v for k, v in case.settings.items() if k != "precision"}
        scene = scene.with_settings(**settings_changes(**asked))
    except CompileError as exc:
        return [f"{where}.scene: {case.scene!r}: {d}" for d in exc.diagnostics], None
    except IRError as exc:
        return [f"{where}: {exc}"], None
    problems = [f"{where}.scene: {case.scene!r}: {d}" for d in usd_validation_errors(open_stage(path, case.variants or None))]
    try:
        case_inputs(assignment, case)
    except ValueError as exc:
        problems.append(f"{where}.scene: {exc}")
    s = scene.settings
    for x, y in case.probes:
        if not (x < s.width and y < s.height):
            problems.append(f"{where}.probes: [{x}, {y}] is outside the {s.width}x{s.height} image")
    return problems, scene


def case_coverage(scene, case: Case):
    """What the probes of ``case`` judge and whether they are robust (:func:`whitted.batch.probes.case_probe_report`)."""
    from .probes import case_probe_report

    return case_probe_report(scene, [tuple(p) for p in case.probes], scene.features)
