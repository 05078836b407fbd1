"""The assignment folder: ``assignment.toml`` read (``tomllib``), checked and expanded into cases.

The format is documented in ``docs/assignments.md``. Reading checks everything
that needs no scene: unknown keys (with the nearest valid name), types and
ranges, case names, duplicate names, scene paths that leave the folder or do
not exist, the rubric. Every problem is collected and raised together as
:class:`AssignmentError`, each message naming the case by its name and its
place (``case "walls" (cases[2]), probes``) and the value.
:func:`expand_variants` turns a case with ``expand = "SET"`` into one case per
variant (it opens the scene); :func:`read_assignment` does both and returns
every problem of both steps at once, with the cases that could be read. What
needs the compiled scene (probes inside the image, compile errors and
warnings) is checked by :mod:`whitted.batch.check`.
"""

from __future__ import annotations

import difflib
import hashlib
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from whitted.core.ir.settings import SETTINGS as RENDER_SETTINGS
from whitted.scene_files import USD_SUFFIXES

ASSIGNMENT_FILE = "assignment.toml"
CASE_NAME = re.compile(r"[a-z0-9_-]+")

SETTINGS = {setting.name: setting for setting in RENDER_SETTINGS if setting.toml}
"""The render settings assignment.toml may give, by their names there (the command's option names), as declared."""
TOP_KEYS = ("title", "defaults", "cases", "rubric")
CASE_KEYS = ("name", "scene", "probes", "points", "variants", "expand", *SETTINGS)


class AssignmentError(ValueError):
    """An assignment folder with problems; ``problems`` lists every one, each naming its key and value."""

    def __init__(self, problems: list[str]):
        self.problems = list(problems)
        super().__init__("\n".join(self.problems))


@dataclass(frozen=True)
class Case:
    """One golden to render: a scene of the assignment folder with its settings and probe pixels.

    ``scene`` is relative to the assignment folder (``/``-separated);
    ``settings`` holds the render settings the assignment gives (defaults,
    overridden by the case) by their assignment.toml names; ``probes`` are
    ``(x, y)`` pixels, ``(0, 0)`` the top-left; ``key`` names where the case
    was written (``cases[3]``) for messages.
    """

    name: str
    scene: str
    settings: dict
    probes: tuple[tuple[int, int], ...] = ()
    points: float = 1
    variants: dict = field(default_factory=dict)
    expand: str | None = None
    key: str = ""


@dataclass(frozen=True)
class Assignment:
    """An assignment folder read: its title, rubric table (as written), cases, and the hash of assignment.toml."""

    folder: Path
    title: str
    cases: tuple[Case, ...]
    rubric: dict
    sha256: str

    def scene_path(self, case: Case) -> Path:
        return self.folder / case.scene


def assignment_folder(path: str | Path) -> Path:
    """The assignment folder ``path`` names: the folder itself, or the folder of its ``assignment.toml``.

    Raises :class:`AssignmentError` when it is neither.
    """
    path = Path(path)
    if path.is_file() and path.name == ASSIGNMENT_FILE:
        return path.parent
    if path.is_file():
        raise AssignmentError([f"{path}: a file, not an assignment folder: give the folder that holds {ASSIGNMENT_FILE}"])
    if not (path / ASSIGNMENT_FILE).is_file():
        what = "no such folder" if not path.exists() else f"not an assignment folder (no {ASSIGNMENT_FILE} in it)"
        raise AssignmentError([f"{path}: {what}"])
    return path


def load_assignment(folder: str | Path) -> Assignment:
    """Read and check ``folder/assignment.toml``; raise :class:`AssignmentError` listing every problem."""
    assignment, problems = _load(folder)
    if problems:
        raise AssignmentError(problems)
    return assignment


def read_assignment(folder: str | Path) -> tuple[Assignment | None, list[str]]:
    """``folder/assignment.toml`` read and its ``expand`` cases expanded, with every problem of both steps.

    Never raises for the assignment's contents: the cases that could be read
    (expanded) come back with the problems, so that one run reports
    everything. The assignment is None only when the file cannot be read at all.
    """
    try:
        assignment, problems = _load(folder, keep_going=True)
    except AssignmentError as exc:
        return None, exc.problems
    try:
        expanded = expand_variants(assignment)
    except AssignmentError as exc:
        problems += exc.problems
        expanded = _expanded_where_possible(assignment)
    return expanded, problems


def _expanded_where_possible(assignment: Assignment) -> Assignment:
    """The cases that expand without a problem (the others left out): what the checks can still go on with."""
    cases = []
    for case in assignment.cases:
        try:
            cases.extend(expand_variants(Assignment(assignment.folder, assignment.title, (case,), {}, "")).cases)
        except AssignmentError:
            continue
    names = [c.name for c in cases]
    cases = [c for c in cases if names.count(c.name) == 1]
    return Assignment(assignment.folder, assignment.title, tuple(cases), assignment.rubric, assignment.sha256)


def _load(folder: str | Path, keep_going: bool = False) -> tuple[Assignment, list[str]]:
    folder = assignment_folder(folder)
    toml_path = folder / ASSIGNMENT_FILE
    raw = toml_path.read_bytes()
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise AssignmentError([f"{toml_path}: not valid TOML: {exc}"]) from None
    problems: list[str] = []
    where = ASSIGNMENT_FILE
    for key in data:
        if key not in TOP_KEYS:
            problems.append(f"{where}: unknown key {key!r}{_nearest(key, TOP_KEYS)} (the keys are {', '.join(TOP_KEYS)})")
    title = data.get("title")
    if title is None:
        problems.append(f'{where}: no title: give the assignment one (title = "Assignment 4: ...")')
    elif not isinstance(title, str) or not title.strip():
        problems.append(f"{where}: title must be a non-empty string, got {title!r}")
    defaults = data.get("defaults", {})
    if not isinstance(defaults, dict):
        problems.append(f"{where}: defaults must be a table, got {defaults!r}")
        defaults = {}
    for key, value in defaults.items():
        problems.extend(_setting_problems(f"{where}: defaults", key, value, allowed=SETTINGS))
    defaults = {k: v for k, v in defaults.items() if not _setting_problems("", k, v, allowed=SETTINGS)}  # the cases go on with the valid ones
    rubric = data.get("rubric", {})
    if not isinstance(rubric, dict):
        problems.append(f"{where}: rubric must be a table, got {rubric!r}")
        rubric = {}
    else:
        problems.extend(_rubric_problems(rubric))
    raw_cases = data.get("cases")
    if not isinstance(raw_cases, list) or not raw_cases or not all(isinstance(c, dict) for c in raw_cases):
        problems.append(f"{where}: cases must be one or more [[cases]] tables, got {raw_cases!r}")
        raw_cases = []
    cases = [case for index, table in enumerate(raw_cases) if (case := _read_case(folder, index, table, defaults, problems))]
    problems.extend(duplicate_name_problems(cases))
    if problems and not keep_going:
        raise AssignmentError(problems)
    first = {}
    unique = [first.setdefault(c.name, c) for c in cases if c.name not in first]
    return Assignment(folder, title if isinstance(title, str) else "", tuple(unique), rubric, hashlib.sha256(raw).hexdigest()), problems


def _rubric_problems(rubric: dict) -> list[str]:
    """The problems of the ``[rubric]`` table, by the grader's own rules (an unknown key with the nearest valid one)."""
    from whitted.grader.rubric import RubricError, make_rubric

    try:
        make_rubric(rubric, source=f"{ASSIGNMENT_FILE}: rubric")
    except RubricError as exc:
        return [str(exc)]
    return []


def _nearest(name: str, choices) -> str:
    close = difflib.get_close_matches(str(name), list(choices), n=1)
    return f" (did you mean {close[0]!r}?)" if close else ""


def case_where(index: int, name) -> str:
    """How messages name a case: by its name and its place in the file (``case "walls" (cases[2])``)."""
    return f"case {name!r} (cases[{index}])" if isinstance(name, str) and name else f"cases[{index}]"


def _read_case(folder: Path, index: int, table: dict, defaults: dict, problems: list[str]) -> Case | None:
    name = table.get("name")
    key = case_where(index, name)
    where = f"{ASSIGNMENT_FILE}: {key}"
    before = len(problems)
    for unknown in table:
        if unknown not in CASE_KEYS:
            problems.append(f"{where}: unknown key {unknown!r}{_nearest(unknown, CASE_KEYS)} (a case's keys are {', '.join(CASE_KEYS)})")
    if not isinstance(name, str) or not CASE_NAME.fullmatch(name):
        problems.append(f"{where}, name: {name!r} must be made of a-z, 0-9, _ and - only")
    scene = table.get("scene")
    problems.extend(_scene_problems(folder, f"{where}, scene", scene))
    probes = table.get("probes", [])
    if not (isinstance(probes, list) and all(isinstance(p, list) and len(p) == 2 and all(_is_int(v) and v >= 0 for v in p) for p in probes)):
        problems.append(f"{where}, probes: {probes!r} must be a list of [x, y] pixels, whole numbers >= 0")
        probes = []
    seen = [tuple(p) for p in probes]
    for pixel in sorted({p for p in seen if seen.count(p) > 1}):
        problems.append(f"{where}, probes: pixel {list(pixel)} is listed twice")
    points = table.get("points", 1)
    if isinstance(points, bool) or not isinstance(points, (int, float)) or not points >= 0 or points == float("inf"):
        problems.append(f"{where}, points: {points!r} must be a number >= 0")
    variants = table.get("variants", {})
    if not isinstance(variants, dict) or not all(isinstance(v, str) and v for v in variants.values()):
        problems.append(f"{where}, variants: {variants!r} must be a table of variant set = \"variant\"")
        variants = {}
    expand = table.get("expand")
    if expand is not None and (not isinstance(expand, str) or not expand):
        problems.append(f"{where}, expand: {expand!r} must be the name of a variant set")
    elif expand is not None and expand in variants:
        problems.append(f"{where}, expand: {expand!r} is also selected in variants ({variants[expand]!r}); give one or the other")
    settings = dict(defaults)
    for setting, value in table.items():
        if setting in SETTINGS:
            problems.extend(_setting_problems(where, setting, value, allowed=SETTINGS))
            settings[setting] = value
    if len(problems) > before:
        return None
    return Case(
        name=name, scene=Path(scene).as_posix(), settings=settings, probes=tuple(tuple(p) for p in probes),
        points=points, variants=dict(variants), expand=expand, key=key,
    )


def _setting_problems(where: str, key: str, value, allowed: dict) -> list[str]:
    if key not in allowed:
        return [f"{where}: unknown setting {key!r}{_nearest(key, allowed)} (the settings are {', '.join(allowed)})"]
    setting = allowed[key]
    return [] if setting.accepts(value) else [f"{where}, {key}: {value!r} must be {setting.rule}"]


def _scene_problems(folder: Path, where: str, scene) -> list[str]:
    if not isinstance(scene, str) or not scene:
        return [f"{where}: {scene!r} must be the path of a USD file in the assignment folder"]
    path = Path(scene)
    if path.is_absolute() or not (folder / path).resolve().is_relative_to(folder.resolve()):
        return [f"{where}: {scene!r} leaves the assignment folder; scenes must be inside it"]
    if path.suffix.lower() not in USD_SUFFIXES:
        return [f"{where}: {scene!r} is not a USD file ({', '.join(USD_SUFFIXES)})"]
    if not (folder / path).is_file():
        return [f"{where}: {scene!r}: no such scene in the assignment folder"]
    return []


def duplicate_name_problems(cases) -> list[str]:
    first: dict[str, str] = {}
    problems = []
    for case in cases:
        if case.name in first:
            problems.append(f"{ASSIGNMENT_FILE}: {case.key}, name: {case.name!r} is already the name of {first[case.name]}")
        else:
            first[case.name] = case.key
    return problems


def expand_variants(assignment: Assignment) -> Assignment:
    """The assignment with each ``expand = "SET"`` case replaced by one case per variant of SET.

    Case ``name`` with variants ``one`` and ``two`` becomes ``name-one`` and
    ``name-two``, each selecting its variant. Opens each such scene with USD.
    Raises :class:`AssignmentError` for a missing variant set, a variant
    whose name cannot be part of a case name, or names that collide.
    """
    from whitted.compiler.inputs import variant_names
    from whitted.core.diagnostics import CompileError

    problems: list[str] = []
    cases: list[Case] = []
    for case in assignment.cases:
        if case.expand is None:
            cases.append(case)
            continue
        where = f"{ASSIGNMENT_FILE}: {case.key}, expand"
        try:
            names = variant_names(assignment.scene_path(case), case.expand)
        except (ValueError, CompileError) as exc:
            problems.append(f"{where}: {case.expand!r}: {exc}")
            continue
        for variant in names:
            name = f"{case.name}-{variant}"
            if not CASE_NAME.fullmatch(name):
                problems.append(f"{where}: variant {variant!r} of {case.expand!r} would make the case name {name!r}, not [a-z0-9_-]+")
                continue
            cases.append(Case(
                name=name, scene=case.scene, settings=case.settings, probes=case.probes, points=case.points,
                variants={**case.variants, case.expand: variant}, expand=None, key=f"{case.key} ({case.expand}={variant})",
            ))
    problems.extend(duplicate_name_problems(cases))
    if problems:
        raise AssignmentError(problems)
    return Assignment(assignment.folder, assignment.title, tuple(cases), assignment.rubric, assignment.sha256)


def _is_int(value) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


__all__ = ["ASSIGNMENT_FILE", "Assignment", "AssignmentError", "Case", "SETTINGS", "assignment_folder", "case_where",
           "expand_variants", "load_assignment", "read_assignment"]
