"""Diagnoses of a ray-tree diff: the student's bug in plain words, under a stable code, root causes first.

Each rule reads the matched rays of a :class:`whitted.grader.tree_diff.TreeDiff`
and the student's own numbers, and returns :class:`Finding` records: the
:class:`Diagnosis` and the rays whose differences the bug explains (a ray
refracted the wrong way explains everything below it). A check that a
finding explains but that belongs to another concept is a follow-on: it is
not counted against that concept, and no diagnosis of its own is filed for it
(:mod:`whitted.grader.trees`). The codes (documented in ``docs/grading.md``):

* ``missing-tree``, ``missing-probe`` (tree): nothing to compare;
* ``inverted-ratio`` (refraction): Snell's law with n2/n1 instead of n1/n2;
* ``refraction-exit`` (refraction): rays leaving a material bend the wrong way;
* ``no-total-internal-reflection`` (refraction): a ray beyond the critical angle is refracted;
* ``self-intersection`` (shadows, reflection, refraction): rays hit the surface they start on;
* ``reflection-unweighted`` (reflection): the reflected colour is added without kr;
* ``depth-off-by-one`` (depth): recursion one generation too deep or too shallow;
* ``light-direction`` (shadows): the direction to a light is reversed;
* ``missing-shadow-rays`` (shadows): a light's shadow rays are not traced;
* ``csg-operand-named`` (csg): hits on a CSG solid name the operand instead of the solid;
* one code per concept for a loss that no specific rule explains:
  ``primary-hit``, ``local-color``, ``shadow-mismatch``, ``reflection-mismatch``,
  ``refraction-mismatch``, ``depth-mismatch``, ``csg-mismatch``, ``texture-color``.

A correct tree matches everywhere, so no rule fires on it: every rule needs
a ray that failed a check or a student number that breaks the optics.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .diagnosis import Diagnosis
from .tree_diff import RayMatch, TreeDiff
from .tree_geometry import angle_degrees, facing_normal, refract_direction, relative_index, towards_light

EXAMPLES = 5
"""How many example paths a diagnosis's evidence lists."""

FALLBACK_CODES = {
    "primary": "primary-hit",
    "local": "local-color",
    "shadows": "shadow-mismatch",
    "reflection": "reflection-mismatch",
    "refraction": "refraction-mismatch",
    "depth": "depth-mismatch",
    "csg": "csg-mismatch",
    "textures": "texture-color",
}
"""The code of a concept's loss that no specific rule explains."""


@dataclass(frozen=True)
class Finding:
    """A diagnosis and the rays whose differences it explains.

    ``at``: ray paths whose own checks (any concept) it explains; ``below``:
    ray paths whose subtrees (the ray, its hit, shadow rays and everything
    under it) it explains.
    """

    diagnosis: Diagnosis
    at: frozenset = frozenset()
    below: frozenset = frozenset()

    def explains(self, path: str) -> bool:
        """Whether a check at ``path`` (a ray path, or a shadow ray's ``<ray>/shadow=<light>``) is explained."""
        ray = path.split("/shadow=")[0]
        if ray in self.at or ray in self.below:
            return True
        return any(ray.startswith(prefix + "/") for prefix in self.below)


def _prim(match: RayMatch) -> str:
    hit = (match.golden or match.student)["hit"]
    return hit["prim"] if hit else "nothing"


def root_causes(diff: TreeDiff, tree_missing: bool) -> list[Finding]:
    """Every specific finding of ``diff``, the more fundamental first."""
    if tree_missing:
        return [Finding(Diagnosis(
            "", "tree", "missing-tree", "No ray tree was submitted for this probe, so its tree credit is lost.",
            {"golden_rays": len(diff.golden_rays())},
        ))]
    found = [
        Finding(Diagnosis("", "tree", "missing-probe", f"The snapshot has {message}: its rays earn no credit.", {"probe": index}))
        for index, message in diff.probe_problems
    ]
    ratio = inverted_ratio(diff) or refraction_exit(diff)
    found.extend(ratio)
    found.extend(no_total_internal_reflection(diff, wrong_ratio=bool(ratio)))
    for rule in (self_intersection, reflection_unweighted, depth_off_by_one, csg_operand_named):
        found.extend(rule(diff))
    light_findings = light_direction(diff)
    reversed_lights = {f.diagnosis.evidence["light"] for f in light_findings}
    found.extend(light_findings)
    found.extend(missing_shadow_rays(diff, reversed_lights))
    return found


# ---------------------------------------------------------------- refraction


def _bending(match: RayMatch, side: str) -> tuple[float | None, float, float]:
    """``(relative index shown, incidence, transmission)`` in degrees of the ``side`` ("golden" or "student")
    refracted ray ``match``, measured from the normal at its parent's hit."""
    parent, child = getattr(match.parent, side), getattr(match, side)
    d = np.asarray(parent["direction"], dtype=np.float64)
    n = facing_normal(parent["hit"]["normal"], d)
    eta = relative_index(parent["direction"], parent["hit"]["normal"], child["direction"])
    return eta, angle_degrees(-d, n), angle_degrees(child["direction"], -n)


def _reflects_only(ray: dict) -> bool:
    """A student ray whose hit spawns a reflected ray and no refracted one, or says it reflects totally."""
    kinds = {c["kind"] for c in ray["children"]}
    return bool(ray["hit"] and ray["hit"].get("total_internal_reflection")) or kinds == {"reflected"}


def _indices(match: RayMatch, eta: float) -> tuple[float, float]:
    """``(n1, n2)`` at the golden hit above refracted ray ``match`` with relative index ``eta = n1/n2``:
    the material's index on its side of the surface, the other from ``eta``."""
    hit = match.parent.golden["hit"]
    ior = float((hit.get("material") or {}).get("ior", 1 / eta if hit["entering"] else eta))
    return (ior * eta, ior) if hit["entering"] else (ior, ior / eta)


def inverted_ratio(diff: TreeDiff) -> list[Finding]:
    """Snell's law with the ratio n2/n1: where a ray enters a denser medium (the golden bending shows
    n1/n2 < 1) the student's refracted ray shows the inverse, bending away from the normal, or its tree
    reports total internal reflection, which cannot happen there."""
    bent, reflected = [], []
    for m in diff.rays:
        if m.kind != "refracted" or m.golden is None or m.parent is None or not m.parent.followed:
            continue
        golden_eta, incidence, _ = _bending(m, "golden")
        if golden_eta is None or abs(golden_eta - 1) < 0.05:
            continue
        if m.student is not None:
            student_eta, student_incidence, student_angle = _bending(m, "student")
            if student_eta is not None and abs(student_eta * golden_eta - 1) < 0.02:
                bent.append((m, golden_eta, student_incidence, student_angle))
        elif golden_eta < 1 and m.parent.student is not None and _reflects_only(m.parent.student):
            # No refracted ray, only a reflected one, where the golden enters a denser medium: beyond asin(n1/n2)
            # the inverted ratio reflects totally (a tree that stops there, at its depth, says nothing of it).
            d = np.asarray(m.parent.student["direction"], dtype=np.float64)
            cos_i = abs(float(np.dot(d, facing_normal(m.parent.student["hit"]["normal"], d))))
            if math.sqrt(max(0.0, 1 - cos_i * cos_i)) / golden_eta > 1:
                reflected.append((m, golden_eta, math.degrees(math.acos(min(cos_i, 1.0)))))
    entering = [x for x in bent if x[1] < 1] + reflected
    if not entering:
        return []
    parts = []
    if any(x[1] < 1 for x in bent):
        m, eta, incidence, angle = next(x for x in bent if x[1] < 1)
        n1, n2 = _indices(m, eta)
        snell = math.degrees(math.asin(min(1.0, eta * math.sin(math.radians(incidence)))))
        parts.append(
            f"at {_prim(m.parent)} ({m.path}) a ray entering it (n1 = {n1:.4g}, n2 = {n2:.4g}) meets the surface at "
            f"{incidence:.1f} degrees from the normal and your refracted ray goes on at {angle:.1f} degrees, bending away "
            f"from the normal, where Snell's law gives {snell:.1f} degrees"
        )
    if reflected:
        m, eta, incidence = reflected[0]
        n1, n2 = _indices(m, eta)
        snell = math.degrees(math.asin(min(1.0, eta * math.sin(math.radians(incidence)))))
        parts.append(
            f"at {_prim(m.parent)} ({m.parent.path}) your tree totally reflects a ray entering it from a medium of index "
            f"{n1:.4g} into one of {n2:.4g} at {incidence:.1f} degrees from the normal, which cannot happen (total internal "
            f"reflection needs n1 > n2): Snell's law refracts it at {snell:.1f} degrees"
        )
    affected = frozenset(x[0].parent.path for x in bent + reflected)
    diagnosis = Diagnosis(
        "", "refraction", "inverted-ratio",
        "Snell's law is applied with the inverted ratio: " + "; and ".join(parts) + ". Your tracer uses eta = n2/n1; "
        "use eta = n1/n2, the index of the medium the ray comes from over the index of the one it enters "
        "(1/ior entering glass from air, ior leaving it).",
        {"bent_away": len(bent), "total_reflection_on_entry": len(reflected),
         "paths": [x[0].path for x in (bent + reflected)[:EXAMPLES]]},
    )
    return [Finding(diagnosis, below=affected)]


def refraction_exit(diff: TreeDiff) -> list[Finding]:
    """Refracted rays wrong where a ray leaves a material (n1 > n2), while rays entering are right
    or the student's exit bends towards the normal."""
    exits, entries = [], []
    for m in diff.rays:
        if m.kind != "refracted" or m.golden is None or m.student is None or m.status == "unmatched" or not m.parent.followed:
            continue
        (exits if not m.parent.golden["hit"]["entering"] else entries).append(m)
    # Wrong by the optics of the student's own hit (not merely another way than the golden ray).
    wrong_exits = [m for m in exits if "direction" in m.problems and "expected" in m.problems["direction"]]
    if not wrong_exits:
        return []
    wrong_way = []
    for m in wrong_exits:
        _, incidence, transmission = _bending(m, "student")
        if transmission < incidence:
            wrong_way.append((m, incidence, transmission))
    entries_right = entries and not any("direction" in m.problems and "expected" in m.problems["direction"] for m in entries)
    if not wrong_way and not entries_right:
        return []
    m, incidence, transmission = wrong_way[0] if wrong_way else (wrong_exits[0], *_bending(wrong_exits[0], "student")[1:])
    ior = (m.parent.golden["hit"].get("material") or {}).get("ior")
    expected = "" if ior is None else _expected_exit(m, float(ior))
    diagnosis = Diagnosis(
        "", "refraction", "refraction-exit",
        f"Refracted rays leaving a material bend the wrong way: at {_prim(m.parent)} ({m.path}) a ray leaving it at "
        f"{incidence:.1f} degrees from the normal goes on at {transmission:.1f} degrees{expected}. Leaving a denser "
        "material a ray bends away from the normal: swap the indices (n1 = ior, n2 = 1, eta = ior) and use the "
        "normal that faces the ray.",
        {"wrong_exits": len(wrong_exits), "exits": len(exits), "bending_towards_normal": len(wrong_way),
         "entries_right": bool(entries_right), "paths": [x.path for x in wrong_exits[:EXAMPLES]],
         "incidence_degrees": incidence, "student_degrees": transmission},
    )
    return [Finding(diagnosis, below=frozenset(x.parent.path for x in wrong_exits))]


def _expected_exit(match: RayMatch, ior: float) -> str:
    eta = _bending(match, "golden")[0] or ior  # n1/n2 leaving: the golden bending's, else ior into vacuum
    parent = match.parent.student
    d = np.asarray(parent["direction"], dtype=np.float64)
    n = facing_normal(parent["hit"]["normal"], d)
    t = refract_direction(d, n, eta)
    if t is None:
        return " where it should be totally reflected"
    return f" where Snell's law gives {angle_degrees(t, -n):.1f} degrees"


def _bends_by_inverse(match: RayMatch, refracted: dict) -> bool:
    """Whether the student's refracted ray at ``match``'s hit bends by the inverse of the exit's index (1/ior)."""
    ior = float((match.golden["hit"].get("material") or {}).get("ior", 0) or 0)
    eta = relative_index(match.student["direction"], match.student["hit"]["normal"], refracted["direction"])
    return ior > 0 and eta is not None and abs(eta * ior - 1) < 0.02


def _golden_tir(match: RayMatch, max_depth: int | None) -> bool:
    """The golden hit of ``match`` reflects totally: its flag, or a transmissive exit with no refracted child."""
    hit = match.golden["hit"]
    if hit is None or (max_depth is not None and match.depth >= max_depth):
        return False
    if "total_internal_reflection" in hit:
        return bool(hit["total_internal_reflection"])
    kinds = {c["kind"] for c in match.golden["children"]}
    kt = float((hit.get("material") or {}).get("kt", 0))
    return kt > 0 and not hit["entering"] and "reflected" in kinds and "refracted" not in kinds


def no_total_internal_reflection(diff: TreeDiff, wrong_ratio: bool = False) -> list[Finding]:
    """Golden hits under total internal reflection where the student refracts anyway or loses the kt share.

    ``wrong_ratio``: a wrong relative index is already diagnosed; a refracted ray whose bending shows the
    inverse of the exit's index (what a wrong ratio gives beyond the critical angle) is its consequence."""
    found = []
    for m in diff.rays:
        if not m.compared or m.golden is None or not _golden_tir(m, diff.max_depth):
            continue
        if not m.student["children"]:
            continue  # the student's tree stops here (its depth): nothing says how it would reflect
        student_kinds = {c["kind"]: c for c in m.student["children"]}
        golden_reflected = next((c for c in m.golden["children"] if c["kind"] == "reflected"), None)
        refracts = "refracted" in student_kinds
        lost = (
            golden_reflected is not None
            and "reflected" in student_kinds
            and float(golden_reflected["weight"]) - float(student_kinds["reflected"]["weight"]) > diff.tolerances.weight
        )
        if refracts and wrong_ratio and _bends_by_inverse(m, student_kinds["refracted"]):
            continue  # the wrong ratio's doing
        if refracts or lost:
            found.append((m, refracts, lost))
    if not found:
        return []
    m, refracts, lost = found[0]
    d = np.asarray(m.student["direction"], dtype=np.float64)
    incidence = angle_degrees(-d, facing_normal(m.student["hit"]["normal"], d))
    material = m.golden["hit"].get("material") or {}
    ior = material.get("ior")
    critical = "" if not ior or ior <= 1 else f", beyond the critical angle of {math.degrees(math.asin(1 / float(ior))):.1f} degrees"
    what = "refracts it out of the material" if refracts else "drops the share that should be reflected"
    diagnosis = Diagnosis(
        "", "refraction", "no-total-internal-reflection",
        f"Total internal reflection is missing: at {_prim(m)} ({m.path}) a ray inside the material meets the surface "
        f"at {incidence:.1f} degrees from the normal{critical}, so all of it is reflected (the reflected ray takes "
        f"kr + kt), but your tracer {what}. When 1 - eta^2 (1 - cos^2) < 0 spawn no refracted ray and give its "
        "weight to the reflected one.",
        {"count": len(found), "paths": [x.path for x, _, _ in found[:EXAMPLES]], "refracted": sum(r for _, r, _ in found),
         "weight_lost": sum(w for _, _, w in found), "incidence_degrees": incidence},
    )
    return [Finding(diagnosis, below=frozenset(x.path for x, _, _ in found))]


# ---------------------------------------------------------------- rays that meet their own surface


def self_intersection(diff: TreeDiff) -> list[Finding]:
    """Shadow rays blocked by their own surface, and secondary rays hitting the surface they leave, at t ~ 0."""
    out = []
    shadows = [s for s in diff.shadows if "self_hit" in s.problems]
    if shadows:
        traced = sum(s.student is not None and s.ray.compared for s in diff.shadows)
        first = shadows[0].problems["self_hit"]
        out.append(Finding(Diagnosis(
            "", "shadows", "self-intersection",
            f"Shadow rays are blocked by the very surface they start on (surface acne): {len(shadows)} of your "
            f"{traced} shadow rays hit their own surface, e.g. at {first['prim']} at t = {float(first['t']):.3g}. "
            "Start shadow rays a small distance off the surface along the normal (scaled to the scene), "
            "or ignore hits closer than such an epsilon.",
            {"count": len(shadows), "shadow_rays": traced, "paths": [s.path for s in shadows[:EXAMPLES]],
             "t": [s.problems["self_hit"]["t"] for s in shadows[:EXAMPLES]]},
        ), at=frozenset(s.ray.path for s in shadows)))
    for kind, concept in (("reflected", "reflection"), ("refracted", "refraction")):
        rays = [m for m in diff.rays if m.kind == kind and "self_hit" in m.problems]
        if rays:
            first = rays[0].problems["self_hit"]
            out.append(Finding(Diagnosis(
                "", concept, "self-intersection",
                f"{kind.capitalize()} rays hit the surface they leave: {len(rays)} of them, e.g. at {first['prim']} "
                f"at t = {float(first['t']):.3g}. Move a new ray's origin off the surface (outwards for a "
                "reflected ray, inwards for a refracted one) before tracing it.",
                {"count": len(rays), "paths": [m.path for m in rays[:EXAMPLES]], "t": [m.problems["self_hit"]["t"] for m in rays[:EXAMPLES]]},
            ), below=frozenset(m.path for m in rays)))
    return out


# ---------------------------------------------------------------- reflection and depth


def reflection_unweighted(diff: TreeDiff) -> list[Finding]:
    """Reflected rays of weight 1 where the golden has kr < 1, or colours that sum the children without weights."""
    tol = diff.tolerances
    found = []
    for m in diff.rays:
        if m.kind != "reflected" or m.golden is None or m.student is None or m.status == "unmatched":
            continue
        golden_w, student_w = float(m.golden["weight"]), float(m.student["weight"])
        if golden_w < 1 - tol.weight and abs(student_w - 1) <= tol.weight:
            found.append((m, golden_w, student_w))
    summed = [
        m for m in diff.rays
        if "composition" in m.problems and m.problems["composition"]["unweighted_delta_e"] <= tol.delta_e
        and any(c["kind"] == "reflected" and float(c["weight"]) < 1 - tol.weight for c in m.student["children"])
    ]
    if not found and not summed:
        return []
    if found:
        m, golden_w, student_w = found[0]
        material = m.parent.golden["hit"].get("material") or {}
        detail = f"the reflected ray at {_prim(m.parent)} ({m.path}) has weight {student_w:g} where it should be {golden_w:g}"
        if "kr" in material:
            fresnel = " plus kt F, with Fresnel," if material.get("fresnel") in ("schlick", "dielectric") and float(material.get("kt", 0)) > 0 else ""
            detail += f" (kr = {float(material['kr']):g}{fresnel} at that hit)".replace(",,", ",")
    else:
        detail = f"at {_prim(summed[0])} ({summed[0].path}) your colour is the local term plus the children's colours unweighted"
    diagnosis = Diagnosis(
        "", "reflection", "reflection-unweighted",
        f"Reflected light is not weighted by kr: {detail}. Multiply the colour a reflected ray returns by kr "
        "(kr + kt F with Fresnel) before adding it.",
        {"count": len(found) + len(summed), "paths": [x.path for x, _, _ in found[:EXAMPLES]] + [x.path for x in summed[:EXAMPLES]]},
    )
    return [Finding(diagnosis, at=frozenset(x.parent.path for x, _, _ in found) | frozenset(x.path for x in summed))]


def depth_off_by_one(diff: TreeDiff) -> list[Finding]:
    """Rays one generation beyond the depth limit, or the last generation missing everywhere it should be."""
    limit = diff.max_depth
    if limit is None:
        return []
    too_deep = [m for m in diff.extra_rays() if m.depth == limit + 1 and m.parent is not None and m.parent.followed]
    last_generation = [m for m in diff.golden_rays() if m.depth == limit and m.status not in ("unmatched", "negligible")]
    too_shallow = [m for m in last_generation if m.status == "missing" and m.parent is not None and not m.parent.student["children"]]
    student_depths = [m.depth for m in diff.rays if m.student is not None]
    deepest = max(student_depths, default=0)
    if too_deep:
        beyond = deepest - limit
        code = "depth-off-by-one" if beyond == 1 else "depth-mismatch"
        words = "one level too deep" if beyond == 1 else f"{beyond} levels too deep"
        diagnosis = Diagnosis(
            "", "depth", code,
            f"Recursion goes {words}: the depth limit is {limit} (a primary ray and {limit - 1} bounces), but your "
            f"tracer spawns rays of depth {limit + 1} at {len(too_deep)} hits, e.g. {too_deep[0].path}. "
            "Spawn reflected and refracted rays only while the depth is below the limit.",
            {"max_depth": limit, "student_depth": deepest, "count": len(too_deep), "paths": [m.path for m in too_deep[:EXAMPLES]]},
        )
        return [Finding(diagnosis, at=frozenset(m.parent.path for m in too_deep))]
    if too_shallow and len(too_shallow) == len(last_generation) and deepest == limit - 1:
        diagnosis = Diagnosis(
            "", "depth", "depth-off-by-one",
            f"Recursion stops one level too early: the depth limit is {limit} (a primary ray and {limit - 1} bounces), "
            f"but your deepest rays have depth {deepest}, so {len(too_shallow)} rays of depth {limit} are missing, "
            f"e.g. {too_shallow[0].path}. The primary ray has depth 1; spawn rays while the depth is below the limit.",
            {"max_depth": limit, "student_depth": deepest, "count": len(too_shallow), "paths": [m.path for m in too_shallow[:EXAMPLES]]},
        )
        return [Finding(diagnosis, at=frozenset(m.parent.path for m in too_shallow), below=frozenset(m.path for m in too_shallow))]
    return []


def csg_operand_named(diff: TreeDiff) -> list[Finding]:
    """Hits on a CSG solid that name the operand sphere hit instead of the solid."""
    named = [m for m in diff.rays if "csg_prim" in m.problems]
    if not named:
        return []
    p = named[0].problems["csg_prim"]
    diagnosis = Diagnosis(
        "", "csg", "csg-operand-named",
        f"CSG hits name {p['student']} where the golden names {p['golden']} ({named[0].path}): a hit on a CSG "
        "solid is a hit on the solid, so its prim is the solid's path; the operand it lies on goes in the hit's "
        "csg record (\"operand\").",
        {"count": len(named), "paths": [m.path for m in named[:EXAMPLES]], "golden": p["golden"], "student": p["student"]},
    )
    return [Finding(diagnosis, at=frozenset(m.path for m in named))]


# ---------------------------------------------------------------- lights


def light_direction(diff: TreeDiff) -> list[Finding]:
    """Per light: the student's shadow rays pointing away from it (by the golden header, or the golden shadow ray)."""
    per_light: dict[str, list] = {}
    for s in diff.shadows:
        if s.student is None or not s.ray.compared:
            continue
        start = s.student.get("origin", s.ray.student["hit"]["point"])
        expected = towards_light(diff.lights, s.light, start)
        if expected is None and s.golden is not None:
            expected = np.asarray(s.golden["direction"], dtype=np.float64)
        if expected is None:
            continue
        per_light.setdefault(s.light, []).append((s, angle_degrees(expected, s.student["direction"])))
    out = []
    for light, records in per_light.items():
        away = [(s, a) for s, a in records if a > 90]
        if away and 2 * len(away) >= len(records):
            s, angle = away[0]
            out.append(Finding(Diagnosis(
                "", "shadows", "light-direction",
                f"The direction to the light {light} is reversed: {len(away)} of your {len(records)} shadow rays towards "
                f"it point away from it (e.g. at {s.ray.student['hit']['prim']}, {angle:.0f} degrees from the direction "
                "to the light), so the wrong side of each surface is lit. L goes from the surface point towards the "
                "light: L = normalize(light position - P).",
                {"light": light, "count": len(away), "shadow_rays": len(records), "paths": [x.path for x, _ in away[:EXAMPLES]],
                 "degrees": [a for _, a in away[:EXAMPLES]]},
            ), at=frozenset(s.ray.path for s, _ in records)))
    return out


def missing_shadow_rays(diff: TreeDiff, reversed_lights: set) -> list[Finding]:
    """Per light (not already diagnosed as reversed): at least half of its golden shadow rays at matched hits missing."""
    per_light: dict[str, list] = {}
    for s in diff.shadows:
        if s.golden is not None and s.ray.compared:
            per_light.setdefault(s.light, []).append(s)
    out = []
    for light, records in per_light.items():
        missing = [s for s in records if s.status == "missing"]
        if light in reversed_lights or not missing or 2 * len(missing) < len(records):
            continue
        traced_anywhere = any(s.student is not None for s in diff.shadows if s.light == light)
        words = "none at all" if not traced_anywhere else f"none at {len(missing)} of the {len(records)} hits it lights"
        reversed_hint = (
            " If your tracer does trace them, check the direction to the light: reversed (from the light to the "
            "surface), it makes every lit surface seem to face away from the light, so no shadow ray is traced there."
            if not traced_anywhere else ""
        )
        out.append(Finding(Diagnosis(
            "", "shadows", "missing-shadow-rays",
            f"Shadow rays towards the light {light} are missing: your tree has {words}, e.g. at "
            f"{missing[0].ray.golden['hit']['prim']} ({missing[0].ray.path}), so that light's diffuse and specular "
            f"terms cannot be right. Trace a shadow ray to every light on the lit side of the surface (N.L > 0).{reversed_hint}",
            {"light": light, "missing": len(missing), "golden": len(records), "traced_anywhere": traced_anywhere,
             "paths": [s.path for s in missing[:EXAMPLES]]},
        ), at=frozenset(s.ray.path for s in missing)))
    return out


# ---------------------------------------------------------------- fallbacks

_NAMES = {
    "primary": "Eye rays hit other surfaces or points than the golden ones",
    "local": "The local illumination (ambient, diffuse, specular) differs",
    "shadows": "Shadow rays differ from the golden ones",
    "reflection": "Reflected rays differ from the golden ones",
    "refraction": "Refracted rays differ from the golden ones",
    "depth": "The tree ends at another depth than the golden one",
    "csg": "Hits on CSG solids differ from the golden ones",
    "textures": "Colours on textured surfaces differ: check the texture lookup (the (s, t) of the hit, the tiling and the filter)",
}


def fallback(concept: str, failed: list, diff: TreeDiff, knock_on: dict[str, int] | None = None) -> Diagnosis:
    """A concept's loss that no specific rule explains, with its first failed checks as evidence.

    ``knock_on``: concept -> how many checks below this concept's failed rays could not be compared (they
    count against their own concepts, and are said here rather than in diagnoses of their own)."""
    by_path = {m.path: m for m in diff.rays if m.golden is not None}
    first = failed[0] if failed else None
    detail = ""
    if first is not None:
        match = by_path.get(first.path.split("/shadow=")[0])
        detail = f" First at {first.path}: {first.reason}"
        if match is not None and "prim" in match.problems and "hits" not in first.reason:
            p = match.problems["prim"]
            detail += f" (it hits {p['student'] or 'nothing'} where the golden ray hits {p['golden'] or 'nothing'})"
        elif match is not None and concept in ("local", "textures") and "local" in match.problems:
            p = match.problems["local"]
            detail += f" (colour {p['student']} where the golden is {p['golden']}, a CIEDE2000 difference of {p['delta_e']:.1f})"
        detail += "."
    if knock_on:
        listed = ", ".join(f"{n} under {c}" for c, n in sorted(knock_on.items()))
        detail += f" The rays below could not be compared and count as wrong in their own concepts ({listed})."
    return Diagnosis(
        "", concept, FALLBACK_CODES[concept],
        f"{_NAMES[concept]}: {len(failed)} checks failed.{detail}",
        {"failed": len(failed), "paths": [c.path for c in failed[:EXAMPLES]], "reasons": [c.reason for c in failed[:EXAMPLES]],
         **({"knock_on": knock_on} if knock_on else {})},
    )
