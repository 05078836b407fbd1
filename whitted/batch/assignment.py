"""The assignment folder: ``assignment.toml`` read (``tomllib``), checked and expanded into cases.

The format is documented in ``docs/assignments.md``. Reading checks everything
that needs no scene: unknown keys, types and ranges, case names, duplicate
names, scene paths that leave the folder or do not exist. Every problem is
collected and raised together as :class:`AssignmentError`, each message naming
the key (``cases[2].probes``) and the value. :func:`expand_variants` turns a
case with ``expand = "SET"`` into one case per variant (it opens the scene);
what needs the compiled scene (probes inside the image) is checked by
``whitted check`` and by the worker that renders a case.
"""

from __future__ import annotations

import hashlib
import re
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

from whitted.scene_files import USD_SUFFIXES
from whitted.core.ir import SHADOW_RULES, TEXTURE_FILTERS

ASSIGNMENT_FILE = "assignment.toml"
CASE_NAME = re.compile(r"[a-z0-9_-]+")
PRECISIONS = ("float64", "float32")

# Render settings by their names in assignment.toml (the command's option names):
# a check of the value, and what the check says it wants.
SETTINGS = {
    "width": (lambda v: _is_int(v) and 1 <= v <= 16384, "a whole number from 1 to 16384"),
    "height": (lambda v: _is_int(v) and 1 <= v <= 16384, "a whole number from 1 to 16384"),
    "spp": (lambda v: _is_int(v) and 1 <= v <= 4096, "a whole number of samples per pixel from 1 to 4096"),
    "depth": (lambda v: _is_int(v) and 1 <= v <= 64, "a whole number from 1 to 64"),
    "seed": (lambda v: _is_int(v) and 0 <= v < 2**63, "a whole number >= 0"),
    "precision": (lambda v: v in PRECISIONS, f"one of {', '.join(PRECISIONS)}"),
    "shadow_rule": (lambda v: v in SHADOW_RULES, f"one of {', '.join(SHADOW_RULES)}"),
    "texture_filter": (lambda v: v in ("",) + TEXTURE_FILTERS, f"\"\" (each texture's own) or one of {', '.join(TEXTURE_FILTERS)}"),
}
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


def load_assignment(folder: str | Path) -> Assignment:
    """Read and check ``folder/assignment.toml``; raise :class:`AssignmentError` listing every problem."""
    folder = Path(folder)
    toml_path = folder / ASSIGNMENT_FILE
    if not toml_path.is_file():
        raise AssignmentError([f"{folder}: not an assignment folder (no {ASSIGNMENT_FILE})"])
    raw = toml_path.read_bytes()
    try:
        data = tomllib.loads(raw.decode("utf-8"))
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise AssignmentError([f"{toml_path}: not valid TOML: {exc}"]) from None
    problems: list[str] = []
    where = ASSIGNMENT_FILE
    for key in data:
        if key not in TOP_KEYS:
            problems.append(f"{where}: unknown key {key!r} (the keys are {', '.join(TOP_KEYS)})")
    title = data.get("title")
    if not isinstance(title, str) or not title.strip():
        problems.append(f"{where}: title must be a non-empty string, got {title!r}")
    defaults = data.get("defaults", {})
    if not isinstance(defaults, dict):
        problems.append(f"{where}: defaults must be a table, got {defaults!r}")
        defaults = {}
    for key, value in defaults.items():
        problems.extend(_setting_problems(f"{where}: defaults", key, value, allowed=SETTINGS))
    rubric = data.get("rubric", {})
    if not isinstance(rubric, dict):
        problems.append(f"{where}: rubric must be a table, got {rubric!r}")
        rubric = {}
    raw_cases = data.get("cases")
    if not isinstance(raw_cases, list) or not raw_cases or not all(isinstance(c, dict) for c in raw_cases):
        problems.append(f"{where}: cases must be one or more [[cases]] tables, got {raw_cases!r}")
        raw_cases = []
    cases = [case for index, table in enumerate(raw_cases) if (case := _read_case(folder, index, table, defaults, problems))]
    problems.extend(duplicate_name_problems(cases))
    if problems:
        raise AssignmentError(problems)
    return Assignment(folder, title, tuple(cases), rubric, hashlib.sha256(raw).hexdigest())


def _read_case(folder: Path, index: int, table: dict, defaults: dict, problems: list[str]) -> Case | None:
    key = f"cases[{index}]"
    where = f"{ASSIGNMENT_FILE}: {key}"
    before = len(problems)
    for name in table:
        if name not in CASE_KEYS:
            problems.append(f"{where}: unknown key {name!r} (a case's keys are {', '.join(CASE_KEYS)})")
    name = table.get("name")
    if not isinstance(name, str) or not CASE_NAME.fullmatch(name):
        problems.append(f"{where}.name: {name!r} must be made of a-z, 0-9, _ and - only")
    scene = table.get("scene")
    problems.extend(_scene_problems(folder, f"{where}.scene", scene))
    probes = table.get("probes", [])
    if not (isinstance(probes, list) and all(isinstance(p, list) and len(p) == 2 and all(_is_int(v) and v >= 0 for v in p) for p in probes)):
        problems.append(f"{where}.probes: {probes!r} must be a list of [x, y] pixels, whole numbers >= 0")
        probes = []
    seen = [tuple(p) for p in probes]
    for pixel in sorted({p for p in seen if seen.count(p) > 1}):
        problems.append(f"{where}.probes: pixel {list(pixel)} is listed twice")
    points = table.get("points", 1)
    if isinstance(points, bool) or not isinstance(points, (int, float)) or not points >= 0 or points == float("inf"):
        problems.append(f"{where}.points: {points!r} must be a number >= 0")
    variants = table.get("variants", {})
    if not isinstance(variants, dict) or not all(isinstance(v, str) and v for v in variants.values()):
        problems.append(f"{where}.variants: {variants!r} must be a table of variant set = \"variant\"")
        variants = {}
    expand = table.get("expand")
    if expand is not None and (not isinstance(expand, str) or not expand):
        problems.append(f"{where}.expand: {expand!r} must be the name of a variant set")
    elif expand is not None and expand in variants:
        problems.append(f"{where}.expand: {expand!r} is also selected in variants ({variants[expand]!r}); give one or the other")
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
        return [f"{where}: unknown setting {key!r} (the settings are {', '.join(allowed)})"]
    check, wanted = allowed[key]
    return [] if check(value) else [f"{where}.{key}: {value!r} must be {wanted}"]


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
            problems.append(f"{ASSIGNMENT_FILE}: {case.key}.name: {case.name!r} is already the name of {first[case.name]}")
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
        where = f"{ASSIGNMENT_FILE}: {case.key}.expand"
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


__all__ = ["ASSIGNMENT_FILE", "Assignment", "AssignmentError", "Case", "SETTINGS", "expand_variants", "load_assignment"]
