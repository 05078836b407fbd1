"""The structural diff of a student's ray-tree snapshot against the golden one.

Rays are matched by their place in the tree: probe (by pixel, else label,
else order), sample (in order; by nearest primary direction when the sample
counts differ), then the path of kinds from the root (``primary`` ->
``reflected`` -> ``refracted`` ...). Shadow rays are matched by light at a
matched hit. Each matched pair is compared field by field against
:class:`Tolerances`; what differs is recorded as a *problem* of the pair, with
both values, for the credit (:mod:`whitted.grader.trees`) and the diagnoses
(:mod:`whitted.grader.tree_diagnoses`) to read.

Two comparison modes, per sample:

* **strict**, when the student's primary ray is the golden one (same origin
  and direction within tolerance: same samples, another precision): every
  position, direction and colour is compared with the golden value;
* **consistent**, when the student sampled the pixel elsewhere (another spp
  or jitter): positions are not comparable, so directions are checked
  against the optics of the student's own hit (the mirror direction, Snell's
  law with the golden material's index, the direction to the golden scene's
  light), and colours and weights with looser tolerances; the discrete facts
  (prims, which rays exist, shadow verdicts, entering, total internal
  reflection) are compared as in strict mode.

Hits at ``t = 0`` or ``t ~ 1e-16`` are data: a hit (or a shadow blocker) on
the ray's own starting surface, closer than ``Tolerances.self_hit`` of the
scene's size, is recorded as a ``self_hit`` problem, never dropped.

Paths name rays for reports and drawings: ``p0/s1/reflected/refracted`` is
probe 0, sample 1, the refracted child of its reflected child; a shadow ray
is ``<ray path>/shadow=<light prim>``. :func:`ray_at` finds a path's ray in a
document.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from .tree_colours import composed_colour, delta_e_2000
from .tree_geometry import vector, angle_degrees, facing_normal, mirror_direction, scene_size, snell_direction, towards_light

RAY_KINDS = ("primary", "reflected", "refracted")
MAX_CANDIDATES = 16
"""With other sample counts, the student samples (nearest by primary direction) tried against each golden sample."""
SHADOW_MARK = "/shadow="


@dataclass(frozen=True)
class Tolerances:
    """How far a student's value may be from the golden one and still match.

    Lengths are fractions of the scene's size (:func:`scene_size`), so a
    scene in millimetres and one in kilometres are graded alike. Colours are
    CIEDE2000 differences of the linear RGB values (sRGB primaries, D65),
    about 1 being a just noticeable difference. ``loose_*`` apply in the
    consistent mode (a student who sampled the pixel elsewhere).

    Rounding differences grow down the tree (a float32 tracer's reflected
    rays off curved glass drift by 0.4 degrees at depth 5 of the showcase),
    so the tolerances on points, directions and normals *against the golden
    values* are multiplied by ``depth_growth ** (depth - 1)``. A ray's
    direction is also checked, at the base tolerance and any depth, against
    the optics of the student's own parent hit, which rounding does not move.
    """

    def grown(self, value: float, depth: int) -> float:
        """``value`` widened for a ray of ``depth`` (1 for primary rays)."""
        return value * self.depth_growth ** (depth - 1)

    point: float = 1e-3  # hit points, as a fraction of the scene's size
    angle_degrees: float = 0.25  # directions and normals
    delta_e: float = 1.0  # local and returned colours (CIEDE2000)
    weight: float = 1e-3  # weights w_r, w_t (absolute)
    transmittance: float = 0.01  # shadow factors (absolute)
    self_hit: float = 1e-4  # a hit closer than this fraction of the scene's size to its own surface is a self-hit
    depth_growth: float = 4.0  # tolerances against golden values grow by this factor per generation
    same_sample_degrees: float = 1e-4  # primary rays this close are the same sample (strict mode)
    loose_angle_degrees: float = 60.0  # normals in the consistent mode, at any depth: catches a reversed normal
    loose_delta_e: float = 5.0
    loose_weight: float = 0.05  # Fresnel weights change with the angle
    loose_colour_margin: float = 0.01  # linear RGB, around the range of a pixel's samples

    @classmethod
    def from_mapping(cls, mapping: dict | None) -> "Tolerances":
        """Defaults overridden by ``mapping`` (e.g. a rubric's table); unknown keys and values <= 0 are refused."""
        if mapping is None:
            return cls()
        if isinstance(mapping, Tolerances):
            return mapping
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(mapping) - known)
        if unknown:
            raise ValueError(f"unknown tree tolerance {unknown[0]!r} (known: {', '.join(sorted(known))})")
        for key, value in mapping.items():
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
                raise ValueError(f"tree tolerance {key} must be a number > 0, got {value!r}")
        return cls(**{k: float(v) for k, v in mapping.items()})


@dataclass
class ShadowMatch:
    """A golden shadow ray and the student's for the same light at the matched hit (either may be None)."""

    path: str
    light: str
    ray: "RayMatch"
    golden: dict | None
    student: dict | None
    status: str = "ok"  # ok | mismatch | missing | extra
    problems: dict = field(default_factory=dict)


@dataclass
class RayMatch:
    """A golden ray and the student's ray at the same path (either may be None).

    ``status``: ``ok``; ``mismatch`` (same prim, some field out of tolerance,
    see ``problems``); ``off-course`` (the same prim from a wrong direction
    or at a wrong point: its hit, shadow rays and subtree are consequences,
    not compared); ``wrong-hit`` (another prim, or a hit against an
    escape); ``edge`` (another prim hit at the golden point, within the point
    tolerance: where two prims meet; right, but its subtree is not compared);
    ``missing`` (the student has no such ray); ``unmatched`` (below
    a ray that did not match: not compared); ``extra`` (only the student has
    it). ``strict`` tells the comparison mode of its sample.
    """

    path: str
    kind: str
    depth: int
    golden: dict | None
    student: dict | None
    parent: "RayMatch | None"
    strict: bool
    status: str = "ok"
    problems: dict = field(default_factory=dict)
    children: list = field(default_factory=list)
    shadows: list = field(default_factory=list)
    pixel_locals: list = field(default_factory=list)  # consistent mode: the local colours of every student sample at this path

    @property
    def ray(self) -> dict:
        """The golden ray, or the student's for an extra one."""
        return self.golden if self.golden is not None else self.student

    @property
    def compared(self) -> bool:
        """Both rays exist and hit the same prim (or both escaped): their fields were compared."""
        return self.status in ("ok", "mismatch")


@dataclass
class TreeDiff:
    """All matches of one golden document against one student document."""

    rays: list  # RayMatch, depth-first, parents before children, golden and extra alike
    shadows: list  # ShadowMatch
    size: float  # the scene's size (scene units)
    max_depth: int | None  # the golden scene's depth limit, if its header gives it
    lights: dict  # light prim -> the golden header's light record
    probe_problems: list = field(default_factory=list)  # (golden probe index, message) of probes not found
    tolerances: Tolerances = field(default_factory=Tolerances)

    def golden_rays(self) -> list:
        return [m for m in self.rays if m.golden is not None]

    def extra_rays(self) -> list:
        return [m for m in self.rays if m.golden is None]


def ray_at(document: dict, path: str) -> dict | None:
    """The ray (or shadow ray) of ``document`` at ``path`` (see the module's docstring), or None if there is none."""
    ray_path, _, light = path.partition(SHADOW_MARK)
    parts = ray_path.split("/")
    try:
        probe = document["probes"][int(parts[0].removeprefix("p"))]
        ray = probe["samples"][int(parts[1].removeprefix("s"))]
    except (IndexError, ValueError, KeyError):
        return None
    for kind in parts[2:]:
        ray = next((child for child in ray["children"] if child["kind"] == kind), None)
        if ray is None:
            return None
    if light:
        if ray["hit"] is None:
            return None
        return next((s for s in ray["hit"]["shadows"] if s["light"] == light), None)
    return ray


# ---------------------------------------------------------------- matching


def _match_probes(golden: dict, student: dict | None) -> list[tuple[int, dict, dict | None]]:
    """Each golden probe with the student's probe of the same pixel, else label, else position."""
    found = []
    student_probes = [] if student is None else student["probes"]
    by_pixel = {tuple(p["pixel"]): p for p in student_probes if "pixel" in p}
    by_label = {p["label"]: p for p in student_probes}
    same_count = len(student_probes) == len(golden["probes"])
    for index, probe in enumerate(golden["probes"]):
        match = None
        if "pixel" in probe:
            match = by_pixel.get(tuple(probe["pixel"]))
        if match is None and not ("pixel" in probe and by_pixel):
            match = by_label.get(probe["label"])
            if match is None and same_count:
                match = student_probes[index]
        found.append((index, probe, match))
    return found


def _pair_samples(golden: dict, golden_samples: list, student_samples: list, tolerances: "Tolerances") -> list:
    """``(student sample, paths right elsewhere, local colours by path)`` for each golden sample.

    In order when the counts agree (nothing is right elsewhere). Otherwise
    (another spp or pattern) the student sample whose tree matches the golden
    sample's best, the nearest primary direction breaking ties; and the
    paths (relative to the sample) at which *some* student sample of the
    pixel matches the golden one: where an edge or a shadow boundary crosses
    the pixel, the golden centre's answer is one of the student's.
    """
    if len(golden_samples) == len(student_samples):
        return [(s, frozenset(), {}) for s in student_samples]
    if not student_samples:
        return [(None, frozenset(), {})] * len(golden_samples)
    directions = np.array([s["direction"] for s in student_samples], dtype=np.float64)
    paired = []
    for sample in golden_samples:
        cosines = directions @ vector(sample["direction"])
        # The nearest samples only: a file may hold thousands, and the pixel's are the nearest.
        candidates = np.argsort(-cosines, kind="stable")[:MAX_CANDIDATES]
        trials = []
        for index in candidates:
            trial = _Matcher(golden, tolerances)
            trial.sample("", sample, student_samples[index])
            trials.append(trial)
        scores = [(sum(m.status == "ok" and not m.problems for m in t.rays), cosines[i]) for i, t in zip(candidates, trials)]
        best = int(candidates[max(range(len(scores)), key=scores.__getitem__)])
        right = {m.path for t in trials for m in t.rays if m.status == "ok" and not m.problems}
        right.update(s.path for t in trials for s in t.shadows if s.status == "ok")
        local_colours: dict[str, list] = {}
        for t in trials:
            for m in t.rays:
                if m.compared and m.student["hit"] is not None:
                    local_colours.setdefault(m.path, []).append(m.student["hit"]["local"])
        paired.append((student_samples[best], frozenset(right), local_colours))
    return paired


def _excuse_edges(rays: list, shadows: list, prefix: str, right: frozenset) -> None:
    """Loose-mode rays and shadow rays of sample ``prefix`` that failed but are right in another
    sample of the pixel become ``edge``; a self-hit is never excused (acne comes and goes)."""
    if not right:
        return
    for item in rays + shadows:
        if item.golden is None or not item.path.startswith(prefix) or "self_hit" in item.problems:
            continue
        if isinstance(item, RayMatch) and item.strict:
            continue
        if item.status in ("mismatch", "off-course", "wrong-hit", "missing") and item.path[len(prefix):] in right:
            item.status = "edge"


class _Matcher:
    def __init__(self, golden: dict, tolerances: Tolerances):
        self.tol = tolerances
        self.size = scene_size(golden)
        header = golden.get("scene", {})
        self.lights = {light["prim"]: light for light in header.get("lights", [])}
        self.rays: list[RayMatch] = []
        self.shadows: list[ShadowMatch] = []

    @property
    def point_tolerance(self) -> float:
        return self.tol.point * self.size

    @property
    def self_hit_distance(self) -> float:
        return self.tol.self_hit * self.size

    def sample(self, path: str, golden: dict, student: dict | None) -> None:
        strict = student is not None and (
            angle_degrees(golden["direction"], student["direction"]) <= self.tol.same_sample_degrees
            and np.linalg.norm(vector(golden["origin"]) - vector(student["origin"])) <= self.point_tolerance
        )
        self.ray(path, golden, student, None, strict)

    def ray(self, path: str, golden: dict | None, student: dict | None, parent: RayMatch | None, strict: bool) -> RayMatch:
        base = golden if golden is not None else student
        match = RayMatch(path, base["kind"], int(base["depth"]), golden, student, parent, strict)
        self.rays.append(match)
        if golden is None:
            match.status = "extra"
        elif student is None:
            match.status = "missing" if parent is None or parent.compared else "unmatched"
        else:
            self.compare_ray(match)
            self.check_self_hit(match)
            if (golden["hit"] is None) != (student["hit"] is None) or (
                golden["hit"] is not None and golden["hit"]["prim"] != student["hit"]["prim"]
            ):
                match.status = "edge" if self.on_shared_edge(match) else "wrong-hit"
                match.problems["prim"] = {
                    "golden": None if golden["hit"] is None else golden["hit"]["prim"],
                    "student": None if student["hit"] is None else student["hit"]["prim"],
                }
            elif "direction" in match.problems:
                match.status = "off-course"
            else:
                self.compare_hit(match)
        self.children(match)
        return match

    def on_shared_edge(self, match: RayMatch) -> bool:
        """Both rays hit, other prims, at points closer than the point tolerance: where two prims meet
        (tiles of a floor, faces of a box), rounding may pick either, so neither is wrong."""
        g, s = match.golden["hit"], match.student["hit"]
        if g is None or s is None:
            return False
        distance = np.linalg.norm(vector(g["point"]) - vector(s["point"]))
        return bool(distance <= self.tol.grown(self.point_tolerance, match.depth))

    def children(self, match: RayMatch) -> None:
        golden_children = {} if match.golden is None else {c["kind"]: c for c in match.golden["children"]}
        student_children = {} if match.student is None else {c["kind"]: c for c in match.student["children"]}
        for kind in RAY_KINDS[1:]:
            g, s = golden_children.get(kind), student_children.get(kind)
            if g is None and s is None:
                continue
            if not match.compared:
                # Below a ray that did not match nothing is compared: the golden rays are
                # unmatched, the student's are extra.
                child = self.ray(f"{match.path}/{kind}", g, None, match, match.strict) if g is not None else None
                if s is not None:
                    self.ray(f"{match.path}/{kind}", None, s, match, match.strict)
                if child is not None:
                    match.children.append(child)
                continue
            match.children.append(self.ray(f"{match.path}/{kind}", g, s, match, match.strict))

    def compare_ray(self, match: RayMatch) -> None:
        """Direction and weight of a ray present in both trees."""
        g, s, problems = match.golden, match.student, match.problems
        tol = self.tol
        if match.strict:
            angle = angle_degrees(g["direction"], s["direction"])
            if angle > tol.grown(tol.angle_degrees, match.depth):
                problems["direction"] = {"golden": g["direction"], "student": s["direction"], "degrees": angle}
        if match.parent is not None and "direction" not in problems:
            expected = self.expected_direction(match)
            if expected is not None:
                angle = angle_degrees(expected, s["direction"])
                if angle > tol.angle_degrees:
                    problems["direction"] = {"expected": expected.tolist(), "student": s["direction"], "degrees": angle}
            elif match.kind == "refracted" and self.ior_of(match.parent) is not None:
                problems["direction"] = {"expected": None, "student": s["direction"], "degrees": None}
        if match.parent is not None:
            limit = tol.weight if match.strict else tol.loose_weight
            if abs(float(g["weight"]) - float(s["weight"])) > limit:
                problems["weight"] = {"golden": g["weight"], "student": s["weight"]}

    def check_self_hit(self, match: RayMatch) -> None:
        """A student ray that hits the surface its parent hit, at t ~ 0, where the golden ray does not."""
        g, s, problems = match.golden, match.student, match.problems
        if s["hit"] is None:
            return
        sh = s["hit"]
        golden_t = None if g["hit"] is None or g["hit"]["prim"] != sh["prim"] else float(g["hit"]["t"])
        parent_student = None if match.parent is None else match.parent.student
        if (
            parent_student is not None
            and parent_student["hit"] is not None
            and sh["prim"] == parent_student["hit"]["prim"]
            and float(sh["t"]) <= self.self_hit_distance
            and not (golden_t is not None and golden_t <= self.self_hit_distance)
        ):
            problems["self_hit"] = {"prim": sh["prim"], "t": sh["t"], "golden_t": golden_t}

    def compare_hit(self, match: RayMatch) -> None:
        """The hits (same prim) and their shadow rays."""
        g, s, problems, tol = match.golden, match.student, match.problems, self.tol
        if g["hit"] is None:
            return
        gh, sh = g["hit"], s["hit"]
        if match.strict:
            distance = float(np.linalg.norm(vector(gh["point"]) - vector(sh["point"])))
            if distance > tol.grown(self.point_tolerance, match.depth):
                problems["point"] = {"golden": gh["point"], "student": sh["point"], "distance": distance}
                match.status = "off-course"
                return
        # Sampled elsewhere in the pixel, a small sphere's normal turns by many degrees: only a
        # normal turned by more than loose_angle_degrees (a reversed one) is then wrong, at any depth.
        normal_limit = tol.grown(tol.angle_degrees, match.depth) if match.strict else tol.loose_angle_degrees
        angle = angle_degrees(gh["normal"], sh["normal"])
        if angle > normal_limit:
            problems["normal"] = {"golden": gh["normal"], "student": sh["normal"], "degrees": angle}
        if bool(gh["entering"]) != bool(sh["entering"]):
            problems["entering"] = {"golden": gh["entering"], "student": sh["entering"]}
        if "total_internal_reflection" in gh and "total_internal_reflection" in sh:
            if bool(gh["total_internal_reflection"]) != bool(sh["total_internal_reflection"]):
                problems["total_internal_reflection"] = {"golden": gh["total_internal_reflection"], "student": sh["total_internal_reflection"]}
        self.compare_shadows(match)

    def expected_direction(self, match: RayMatch) -> np.ndarray | None:
        """The direction the student's own parent hit implies for this ray (consistent mode)."""
        parent = match.parent.student
        hit = parent["hit"]
        if match.kind == "reflected":
            return mirror_direction(parent["direction"], hit["normal"])
        ior = self.ior_of(match.parent)
        if ior is None:
            return None
        return snell_direction(parent["direction"], self._outward(match.parent), ior)

    @staticmethod
    def ior_of(match: RayMatch) -> float | None:
        """The index of refraction at ``match``'s hit: the golden material's, else the student's, else None."""
        for ray in (match.golden, match.student):
            material = (ray["hit"] or {}).get("material") or {}
            if "ior" in material and float(material["ior"]) > 0:
                return float(material["ior"])
        return None

    @staticmethod
    def _outward(match: RayMatch) -> np.ndarray:
        """The student's normal at ``match``'s hit made outward by the golden ``entering`` of that hit."""
        d = vector(match.student["direction"])
        n = facing_normal(match.student["hit"]["normal"], d)  # faces the ray: outward when entering
        return n if match.golden["hit"]["entering"] else -n

    def compare_shadows(self, match: RayMatch) -> None:
        golden = {s["light"]: s for s in match.golden["hit"]["shadows"]}
        student = {}
        for s in match.student["hit"]["shadows"]:
            student.setdefault(s["light"], s)
        for light in list(golden) + [name for name in student if name not in golden]:
            g, s = golden.get(light), student.get(light)
            shadow = ShadowMatch(f"{match.path}{SHADOW_MARK}{light}", light, match, g, s)
            self.shadows.append(shadow)
            match.shadows.append(shadow)
            if g is None or s is None:
                shadow.status = "edge" if self.near_terminator(match, light) else "extra" if g is None else "missing"
            else:
                self.compare_shadow(shadow)
                shadow.status = "mismatch" if shadow.problems else "ok"

    def near_terminator(self, match: RayMatch, light: str) -> bool:
        """Consistent mode: the light grazes the golden hit (N.L within the angle between the golden
        and the student's normals of zero), so whether it is on the lit side depends on where in
        the pixel the sample fell."""
        if match.strict:
            return False
        gh, sh = match.golden["hit"], match.student["hit"]
        towards = self.light_direction(light, gh["point"])
        if towards is None:
            return False
        n = vector(gh["normal"]) / max(np.linalg.norm(gh["normal"]), np.finfo(float).tiny)
        n = n if gh["entering"] else -n  # the side the ray sees
        grazing = abs(90.0 - angle_degrees(n, towards))
        return grazing <= angle_degrees(gh["normal"], sh["normal"]) + self.tol.angle_degrees

    def compare_shadow(self, shadow: ShadowMatch) -> None:
        g, s, problems, tol = shadow.golden, shadow.student, shadow.problems, self.tol
        if abs(float(g["transmittance"]) - float(s["transmittance"])) > tol.transmittance:
            problems["transmittance"] = {"golden": g["transmittance"], "student": s["transmittance"]}
        g_block = None if g["blocked_by"] is None else g["blocked_by"]["prim"]
        s_block = None if s["blocked_by"] is None else s["blocked_by"]["prim"]
        if g_block != s_block:
            problems["blocked_by"] = {"golden": g["blocked_by"], "student": s["blocked_by"]}
        own = shadow.ray.student["hit"]["prim"]
        if s_block == own and float(s["blocked_by"]["t"]) <= self.self_hit_distance and not (
            g_block == own and float(g["blocked_by"]["t"]) <= self.self_hit_distance
        ):
            problems["self_hit"] = {"prim": own, "t": s["blocked_by"]["t"]}
        if shadow.ray.strict:
            angle = angle_degrees(g["direction"], s["direction"])
            expected = g["direction"]
        else:
            expected = self.light_direction(shadow.light, s.get("origin", shadow.ray.student["hit"]["point"]))
            angle = None if expected is None else angle_degrees(expected, s["direction"])
        if angle is not None and angle > tol.grown(tol.angle_degrees, shadow.ray.depth):
            problems["direction"] = {"expected": list(expected), "student": s["direction"], "degrees": angle}

    def light_direction(self, light: str, point) -> np.ndarray | None:
        return towards_light(self.lights, light, point)


def diff_trees(golden: dict, student: dict | None, tolerances: Tolerances | dict | None = None) -> TreeDiff:
    """Match and compare every ray of ``student`` against ``golden`` (validated snapshot documents).

    ``student`` None (no tree submitted) leaves every golden ray ``missing``.
    Colours are compared by :func:`compare_colours` afterwards, in one batch.
    """
    tol = Tolerances.from_mapping(tolerances)
    matcher = _Matcher(golden, tol)
    probe_problems = []
    for index, probe, match in _match_probes(golden, student):
        samples = probe["samples"]
        if match is None:
            if student is not None:
                where = f"pixel {probe['pixel']}" if "pixel" in probe else f"label {probe['label']!r}"
                probe_problems.append((index, f"no probe of {where} in the student's snapshot"))
            paired = [(None, frozenset(), {})] * len(samples)
        else:
            paired = _pair_samples(golden, samples, match["samples"], tol)
        for number, (g, (s, right, local_colours)) in enumerate(zip(samples, paired)):
            first_ray, first_shadow = len(matcher.rays), len(matcher.shadows)
            prefix = f"p{index}/s{number}"
            matcher.sample(prefix, g, s)
            rays = matcher.rays[first_ray:]
            _excuse_edges(rays, [x for x in matcher.shadows[first_shadow:] if not x.ray.strict], prefix, right)
            for m in rays:
                m.pixel_locals = local_colours.get(m.path[len(prefix):], [])
    scene = golden.get("scene", {})
    diff = TreeDiff(
        rays=matcher.rays,
        shadows=matcher.shadows,
        size=matcher.size,
        max_depth=scene.get("max_depth"),
        lights=matcher.lights,
        probe_problems=probe_problems,
        tolerances=tol,
    )
    compare_colours(diff)
    for match in diff.rays:
        if match.status == "ok" and match.problems:
            match.status = "mismatch"
    return diff


# ---------------------------------------------------------------- colours


def _between_samples(match: RayMatch, tol: Tolerances) -> bool:
    """Consistent mode: the golden local colour lies, channel by channel, within the range of the
    student's samples of the pixel at this path (widened by ``loose_colour_margin``): where the
    colour changes fast across the pixel (a highlight, a texture, a small sphere) the golden
    centre's value is between the student's samples, not at any one of them."""
    if match.strict or len(match.pixel_locals) < 2:
        return False
    colours = np.asarray(match.pixel_locals, dtype=np.float64)
    golden = vector(match.golden["hit"]["local"])
    margin = tol.loose_colour_margin
    return bool(np.all(golden >= colours.min(axis=0) - margin) and np.all(golden <= colours.max(axis=0) + margin))


def compare_colours(diff: TreeDiff) -> None:
    """Record ``local`` problems of compared hits, and ``composition`` problems of student rays whose
    returned colour is not ``local + sum(weight * child colour)`` (with what the unweighted sum gives), in one batch."""
    tol = diff.tolerances
    hits = [m for m in diff.rays if m.compared and m.golden["hit"] is not None]
    composed = [m for m in diff.rays if m.student is not None and m.student["hit"] is not None and m.student["children"]]
    golden_local = [m.golden["hit"]["local"] for m in hits]
    student_local = [m.student["hit"]["local"] for m in hits]
    returned = [m.student["color"] for m in composed]
    weighted = [composed_colour(m.student) for m in composed]
    unweighted = [composed_colour(m.student, weighted=False) for m in composed]
    n, k = len(hits), len(composed)
    differences = delta_e_2000(golden_local + returned + returned, student_local + weighted + unweighted) if n + k else np.zeros(0)
    for match, de in zip(hits, differences[:n]):
        if de > (tol.delta_e if match.strict else tol.loose_delta_e) and not _between_samples(match, tol):
            match.problems["local"] = {"golden": match.golden["hit"]["local"], "student": match.student["hit"]["local"], "delta_e": float(de)}
    for match, de, de_unweighted in zip(composed, differences[n : n + k], differences[n + k :]):
        if de > tol.delta_e:
            match.problems["composition"] = {
                "color": match.student["color"],
                "weighted_sum": composed_colour(match.student).tolist(),
                "delta_e": float(de),
                "unweighted_delta_e": float(de_unweighted),
            }
