"""The checks of a ray-tree diff: one per golden fact a concept is judged on, passed or failed.

The golden tree alone decides which checks there are (what a correct tree
must show); the student's tree decides whether each passes. A golden fact
the student's tree cannot be matched against (the rays below a ray that hit
another prim, say) is a failed check in its own concept, with the reason;
only what a correct tracer may legitimately do otherwise is excused
(``docs/grading.md``, "The tolerance model"): a ray below the weight cut-off,
the far side of an edge where two prims meet, a local colour that follows a
shadow verdict already judged under ``shadows``. One function per concept
builds its checks; :func:`concept_checks` runs them all.
"""

from __future__ import annotations

from dataclasses import dataclass

from .tree_diff import RayMatch, ShadowMatch, TreeDiff

TREE_CONCEPTS = ("primary", "local", "shadows", "reflection", "refraction", "depth", "csg", "textures")
"""The concepts a ray tree is graded on, in report order."""

RAY_CONCEPT = {"primary": "primary", "reflected": "reflection", "refracted": "refraction"}
"""The concept of a ray's own check, by its kind."""

RAY_PROBLEMS = frozenset({"direction", "origin", "pixel", "point", "surface", "normal", "entering", "self_hit", "t", "weight"})
"""Problems that make a ray wrong where it goes or what it hits (its own check)."""
CSG_PROBLEMS = frozenset({"csg_prim", "csg_solid", "csg_operand", "spans", "normal", "entering", "point", "surface"})
"""Problems of a hit on a CSG solid (a cavity's normal not flipped shows only here, not in the image nor in ``primary``)."""
INTERFACE_PROBLEMS = frozenset({"fresnel", "total_internal_reflection"})
"""Problems of the facts a transmissive hit reports about its interface (judged below the depth limit)."""


@dataclass(frozen=True)
class Check:
    """One golden fact a concept is judged on, and whether the student's tree has it.

    ``path`` is the ray (or shadow ray) the fact is about; ``what`` names the
    fact (``ray``, ``local``, ``colour``, ``shadow``, ``csg``, ``interface``,
    ``total-internal-reflection``, ``depth``, ``probe-colour``, ``extra``);
    ``reason`` says why it failed.
    """

    concept: str
    path: str
    passed: bool
    reason: str = ""
    what: str = "ray"
    source: str = ""  # for a fact that could not be compared: the path of the ray where matching stopped


def _describe(match: RayMatch) -> str:
    """Why a ray did not match, in words."""
    if match.status == "wrong-hit":
        p = match.problems.get("prim", {})
        return f"it hits {p.get('student') or 'nothing'} where the golden ray hits {p.get('golden') or 'nothing'}"
    if match.status == "off-course":
        return f"it goes wrong ({', '.join(sorted(set(match.problems) & RAY_PROBLEMS)) or 'direction'})"
    return match.status


def _failure_above(match: RayMatch) -> RayMatch | None:
    """For a golden ray that could not be compared: the ray above it (or itself) where matching stopped."""
    current = match
    while current is not None and current.status == "unmatched":
        current = current.parent
    return current


def _uncompared(match: RayMatch, what: str, concept: str, path: str | None = None) -> Check | None:
    """The check of a fact at a ray that was not compared: failed with the reason, or None where a correct
    tracer may differ (an edge's far side, a ray below the cut-off)."""
    source = _failure_above(match) if match.status == "unmatched" else match
    if source is None or source.status in ("edge", "negligible"):
        return None
    where = "" if source is match else f"below {source.path}: "
    return Check(concept, path or match.path, False, f"not compared: {where}{_describe(source)}", what, source.path)


def _ray_reason(match: RayMatch, problems) -> str:
    found = sorted(set(match.problems) & problems)
    return match.status if not found else f"{match.status}: {', '.join(found)}"


def _depth_limited(match: RayMatch, max_depth: int | None) -> bool:
    """A golden ray of the last generation missing under a student ray that spawned nothing: the depth's doing."""
    return (
        max_depth is not None
        and match.depth == max_depth
        and match.status == "missing"
        and match.parent is not None
        and match.parent.student is not None
        and not match.parent.student["children"]
    )


def _golden(diff: TreeDiff) -> list[RayMatch]:
    return [m for m in diff.rays if m.golden is not None and m.status != "negligible"]


def _own_problems(match: RayMatch) -> set:
    """The problems that count against a ray's own check: at a CSG hit, normal and side are the csg concept's."""
    at_csg = match.golden["hit"] is not None and "csg" in match.golden["hit"]
    return set(match.problems) - (CSG_PROBLEMS - {"point", "surface"} if at_csg else set())


# ---------------------------------------------------------------- one checker per concept


def ray_checks(diff: TreeDiff) -> list[Check]:
    """``primary``, ``reflection``, ``refraction``: each golden ray exists, goes the golden way and hits the golden prim
    (at the golden point, with the golden normal and side, its numbers agreeing with one another); and each
    extra student ray under a compared hit, within the depth limit, is a failure of its kind."""
    checks = []
    for m in _golden(diff):
        concept = RAY_CONCEPT[m.kind]
        if m.status == "unmatched":
            check = _uncompared(m, "ray", concept)
        elif _depth_limited(m, diff.max_depth):
            check = None  # the depth check's
        elif m.status == "edge":
            check = Check(concept, m.path, True)
        elif m.status == "missing":
            check = Check(concept, m.path, False, "missing")
        else:
            bad = _own_problems(m) & RAY_PROBLEMS
            ok = m.status in ("ok", "mismatch") and not bad
            check = Check(concept, m.path, ok, "" if ok else _ray_reason(m, RAY_PROBLEMS | {"prim"}))
        if check is not None:
            checks.append(check)
    for m in diff.extra_rays():
        parent = m.parent
        if parent is not None and parent.golden is not None and parent.followed and (diff.max_depth is None or m.depth <= diff.max_depth):
            checks.append(Check(RAY_CONCEPT[m.kind], m.path, False, "extra: the golden tree has no such ray", "extra"))
    for index, problem in diff.probe_colours:
        checks.append(Check("primary", f"p{index}", problem is None,
                            "" if problem is None else "the probe's colour is not the mean of its samples' colours", "probe-colour"))
    return checks


def colour_checks(diff: TreeDiff) -> list[Check]:
    """The colour each golden ray returns: a hit's is its local term plus its children's weighted colours
    (``reflection`` with a reflected child, ``refraction`` with a refracted one only, ``local`` for a leaf),
    an escaped ray's the background (its own kind's concept)."""
    checks = []
    for m in _golden(diff):
        g = m.golden
        if g["hit"] is None:
            concept = RAY_CONCEPT[m.kind]
            problem = "color"
        else:
            kinds = {c["kind"] for c in g["children"]}
            concept = "reflection" if "reflected" in kinds else "refraction" if "refracted" in kinds else "local"
            problem = "composition"
        if not m.followed:
            check = _uncompared(m, "colour", concept)
        else:
            ok = problem not in m.problems
            reason = "" if ok else ("the returned colour is not the local term plus the children's weighted colours"
                                    if problem == "composition" else "an escaped ray must return the background")
            check = Check(concept, m.path, ok, reason, "colour")
        if check is not None:
            checks.append(check)
    return checks


def local_checks(diff: TreeDiff, textured_hits: bool) -> list[Check]:
    """``local`` and ``textures``: the local colour (ambient, diffuse, specular, shadows) at each golden hit.

    A hit whose golden material lists ``textured`` inputs is the ``textures`` concept's, any other the ``local`` concept's;
    golden trees that mark no hit (written before the mark existed) count every hit under both, as then.
    At a hit where a shadow ray differs the colour follows the verdict, which ``shadows`` judges: left out."""
    checks = []
    for m in _golden(diff):
        hit = m.golden["hit"]
        if hit is None:
            continue
        if textured_hits:
            concepts = ("textures",) if (hit.get("material") or {}).get("textured") else ("local",)
        else:
            concepts = ("local", "textures")
        for concept in concepts:
            if not m.followed:
                check = _uncompared(m, "local", concept)
            elif m.status == "edge":
                check = None  # another prim's colour, rightly
            elif any(s.status == "edge" for s in m.shadows):
                check = None  # the pixel straddles a shadow's boundary
            elif any(s.status not in ("ok", "edge") for s in m.shadows):
                check = None  # left to the shadows
            else:
                ok = "local" not in m.problems
                check = Check(concept, m.path, ok, "" if ok else "local colour", "local")
            if check is not None:
                checks.append(check)
    return checks


def shadow_checks(diff: TreeDiff) -> list[Check]:
    """``shadows``: each golden shadow ray at a golden hit (same light, verdict, blocker, direction, length),
    and each shadow ray the student traced that the golden tree does not have."""
    checks = []
    for s in diff.shadows:
        if s.golden is None:
            if s.status != "edge":
                checks.append(Check("shadows", s.path, False, "extra: no shadow ray to this light here in the golden tree", "extra"))
            continue
        ok = s.status in ("ok", "edge")
        checks.append(Check("shadows", s.path, ok, "" if ok else _shadow_reason(s), "shadow"))
    for m in _golden(diff):
        if m.golden["hit"] is None or m.followed:
            continue  # a followed hit's shadow rays are matched above
        for shadow in m.golden["hit"]["shadows"]:
            check = _uncompared(m, "shadow", "shadows", f"{m.path}/shadow={shadow['light']}")
            if check is not None:
                checks.append(check)
    return checks


def _shadow_reason(s: ShadowMatch) -> str:
    return s.status if not s.problems else f"{s.status}: {', '.join(sorted(s.problems))}"


def interface_checks(diff: TreeDiff) -> list[Check]:
    """``refraction``: at a golden hit under total internal reflection, no refracted ray and the reflected one
    carrying kr + kt; at every golden hit below the depth limit, the Fresnel reflectance and the total internal
    reflection flag where the student writes them (they are optional)."""
    checks = []
    for m in _golden(diff):
        hit = m.golden["hit"]
        if hit is None or (diff.max_depth is not None and m.depth >= diff.max_depth):
            continue
        if hit.get("total_internal_reflection"):
            if not m.followed:
                check = _uncompared(m, "total-internal-reflection", "refraction")
            elif m.status == "edge":
                check = None
            elif not m.student["children"] and diff.max_depth is not None and m.depth == diff.max_depth - 1:
                check = None  # the student's tree stops here: the depth check's
            else:
                reflected = next((c for c in m.children if c.kind == "reflected"), None)
                lost = reflected is not None and (
                    reflected.student is None
                    or float(reflected.golden["weight"]) - float(reflected.student["weight"]) > diff.tolerances.weight
                )
                refracts = any(c["kind"] == "refracted" for c in m.student["children"])
                ok = not refracts and not lost and not (m.problems.keys() & INTERFACE_PROBLEMS)
                check = Check("refraction", m.path, ok, "" if ok else "no total internal reflection", "total-internal-reflection")
            if check is not None:
                checks.append(check)
        elif m.compared and m.problems.keys() & INTERFACE_PROBLEMS:
            found = ", ".join(sorted(m.problems.keys() & INTERFACE_PROBLEMS))
            checks.append(Check("refraction", m.path, False, f"mismatch: {found}", "interface"))
        elif m.compared and ("fresnel" in m.student["hit"] or "total_internal_reflection" in m.student["hit"]):
            checks.append(Check("refraction", m.path, True, "", "interface"))
    return checks


def depth_checks(diff: TreeDiff) -> list[Check]:
    """``depth``: each golden ray of the last generation (depth = the golden scene's limit) is in the student's
    tree, and spawns nothing below it."""
    limit = diff.max_depth
    if limit is None:
        return []
    checks = []
    for m in _golden(diff):
        if m.depth != limit:
            continue
        if m.compared or m.status == "edge":
            spawned = bool(m.student["children"])
            checks.append(Check("depth", m.path, not spawned, "spawned rays beyond the depth limit" if spawned else "", "depth"))
        elif m.status == "missing":
            checks.append(Check("depth", m.path, False, "missing at the depth limit", "depth"))
        else:
            check = _uncompared(m, "depth", "depth")
            if check is not None:
                checks.append(check)
    return checks


def csg_checks(diff: TreeDiff) -> list[Check]:
    """``csg``: each golden hit on a CSG solid names the solid (not an operand), with the golden operand,
    point, normal, side and, where the student writes them, spans."""
    checks = []
    for m in _golden(diff):
        hit = m.golden["hit"]
        if hit is None or "csg" not in hit:
            continue
        if m.status == "edge":
            continue  # another prim where two meet
        if not m.followed:
            check = _uncompared(m, "csg", "csg") if m.status != "wrong-hit" else Check("csg", m.path, False, _describe(m), "csg")
        else:
            bad = set(m.problems) & CSG_PROBLEMS
            reason = ""
            if "csg_prim" in bad:
                p = m.problems["csg_prim"]
                reason = f"CSG hits name {p['student']} where the golden names {p['golden']}"
            elif bad:
                reason = f"mismatch: {', '.join(sorted(bad))}"
            check = Check("csg", m.path, not bad, reason, "csg")
        if check is not None:
            checks.append(check)
    return checks


def concept_checks(diff: TreeDiff) -> list[Check]:
    """Every check of every concept (see ``docs/grading.md``), from the matched rays."""
    textured_hits = any(
        m.golden["hit"] is not None and "textured" in (m.golden["hit"].get("material") or {}) for m in diff.rays if m.golden is not None
    )
    return [
        *ray_checks(diff),
        *colour_checks(diff),
        *local_checks(diff, textured_hits),
        *shadow_checks(diff),
        *interface_checks(diff),
        *depth_checks(diff),
        *csg_checks(diff),
    ]
