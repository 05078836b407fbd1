"""Ray-tree credit: a student's snapshot against the golden one, concept by concept.

:func:`grade_trees` runs the pipeline of ``docs/grading.md`` ("Ray-tree credit
and diagnoses"):

1. the diff (:mod:`whitted.grader.tree_diff`) matches the student's rays to
   the golden ones and records what differs;
2. the checks (:mod:`whitted.grader.tree_checks`), one per golden fact a
   concept is judged on, pass or fail;
3. the root causes (:mod:`whitted.grader.tree_diagnoses`) name the bugs, and
   each says which rays its bug explains; a failed check it explains in
   another concept is a follow-on, not counted there;
4. each concept's credit is the share of its remaining checks that pass, and
   a concept that lost credit with no root cause of its own gets the
   concept's fallback diagnosis, unless its losses are all knock-ons of
   another concept's unexplained failure (that concept's diagnosis names them).
"""

from __future__ import annotations

from dataclasses import dataclass, field

from .diagnosis import Diagnosis
from .tree_checks import RAY_CONCEPT, TREE_CONCEPTS, Check, concept_checks
from .tree_diagnoses import Finding, fallback, root_causes
from .tree_diff import SHADOW_MARK, Tolerances, TreeDiff, diff_trees, ray_at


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
    student's rays that the golden tree does not have; ``follow_ons``: how
    many failed checks a root cause explained away, by concept.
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
    follow_ons: dict = field(default_factory=dict)
    failed_checks: list = field(default_factory=list, repr=False)
    diff: TreeDiff | None = field(default=None, repr=False)

    def to_json(self) -> dict:
        """The grade as JSON-ready data (without the diff itself)."""
        return {
            "credit": self.credit,
            "checks": {concept: list(counts) for concept, counts in self.checks.items()},
            "unjudged": list(self.unjudged),
            "follow_ons": self.follow_ons,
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
    findings = root_causes(diff, student is None)
    checks, follow_ons = [], {}
    for check in concept_checks(diff):
        if check.concept not in exercised:
            continue
        if _follow_on(check, findings):
            follow_ons[check.concept] = follow_ons.get(check.concept, 0) + 1
        else:
            checks.append(check)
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
    diagnoses = [f.diagnosis for f in findings]
    if student is not None:
        diagnoses += fallbacks(diff, checks, credit, findings)
    golden_rays = diff.golden_rays()
    return TreeGrade(
        credit=credit,
        diagnoses=[d.for_case(case) for d in diagnoses],
        matched_rays=sum(m.status in ("ok", "edge") for m in golden_rays),
        golden_rays=len(golden_rays),
        ray_status={m.path: m.status for m in golden_rays},
        shadow_status={s.path: s.status for s in diff.shadows if s.golden is not None},
        extra_rays=[m.path for m in diff.extra_rays()] + [s.path for s in diff.shadows if s.golden is None and s.status == "extra"],
        checks=counts,
        unjudged=tuple(unjudged),
        follow_ons=follow_ons,
        failed_checks=[c for c in checks if not c.passed],
        diff=diff,
    )


def _follow_on(check: Check, findings: list[Finding]) -> bool:
    """A failed check that a root cause of another concept explains."""
    return not check.passed and any(f.diagnosis.concept not in (check.concept, "tree") and f.explains(check.path) for f in findings)


def fallbacks(diff: TreeDiff, checks: list[Check], credit: dict, findings: list[Finding]) -> list[Diagnosis]:
    """The fallback diagnosis of each concept that lost credit with no specific finding of its own.

    A failed check that could not be compared because matching stopped at a ray of another concept is a
    knock-on: that concept's diagnosis counts it, and it files none of its own."""
    explained = {f.diagnosis.concept for f in findings}
    absent = tuple(f"p{index}/" for index, _ in diff.probe_problems)  # already said: missing-probe
    by_path = {m.path: m for m in diff.rays if m.golden is not None}
    failed = [c for c in checks if not c.passed and not (c.path + "/").startswith(absent)]

    def root_concept(check: Check) -> str:
        source = by_path.get(check.source) if check.source else None
        return check.concept if source is None else RAY_CONCEPT[source.kind]

    knock_on: dict[str, dict[str, int]] = {}
    for c in failed:
        root = root_concept(c)
        if root != c.concept:
            knock_on.setdefault(root, {})
            knock_on[root][c.concept] = knock_on[root].get(c.concept, 0) + 1
    out = []
    for concept in TREE_CONCEPTS:
        if credit.get(concept, 1) >= 1 or concept in explained:
            continue
        own = [c for c in failed if c.concept == concept and root_concept(c) == concept]
        if own:
            out.append(fallback(concept, own, diff, knock_on.get(concept)))
    return out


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
    """The features a golden document shows: shadow rays, reflected and refracted rays, CSG hits, textured hits."""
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
                if (ray["hit"].get("material") or {}).get("textured"):
                    found.add("textures")
    return tuple(sorted({"reflected": "reflection", "refracted": "refraction"}.get(k, k) for k in found))


def mismatched_paths(grade: TreeGrade) -> dict[str, str]:
    """Path -> status of every golden ray and shadow ray that did not match, and of the student's extra rays.

    For drawing the diff over the golden tree: :func:`whitted.grader.tree_diff.ray_at`
    finds each path's ray in the golden document (extra rays are in the student's).
    """
    found = {path: status for path, status in grade.ray_status.items() if status not in ("ok", "edge", "negligible")}
    found.update({path: status for path, status in grade.shadow_status.items() if status not in ("ok", "edge")})
    found.update({path: "extra" for path in grade.extra_rays})
    return found


__all__ = [
    "Check", "Diagnosis", "SHADOW_MARK", "TREE_CONCEPTS", "Tolerances", "TreeGrade",
    "concept_checks", "exercised_concepts", "grade_trees", "mismatched_paths", "ray_at",
]
