"""Ray-tree credit: a student's snapshot against the golden one, concept by concept.

:func:`grade_trees` diffs the two documents (:mod:`whitted.grader.tree_diff`),
turns the matched rays into *checks*, one per golden fact a concept is
judged on, and gives each concept the share of its checks that pass; the
diagnoses (:mod:`whitted.grader.tree_diagnoses`) say in words why checks
failed. The rules are documented in ``docs/grading.md`` ("Ray-tree credit
and diagnoses").
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .diagnosis import Diagnosis
from .tree_diagnoses import diagnose
from .tree_diff import SHADOW_MARK, RayMatch, Tolerances, TreeDiff, diff_trees, ray_at

TREE_CONCEPTS = ("primary", "local", "shadows", "reflection", "refraction", "depth", "csg", "textures")
"""The concepts a ray tree is graded on, in report order."""

GEOMETRY_PROBLEMS = frozenset({"direction", "point", "normal", "entering", "self_hit"})
"""Problems that make a ray wrong where it goes or what it hits."""
SECONDARY_PROBLEMS = GEOMETRY_PROBLEMS | {"weight"}
"""Problems that make a reflected or refracted ray wrong."""
CSG_PROBLEMS = frozenset({"point", "normal", "entering"})


@dataclass(frozen=True)
class Check:
    """One golden fact a concept is judged on, and whether the student's tree has it."""

    concept: str
    path: str
    passed: bool
    reason: str = ""  # why it failed: a status or the problems found


@dataclass
class TreeGrade:
    """The result of :func:`grade_trees`.

    ``credit``: concept -> share of its checks passed, in [0, 1], for the
    concepts the case exercises and the golden trees show; ``unjudged``: the
    concepts the case exercises but its probes never reach (no credit either
    way); ``checks``: concept -> (passed, judged); ``matched_rays`` of
    ``golden_rays`` (shadow rays not counted) are ``ok``; ``ray_status`` and
    ``shadow_status``: golden path -> status (see
    :class:`whitted.grader.tree_diff.RayMatch`); ``extra_rays``: paths of the
    student's rays that the golden tree does not have.
    """

    credit: dict
    diagnoses: list
    matched_rays: int
    golden_rays: int
    ray_status: dict
    shadow_status: dict
    extra_rays: list
    checks: dict
    unjudged: tuple = ()
    diff: TreeDiff | None = field(default=None, repr=False)

    def to_json(self) -> dict:
        """The grade as JSON-ready data (without the diff itself)."""
        return {
            "credit": self.credit,
            "checks": {concept: list(counts) for concept, counts in self.checks.items()},
            "unjudged": list(self.unjudged),
            "matched_rays": self.matched_rays,
            "golden_rays": self.golden_rays,
            "ray_status": self.ray_status,
            "shadow_status": self.shadow_status,
            "extra_rays": self.extra_rays,
            "diagnoses": [d.to_json() for d in self.diagnoses],
        }


def grade_trees(
    golden: dict,
    student: dict | None,
    *,
    features: tuple[str, ...] = (),
    tolerances: Tolerances | dict | None = None,
    case: str = "",
) -> TreeGrade:
    """Credit per concept and diagnoses for ``student``'s snapshot against ``golden``'s.

    ``golden``, ``student``: validated snapshot documents
    (:func:`whitted.core.trace_format.loads`); ``student`` None means the
    tree was not submitted (no tree credit, one ``missing-tree`` diagnosis).
    ``features``: what the case exercises (the golden manifest's
    ``features``); empty means "infer from the golden tree". ``tolerances``:
    a :class:`Tolerances` or a mapping overriding its defaults. ``case``
    fills the diagnoses' ``case``.
    """
    diff = diff_trees(golden, student, tolerances)
    exercised = exercised_concepts(golden, features)
    checks = concept_checks(diff)
    counts, credit, unjudged = {}, {}, []
    for concept in TREE_CONCEPTS:
        if concept not in exercised:
            continue
        own = [c for c in checks if c.concept == concept]
        if not own:
            unjudged.append(concept)
            continue
        passed = sum(c.passed for c in own)
        counts[concept] = (passed, len(own))
        credit[concept] = passed / len(own)
    diagnoses = diagnose(diff, student is None, checks, credit)
    golden_rays = diff.golden_rays()
    return TreeGrade(
        credit=credit,
        diagnoses=[d.for_case(case) for d in diagnoses],
        matched_rays=sum(m.status in ("ok", "edge") for m in golden_rays),
        golden_rays=len(golden_rays),
        ray_status={m.path: m.status for m in golden_rays},
        shadow_status={s.path: s.status for s in diff.shadows if s.golden is not None},
        extra_rays=[m.path for m in diff.extra_rays()] + [s.path for s in diff.shadows if s.golden is None],
        checks=counts,
        unjudged=tuple(unjudged),
        diff=diff,
    )


def exercised_concepts(golden: dict, features: tuple[str, ...]) -> set[str]:
    """The concepts a case is graded on: ``primary`` and ``local`` always; the rest by ``features``
    (recursion, i.e. ``depth``, with ``reflection`` or ``refraction``), or by what the golden tree
    holds when ``features`` is empty."""
    if not features:
        features = inferred_features(golden)
    concepts = {"primary", "local"}
    concepts.update(c for c in ("shadows", "reflection", "refraction", "csg", "textures") if c in features)
    if "reflection" in features or "refraction" in features:
        concepts.add("depth")
    return concepts


def inferred_features(golden: dict) -> tuple[str, ...]:
    """The features a golden document shows: shadow rays, reflected and refracted rays, CSG hits."""
    from whitted.core.trace_format import iter_rays

    found = set()
    for probe in golden["probes"]:
        for ray in iter_rays(probe):
            found.add(ray["kind"])
            if ray["hit"] is not None:
                if ray["hit"]["shadows"]:
                    found.add("shadows")
                if "csg" in ray["hit"]:
                    found.add("csg")
    return tuple(sorted({"reflected": "reflection", "refracted": "refraction"}.get(k, k) for k in found))


def _depth_limited(match: RayMatch, max_depth: int | None) -> bool:
    """A golden ray of the last generation missing under a student ray that spawned nothing: the depth's doing."""
    return (
        max_depth is not None
        and match.depth == max_depth
        and match.status == "missing"
        and match.parent is not None
        and not match.parent.student["children"]
    )


def _reason(match) -> str:
    return match.status if not match.problems else f"{match.status}: {', '.join(sorted(match.problems))}"


def concept_checks(diff: TreeDiff) -> list[Check]:
    """Every check of every concept (see ``docs/grading.md``), from the matched rays."""
    checks: list[Check] = []
    max_depth = diff.max_depth
    for m in diff.rays:
        g = m.golden
        if g is None:
            # An extra ray under a compared parent: the student spawned what the golden did not.
            # Beyond the depth limit it is the depth check's (its parent's children).
            if m.parent is not None and m.parent.compared and m.parent.golden is not None:
                if max_depth is None or m.depth <= max_depth:
                    checks.append(Check(m.kind.replace("reflected", "reflection").replace("refracted", "refraction"), m.path, False, "extra"))
            continue
        if m.status == "unmatched":
            continue
        # A CSG solid's normal and inside/outside are the csg concept's (a cavity's normal not
        # flipped shows nowhere else); the ray that hit it is judged on the rest.
        problems = m.problems.keys() - (CSG_PROBLEMS - {"point"} if g["hit"] is not None and "csg" in g["hit"] else set())
        if m.kind == "primary":
            ok = m.status == "edge" or m.compared and not (GEOMETRY_PROBLEMS & problems)
            checks.append(Check("primary", m.path, ok, "" if ok else _reason(m)))
        elif not _depth_limited(m, max_depth):
            concept = "reflection" if m.kind == "reflected" else "refraction"
            ok = m.status == "edge" or m.compared and not (SECONDARY_PROBLEMS & problems)
            if ok and m.kind == "reflected" and "composition" in m.parent.problems:
                ok = False
            checks.append(Check(concept, m.path, ok, "" if ok else _reason(m) if not m.compared or m.problems else "composition"))
        if max_depth is not None and m.depth == max_depth:
            if m.compared:
                spawned = bool(m.student["children"])
                checks.append(Check("depth", m.path, not spawned, "spawned rays beyond the depth limit" if spawned else ""))
            elif m.status == "missing" and m.parent is not None and m.parent.compared:
                checks.append(Check("depth", m.path, False, "missing at the depth limit"))
        if g["hit"] is None:
            continue
        if "csg" in g["hit"] and m.status in ("ok", "mismatch", "wrong-hit", "off-course"):
            ok = m.compared and not (CSG_PROBLEMS & m.problems.keys())
            checks.append(Check("csg", m.path, ok, "" if ok else _reason(m)))
        if not m.compared:
            continue
        if g["hit"].get("total_internal_reflection"):
            # Total internal reflection: no refracted ray, and the reflected one takes kr + kt.
            # (A reflected weight above the golden one is the reflection's fault, not this.)
            reflected = next((c for c in m.children if c.kind == "reflected"), None)
            lost = reflected is not None and (
                reflected.student is None
                or float(reflected.golden["weight"]) - float(reflected.student["weight"]) > diff.tolerances.weight
            )
            ok = not any(c["kind"] == "refracted" for c in m.student["children"]) and not lost
            checks.append(Check("refraction", m.path, ok, "" if ok else "no total internal reflection"))
        shadows_agree = all(s.status == "ok" for s in m.shadows)
        if shadows_agree:
            ok = "local" not in m.problems
            for concept in ("local", "textures"):
                checks.append(Check(concept, m.path, ok, "" if ok else "local colour"))
        for s in m.shadows:
            ok = s.status in ("ok", "edge")
            checks.append(Check("shadows", s.path, ok, "" if ok else s.status if not s.problems else f"{s.status}: {', '.join(sorted(s.problems))}"))
    return checks


def mismatched_paths(grade: TreeGrade) -> dict[str, str]:
    """Path -> status of every golden ray and shadow ray that did not match, and of the student's extra rays.

    For drawing the diff over the golden tree: :func:`whitted.grader.tree_diff.ray_at`
    finds each path's ray in the golden document (extra rays are in the student's).
    """
    found = {path: status for path, status in grade.ray_status.items() if status not in ("ok", "edge")}
    found.update({path: status for path, status in grade.shadow_status.items() if status not in ("ok", "edge")})
    found.update({path: "extra" for path in grade.extra_rays})
    return found


__all__ = [
    "Check", "Diagnosis", "SHADOW_MARK", "TREE_CONCEPTS", "Tolerances", "TreeGrade",
    "concept_checks", "exercised_concepts", "grade_trees", "mismatched_paths", "ray_at",
]
