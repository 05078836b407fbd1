"""The structural diff of a student's ray-tree snapshot against the golden one.

Rays are matched by their place in the tree: probe (by pixel, else label,
else order), sample (in order; by the best-matching tree when the sample
counts differ), then the path of kinds from the root (``primary`` ->
``reflected`` -> ``refracted`` ...). Shadow rays are matched by light at a
matched hit. Each matched pair is compared field by field against
:class:`Tolerances`; what differs is recorded as a *problem* of the pair, with
both values, for the checks (:mod:`whitted.grader.tree_checks`) and the
diagnoses (:mod:`whitted.grader.tree_diagnoses`) to read.

Two comparison modes, per sample:

* **strict**, when the student's primary ray is the golden one (same origin
  and direction within tolerance: the same sample, another precision): every
  position, direction and normal is compared with the golden value;
* **consistent**, when the student sampled the pixel elsewhere (another spp
  or jitter): positions cannot be compared, so each number is checked
  against what the student's own rays and the golden scene imply: the
  primary ray passes through the pixel, a hit lies on the surface of the
  prim it names (the golden header's objects) with that surface's normal,
  a secondary ray obeys the optics of its parent's hit (the mirror
  direction; Snell's law with the golden interface's relative index), a
  shadow ray goes to the golden scene's light; colours and weights are
  compared with looser tolerances. Discrete facts (prims, which rays exist,
  shadow verdicts, entering, total internal reflection) are compared as in
  strict mode.

In both modes the student's numbers must agree with one another: a hit's
point is ``origin + t direction``; a secondary ray starts at its parent's
hit (within ``origin_offset``, whatever the self-intersection strategy); a
ray's colour is its local term plus its children's weighted colours, an
escaped ray's the background; a probe's colour is the mean of its samples.

What a correct tracer may do differently is never a problem
(``docs/grading.md``, "The tolerance model"): a ray that only one side
traced, whose path weight is below the golden scene's ``min_weight`` cut-off,
is ``negligible``; hits at ``t = 0`` or ``t ~ 1e-16`` are data, and a hit (or
a shadow blocker) on the ray's own starting surface, closer than
``Tolerances.self_hit`` of the scene's size, is a ``self_hit`` problem, never
dropped.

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
from .tree_geometry import (
    angle_degrees, cross, facing_normal, fresnel_reflectance, mirror_direction, refract_direction, relative_index, scene_size, towards_light, vector,
)
from .tree_surfaces import surfaces_of

RAY_KINDS = ("primary", "reflected", "refracted")
MAX_CANDIDATES = 16
"""With other sample counts, the student samples (nearest by primary direction) tried against each golden sample."""
SHADOW_MARK = "/shadow="
DEFAULT_MIN_WEIGHT = 1e-5
"""The weight cut-off assumed for a golden snapshot whose header does not give its ``min_weight`` (whitted's default)."""


@dataclass(frozen=True)
class Tolerances:
    """How far a student's value may be from the golden one (or from what its own rays imply) and still match.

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
        """``value`` widened for a ray of ``depth`` (1 for primary rays), by at most ``max_growth``."""
        return value * min(self.depth_growth ** (depth - 1), self.max_growth)

    point: float = 1e-3  # hit points, as a fraction of the scene's size
    angle_degrees: float = 0.25  # directions and normals
    delta_e: float = 1.0  # local and returned colours (CIEDE2000)
    weight: float = 1e-3  # weights w_r, w_t (absolute)
    transmittance: float = 0.01  # shadow factors (absolute)
    self_hit: float = 1e-4  # a hit closer than this fraction of the scene's size to its own surface is a self-hit
    origin_offset: float = 1e-3  # how far (fraction of the scene's size) a new ray may start from its parent's hit
    depth_growth: float = 2.0  # tolerances against golden values grow by this factor per generation
    max_growth: float = 8.0  # ... up to this factor (2 degrees, 0.8% of the scene): rounding saturates, garbage does not
    same_sample_degrees: float = 1e-4  # primary rays this close are the same sample (strict mode)
    pixel_margin: float = 0.01  # pixels: how far outside its pixel a primary ray of another sampling may pass
    loose_angle_degrees: float = 60.0  # normals in the consistent mode where the surface is not known exactly
    loose_delta_e: float = 5.0
    loose_weight: float = 0.05  # Fresnel weights change with the angle
    loose_colour_margin: float = 0.01  # linear RGB, around the range of a pixel's samples
    texture_delta_e: float = 4.0  # a textured hit below the primary ray: its footprint, which the filter averages, is the tracer's choice
    min_weight: float | None = None  # path weights below this are negligible; None: the golden header's, else 1e-5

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
    """A golden shadow ray and the student's for the same light at the matched hit (either may be None).

    ``status``: ``ok``, ``mismatch`` (see ``problems``), ``missing``,
    ``extra``, or ``edge`` (the pixel is ambiguous there: a terminator or a
    shadow's boundary crosses it, in the consistent mode).
    """

    path: str
    light: str
    ray: "RayMatch"
    golden: dict | None
    student: dict | None
    status: str = "ok"
    problems: dict = field(default_factory=dict)


@dataclass
class RayMatch:
    """A golden ray and the student's ray at the same path (either may be None).

    ``status``: ``ok``; ``mismatch`` (same prim, some field out of tolerance,
    see ``problems``); ``off-course`` (the same prim from a wrong direction
    or at a wrong point: its hit, shadow rays and subtree are consequences,
    not compared); ``wrong-hit`` (another prim, or a hit against an escape);
    ``edge`` (another prim of the scene hit at the golden point, within the
    point tolerance: where two prims meet; right; its hit and subtree are
    compared when the two surfaces agree there (the tiles of a floor), and
    are not otherwise (a box's corner)); ``missing`` (the student has no
    such ray); ``unmatched`` (below a ray that did not match: not
    compared); ``extra`` (only the student has it); ``negligible`` (only
    one side traced it, and its path weight is below the cut-off: what a
    cut-off may leave out). ``strict`` tells the comparison mode of its
    sample; ``path_weight`` is the product of the weights from the eye.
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
    path_weight: float = 1.0
    edge_compared: bool = False  # an edge whose hit and subtree were compared (the two surfaces agree there)

    @property
    def ray(self) -> dict:
        """The golden ray, or the student's for an extra one."""
        return self.golden if self.golden is not None else self.student

    @property
    def compared(self) -> bool:
        """Both rays exist and hit the same prim (or both escaped): their fields were compared."""
        return self.status in ("ok", "mismatch")

    @property
    def followed(self) -> bool:
        """Both rays exist and their hits, shadow rays and children were compared (compared, or an edge of agreeing surfaces)."""
        return self.compared or (self.status == "edge" and self.edge_compared)


@dataclass
class TreeDiff:
    """All matches of one golden document against one student document."""

    rays: list  # RayMatch, depth-first, parents before children, golden and extra alike
    shadows: list  # ShadowMatch
    size: float  # the scene's size (scene units)
    max_depth: int | None  # the golden scene's depth limit, if its header gives it
    lights: dict  # light prim -> the golden header's light record
    probe_problems: list = field(default_factory=list)  # (golden probe index, message) of probes not found
    probe_colours: list = field(default_factory=list)  # (golden probe index, problem or None) for each matched probe (after compare_colours)
    tolerances: Tolerances = field(default_factory=Tolerances)
    min_weight: float = DEFAULT_MIN_WEIGHT

    def golden_rays(self) -> list:
        return [m for m in self.rays if m.golden is not None]

    def extra_rays(self) -> list:
        return [m for m in self.rays if m.golden is None and m.status == "extra"]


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


def _pair_samples(matcher: "_Matcher", golden_samples: list, student_samples: list, pixel) -> list:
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
            trial = matcher.fresh()
            trial.sample("", sample, student_samples[index], pixel)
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


# The problems that a pixel's ambiguity (an edge, a shadow boundary) can cause in another sampling;
# the others (a self-hit, numbers that disagree with one another) are never excused.
_EXCUSABLE = frozenset({"prim", "direction", "point", "normal", "entering", "weight", "transmittance", "blocked_by", "blocker_t",
                        "total_internal_reflection", "fresnel", "length", "csg_operand", "spans", "surface"})


def _excuse_edges(rays: list, shadows: list, prefix: str, right: frozenset) -> None:
    """Loose-mode rays and shadow rays of sample ``prefix`` that failed but are right in another
    sample of the pixel become ``edge``; a self-hit is never excused (acne comes and goes)."""
    if not right:
        return
    for item in rays + shadows:
        if item.golden is None or not item.path.startswith(prefix) or not set(item.problems) <= _EXCUSABLE:
            continue
        if isinstance(item, RayMatch) and item.strict:
            continue
        if item.status in ("mismatch", "off-course", "wrong-hit", "missing") and item.path[len(prefix):] in right:
            item.status = "edge"
            if isinstance(item, RayMatch):
                item.edge_compared = False


class _Matcher:
    def __init__(self, golden: dict, tolerances: Tolerances):
        self.golden_document = golden
        self.tol = tolerances
        self.size = scene_size(golden)
        header = golden.get("scene", {})
        self.header = header
        self.lights = {light["prim"]: light for light in header.get("lights", [])}
        self.surfaces = surfaces_of(header)
        self.hit_prims = {ray["hit"]["prim"] for probe in golden["probes"] for sample in probe["samples"]
                          for ray in _walk(sample) if ray["hit"] is not None}
        self.pixel = None
        self.min_weight = tolerances.min_weight if tolerances.min_weight is not None else float(header.get("min_weight", DEFAULT_MIN_WEIGHT))
        self.rays: list[RayMatch] = []
        self.shadows: list[ShadowMatch] = []

    def fresh(self) -> "_Matcher":
        """A matcher for the same golden document with no matches yet (to try a pairing)."""
        other = object.__new__(_Matcher)
        other.__dict__.update(self.__dict__)
        other.rays, other.shadows = [], []
        return other

    @property
    def point_tolerance(self) -> float:
        return self.tol.point * self.size

    @property
    def self_hit_distance(self) -> float:
        return self.tol.self_hit * self.size

    @property
    def offset_distance(self) -> float:
        return self.tol.origin_offset * self.size

    def sample(self, path: str, golden: dict, student: dict | None, pixel=None) -> None:
        strict = student is not None and (
            angle_degrees(golden["direction"], student["direction"]) <= self.tol.same_sample_degrees
            and np.linalg.norm(vector(golden["origin"]) - vector(student["origin"])) <= self.point_tolerance
        )
        self.pixel = pixel
        self.ray(path, golden, student, None, strict)

    # ------------------------------------------------------------ rays

    def ray(self, path: str, golden: dict | None, student: dict | None, parent: RayMatch | None, strict: bool) -> RayMatch:
        base = golden if golden is not None else student
        match = RayMatch(path, base["kind"], int(base["depth"]), golden, student, parent, strict)
        match.path_weight = 1.0 if parent is None else parent.path_weight * float(base["weight"])
        self.rays.append(match)
        if golden is None:
            match.status = "negligible" if self.negligible(match) else "extra"
        elif student is None:
            if parent is not None and not parent.followed:
                match.status = "unmatched"
            else:
                match.status = "negligible" if self.negligible(match) else "missing"
        else:
            self.compare_ray(match)
            self.check_self_hit(match)
            g_hit, s_hit = golden["hit"], student["hit"]
            if g_hit is not None and s_hit is not None and g_hit["prim"] != s_hit["prim"] and self.names_operand(g_hit, s_hit["prim"]):
                # The student names the CSG operand it hit, not the solid: the rest of the hit is judged as the solid's.
                match.problems["csg_prim"] = {"golden": g_hit["prim"], "student": s_hit["prim"]}
            if "csg_prim" not in match.problems and ((g_hit is None) != (s_hit is None) or (g_hit is not None and g_hit["prim"] != s_hit["prim"])):
                match.problems["prim"] = {
                    "golden": None if g_hit is None else g_hit["prim"],
                    "student": None if s_hit is None else s_hit["prim"],
                }
                if self.on_shared_edge(match):
                    match.status = "edge"
                    match.edge_compared = self.surfaces_agree(match)
                    if match.edge_compared:
                        self.compare_hit(match)
                else:
                    match.status = "wrong-hit"
            elif {"direction", "origin", "pixel"} & match.problems.keys():
                match.status = "off-course"
            else:
                self.compare_hit(match)
        self.children(match)
        return match

    def negligible(self, match: RayMatch) -> bool:
        """A ray only one side has, whose path weight is below the cut-off (6 decimals of rounding allowed)."""
        return match.parent is not None and match.path_weight < self.min_weight * (1 + 1e-3) + 1e-6 * match.depth

    def names_operand(self, golden_hit: dict, student_prim: str) -> bool:
        """Whether ``student_prim`` is an operand of the CSG solid the golden ray hit."""
        csg = golden_hit.get("csg")
        operands = {o["prim"] for o in csg["operands"]} | {csg["operand"]} if csg else set()
        return student_prim in operands or (bool(csg) and student_prim.startswith(golden_hit["prim"] + "/"))

    def on_shared_edge(self, match: RayMatch) -> bool:
        """Both rays hit, other prims of the scene, at points closer than the point tolerance: where two prims
        meet (tiles of a floor, faces of a box), rounding may pick either, so neither is wrong. A prim the
        golden scene does not have is never an edge."""
        g, s = match.golden["hit"], match.student["hit"]
        if g is None or s is None:
            return False
        if self.header.get("objects") and not (self.surfaces.known(s["prim"]) or s["prim"] in self.hit_prims):
            return False
        distance = np.linalg.norm(vector(g["point"]) - vector(s["point"]))
        return bool(distance <= self.tol.grown(self.point_tolerance, match.depth))

    def surfaces_agree(self, match: RayMatch) -> bool:
        """At an edge, whether both hits see the same surface there (same normal and side): then what follows is comparable."""
        g, s = match.golden["hit"], match.student["hit"]
        return angle_degrees(g["normal"], s["normal"]) <= self.tol.grown(self.tol.angle_degrees, match.depth) and bool(g["entering"]) == bool(s["entering"])

    def children(self, match: RayMatch) -> None:
        golden_children = {} if match.golden is None else {c["kind"]: c for c in match.golden["children"]}
        student_children = {} if match.student is None else {c["kind"]: c for c in match.student["children"]}
        for kind in RAY_KINDS[1:]:
            g, s = golden_children.get(kind), student_children.get(kind)
            if g is None and s is None:
                continue
            if match.golden is None:
                # Below an extra ray: the student's rays are extra too (drawn, not judged one by one).
                match.children.append(self.ray(f"{match.path}/{kind}", None, s, match, match.strict))
                continue
            if not match.followed:
                # Below a ray that did not match nothing is compared: the golden rays are unmatched.
                if g is not None:
                    match.children.append(self.ray(f"{match.path}/{kind}", g, None, match, match.strict))
                continue
            match.children.append(self.ray(f"{match.path}/{kind}", g, s, match, match.strict))

    def compare_ray(self, match: RayMatch) -> None:
        """Origin, direction and weight of a ray present in both trees."""
        g, s, problems = match.golden, match.student, match.problems
        tol = self.tol
        optics = None if match.parent is None else self.expected_direction(match)
        if match.strict and optics is None:
            # A secondary ray is judged by the optics of the student's own hit, which a self-intersection offset
            # does not bend; where they are unknown (a refracted ray without an index), against the golden ray.
            angle = angle_degrees(g["direction"], s["direction"])
            if angle > tol.grown(tol.angle_degrees, match.depth):
                problems["direction"] = {"golden": g["direction"], "student": s["direction"], "degrees": angle}
        if match.parent is None:
            if abs(float(s["weight"]) - 1) > tol.weight:
                problems["weight"] = {"golden": 1.0, "student": s["weight"]}
            if not match.strict:
                self.check_pixel(match, self.pixel)
            return
        parent_hit = match.parent.student["hit"]
        distance = float(np.linalg.norm(vector(s["origin"]) - vector(parent_hit["point"])))
        if distance > self.offset_distance:
            problems["origin"] = {"expected": parent_hit["point"], "student": s["origin"], "distance": distance}
        if "direction" not in problems:
            if optics is not None:
                angle = angle_degrees(optics, s["direction"])
                if angle > tol.angle_degrees:
                    problems["direction"] = {"expected": optics.tolist(), "student": s["direction"], "degrees": angle}
            elif match.kind == "refracted" and self.eta_of(match) is not None:
                problems["direction"] = {"expected": None, "student": s["direction"], "degrees": None}
        expected = self.expected_weight(match)
        if expected is not None:
            if abs(expected - float(s["weight"])) > tol.weight:
                problems["weight"] = {"golden": g["weight"], "expected": expected, "student": s["weight"]}
        else:
            limit = tol.grown(tol.weight, match.depth) if match.strict else tol.loose_weight
            if abs(float(g["weight"]) - float(s["weight"])) > limit:
                problems["weight"] = {"golden": g["weight"], "student": s["weight"]}

    def check_pixel(self, match: RayMatch, pixel) -> None:
        """Consistent mode: the student's primary ray starts where the camera's rays start and passes through the probed pixel."""
        camera, s = self.header.get("camera"), match.student
        if pixel is None or not camera or not {"eye", "window_origin", "window_u", "window_v"} <= set(camera):
            return
        width, height = self.header.get("width"), self.header.get("height")
        if not width or not height:
            return
        origin, direction = vector(s["origin"]), vector(s["direction"])
        corner, u, v = vector(camera["window_origin"]), vector(camera["window_u"]), vector(camera["window_v"])
        orthographic = camera.get("projection") == "orthographic"
        if not orthographic and np.linalg.norm(origin - vector(camera["eye"])) > self.point_tolerance:
            match.problems["origin"] = {"expected": camera["eye"], "student": s["origin"]}
            return
        normal = cross(u, v)
        denominator = float(np.dot(direction, normal))
        if denominator == 0:
            position = None
        else:
            on_plane = origin + float(np.dot(corner - origin, normal)) / denominator * direction
            local = on_plane - corner
            position = (width * np.dot(local, u) / np.dot(u, u), height * np.dot(local, v) / np.dot(v, v))
        x, y = pixel
        m = self.tol.pixel_margin
        if position is None or not (x - m <= position[0] <= x + 1 + m and y - m <= position[1] <= y + 1 + m):
            match.problems["pixel"] = {"pixel": list(pixel), "student": None if position is None else [float(position[0]), float(position[1])]}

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

    # ------------------------------------------------------------ hits

    def compare_hit(self, match: RayMatch) -> None:
        """The hits (same prim) and their shadow rays."""
        g, s, problems, tol = match.golden, match.student, match.problems, self.tol
        if g["hit"] is None:
            return
        gh, sh = g["hit"], s["hit"]
        grown_point = tol.grown(self.point_tolerance, match.depth)
        along = vector(s["origin"]) + float(sh["t"]) * vector(s["direction"])
        t_error = float(np.linalg.norm(along - vector(sh["point"])))
        if t_error > self.point_tolerance:  # the student's own numbers: no rounding grows between them
            problems["t"] = {"student": sh["t"], "distance": t_error}
        operands = tuple(o["prim"] for o in gh["csg"]["operands"]) if "csg" in gh else ()
        if match.strict:
            distance = float(np.linalg.norm(vector(gh["point"]) - vector(sh["point"])))
            if distance > grown_point:
                problems["point"] = {"golden": gh["point"], "student": sh["point"], "distance": distance}
                if match.status != "edge":
                    match.status = "off-course"
                return
        else:
            off = self.surfaces.distance(gh["prim"], sh["point"], operands)
            if off is not None and off > self.point_tolerance:
                problems["surface"] = {"prim": gh["prim"], "student": sh["point"], "distance": off}
        exact = None if "csg" in gh else self.surfaces.normal(gh["prim"], sh["point"])
        if exact is not None:
            # The surface's own normal at the student's point, turned to the golden side (a plane's winding may face either way).
            exact = exact if np.dot(exact, vector(gh["normal"])) >= 0 else -exact
            angle, limit = angle_degrees(exact, sh["normal"]), tol.angle_degrees
            expected = exact.tolist()
        else:
            # Sampled elsewhere in the pixel, a small sphere's normal turns by many degrees: only a
            # normal turned by more than loose_angle_degrees (a reversed one) is then wrong, at any depth.
            angle = angle_degrees(gh["normal"], sh["normal"])
            limit = tol.grown(tol.angle_degrees, match.depth) if match.strict else tol.loose_angle_degrees
            expected = gh["normal"]
        if angle > limit:
            problems["normal"] = {"golden": expected, "student": sh["normal"], "degrees": angle}
        if bool(gh["entering"]) != bool(sh["entering"]):
            problems["entering"] = {"golden": gh["entering"], "student": sh["entering"]}
        below_limit = self.max_depth is None or match.depth < self.max_depth
        if below_limit and "total_internal_reflection" in gh and "total_internal_reflection" in sh:
            if bool(gh["total_internal_reflection"]) != bool(sh["total_internal_reflection"]):
                problems["total_internal_reflection"] = {"golden": gh["total_internal_reflection"], "student": sh["total_internal_reflection"]}
        if below_limit and "fresnel" in gh and "fresnel" in sh:
            interface = self.interface(match)
            if interface is not None:
                expected, limit = interface[4], tol.weight
            else:
                expected, limit = float(gh["fresnel"]), (tol.grown(tol.weight, match.depth) if match.strict else tol.loose_weight)
            if abs(expected - float(sh["fresnel"])) > limit:
                problems["fresnel"] = {"golden": gh["fresnel"], "expected": expected, "student": sh["fresnel"]}
        if "csg" in gh and "csg" in sh:
            self.compare_csg(match, gh["csg"], sh["csg"])
        self.compare_shadows(match)

    @property
    def max_depth(self) -> int | None:
        return self.header.get("max_depth")

    def compare_csg(self, match: RayMatch, golden: dict, student: dict) -> None:
        """A CSG hit's record: the solid, the operand hit, the operands it lists and the spans.

        Spans are judged where they lie in front of the ray's start (t beyond the self-hit distance): what
        a tracer may or may not clip at its start is not judged. In both modes the student's numbers must
        agree with one another (each operand span's ends on that operand's surface, each solid span's ends
        among the operands' ends, the hit at the nearest of them); the same sample is also compared with
        the golden spans."""
        problems, tol = match.problems, self.tol
        solid = match.golden["hit"]["prim"]
        if student["solid"] != solid:
            problems["csg_solid"] = {"golden": solid, "student": student["solid"]}
        if student["operand"] != golden["operand"]:
            problems["csg_operand"] = {"golden": golden["operand"], "student": student["operand"]}
        golden_names = [o["prim"] for o in golden["operands"]]
        if sorted(o["prim"] for o in student["operands"]) != sorted(golden_names):
            problems["spans"] = {"golden_operands": golden_names, "student_operands": [o["prim"] for o in student["operands"]]}
            return
        reach, limit = self.self_hit_distance, self.point_tolerance
        origin, direction = vector(match.student["origin"]), vector(match.student["direction"])
        ends = []
        for operand in student["operands"]:
            for t in operand["span"] or ():
                ends.append(float(t))
                off = self.surfaces.distance(operand["prim"], origin + float(t) * direction, (operand["prim"],))
                if off is not None and off > limit:
                    problems["spans"] = {"operand": operand["prim"], "student": operand["span"], "distance": off}
                    return
        boundaries = [float(t) for span in student["spans"] for t in span if float(t) > reach]
        if any(not any(abs(t - e) <= limit for e in ends) for t in boundaries):
            problems["spans"] = {"student": student["spans"], "operand_ends": ends}
            return
        if boundaries and abs(min(boundaries) - float(match.student["hit"]["t"])) > limit:
            problems["spans"] = {"student": student["spans"], "hit_t": match.student["hit"]["t"]}
            return
        if not match.strict:
            return
        grown = tol.grown(self.point_tolerance, match.depth)
        if not _same_spans(_visible(golden["spans"], reach), _visible(student["spans"], reach), grown):
            problems["spans"] = {"golden": golden["spans"], "student": student["spans"]}
            return
        student_operands = {o["prim"]: o["span"] for o in student["operands"]}
        for operand in golden["operands"]:
            mine = student_operands[operand["prim"]]
            g_span = [] if operand["span"] is None else _visible([operand["span"]], reach)
            s_span = [] if mine is None else _visible([mine], reach)
            if not _same_spans(g_span, s_span, grown):
                problems["spans"] = {"operand": operand["prim"], "golden": operand["span"], "student": mine}
                return

    def expected_direction(self, match: RayMatch) -> np.ndarray | None:
        """The direction the student's own parent hit implies for this ray."""
        parent = match.parent.student
        hit = parent["hit"]
        if match.kind == "reflected":
            return mirror_direction(parent["direction"], hit["normal"])
        eta = self.eta_of(match)
        if eta is None:
            return None
        return refract_direction(parent["direction"], hit["normal"], eta)

    def interface(self, hit_match: RayMatch):
        """``(kr, kt, mode, eta, F)`` of the golden material at ``hit_match``'s hit, with F at the student's own
        incidence angle, where they determine the weights: the material is given, kr is not textured, and the
        relative index is known (the golden refracted ray's bending) or not needed (kt = 0). Else None."""
        golden, student = hit_match.golden, hit_match.student
        if golden is None or student is None or golden["hit"] is None or student["hit"] is None:
            return None
        material = golden["hit"].get("material") or {}
        if not {"kr", "kt", "fresnel"} <= set(material) or "kr" in material.get("textured", ()):
            return None
        kr, kt, mode = float(material["kr"]), float(material["kt"]), material["fresnel"]
        if kt == 0:
            return kr, kt, mode, None, 0.0
        children = {c["kind"]: c for c in golden["children"]}
        if "refracted" not in children or "reflected" not in children and float(children["refracted"]["weight"]) >= kt + 1e-6:
            return None  # total internal reflection, no surface (same medium both sides), or a cut-off: the golden weights stand
        eta = relative_index(golden["direction"], golden["hit"]["normal"], children["refracted"]["direction"])
        if eta is None:
            return None
        d = vector(student["direction"])
        cos_i = abs(float(np.dot(d / max(np.linalg.norm(d), 1e-300), facing_normal(student["hit"]["normal"], d))))
        return kr, kt, mode, eta, fresnel_reflectance(mode, eta, 1.0, min(cos_i, 1.0))

    def expected_weight(self, match: RayMatch) -> float | None:
        """The weight the golden material gives this ray at the student's own angle (None where it cannot say)."""
        interface = self.interface(match.parent)
        if interface is None:
            return None
        kr, kt, _, _, f = interface
        if f >= 1:
            return None  # the student's angle is beyond the critical one: the total internal reflection check's
        return kr + kt * f if match.kind == "reflected" else kt * (1 - f)

    @staticmethod
    def eta_of(match: RayMatch) -> float | None:
        """The relative index n1/n2 of the interface ``match`` (a refracted ray) crosses: from the golden ray's
        own bending where it has one, else from the golden material's index (vacuum outside), else None."""
        parent = match.parent
        golden_child = match.golden
        if parent.golden is not None and parent.golden["hit"] is not None and golden_child is not None:
            eta = relative_index(parent.golden["direction"], parent.golden["hit"]["normal"], golden_child["direction"])
            if eta is not None:
                return eta
        for ray in (parent.golden, parent.student):
            if ray is None or ray["hit"] is None:
                continue
            material = ray["hit"].get("material") or {}
            if "ior" in material and float(material["ior"]) > 0:
                ior = float(material["ior"])
                entering = bool((parent.golden or parent.student)["hit"]["entering"])
                return 1 / ior if entering else ior
        return None

    # ------------------------------------------------------------ shadows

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
        ray = shadow.ray
        hit_point = ray.student["hit"]["point"]
        start = vector(s.get("origin", hit_point))
        if "origin" in s:
            distance = float(np.linalg.norm(start - vector(hit_point)))
            if distance > self.offset_distance:
                problems["origin"] = {"expected": hit_point, "student": s["origin"], "distance": distance}
        if abs(float(g["transmittance"]) - float(s["transmittance"])) > tol.transmittance:
            problems["transmittance"] = {"golden": g["transmittance"], "student": s["transmittance"]}
        g_block = None if g["blocked_by"] is None else g["blocked_by"]["prim"]
        s_block = None if s["blocked_by"] is None else s["blocked_by"]["prim"]
        if g_block != s_block:
            problems["blocked_by"] = {"golden": g["blocked_by"], "student": s["blocked_by"]}
        own = ray.student["hit"]["prim"]
        if s_block == own and float(s["blocked_by"]["t"]) <= self.self_hit_distance and not (
            g_block == own and float(g["blocked_by"]["t"]) <= self.self_hit_distance
        ):
            problems["self_hit"] = {"prim": own, "t": s["blocked_by"]["t"]}
        grown_point = tol.grown(self.point_tolerance, ray.depth)
        if g_block is not None and g_block == s_block and "self_hit" not in problems:
            s_t = float(s["blocked_by"]["t"])
            off = self.surfaces.distance(g_block, start + s_t * vector(s["direction"]))
            if off is not None and off > self.point_tolerance:
                problems["blocker_t"] = {"student": s_t, "distance": off}
            elif ray.strict:
                golden_start = vector(g.get("origin", ray.golden["hit"]["point"]))
                golden_point = golden_start + float(g["blocked_by"]["t"]) * vector(g["direction"])
                distance = float(np.linalg.norm(golden_point - (start + s_t * vector(s["direction"]))))
                if distance > grown_point:  # the blocker's point: t is measured from an origin a student may offset
                    problems["blocker_t"] = {"golden": g["blocked_by"]["t"], "student": s_t, "distance": distance}
        expected = self.light_direction(shadow.light, start)
        if ray.strict:
            angle = angle_degrees(g["direction"], s["direction"])
            if angle > tol.grown(tol.angle_degrees, ray.depth):
                problems["direction"] = {"expected": list(g["direction"]), "student": s["direction"], "degrees": angle}
        if "direction" not in problems and expected is not None:
            angle = angle_degrees(expected, s["direction"])
            if angle > tol.angle_degrees:
                problems["direction"] = {"expected": expected.tolist(), "student": s["direction"], "degrees": angle}
        self.compare_length(shadow, start)

    def compare_length(self, shadow: ShadowMatch, start: np.ndarray) -> None:
        """A point light's shadow ray is as long as the way to the light (a distant light's: null)."""
        g, s = shadow.golden, shadow.student
        if (g["length"] is None) != (s["length"] is None):
            shadow.problems["length"] = {"golden": g["length"], "student": s["length"]}
            return
        if s["length"] is None:
            return
        record = self.lights.get(shadow.light, {})
        if "position" in record:
            expected = float(np.linalg.norm(vector(record["position"]) - start))
        elif shadow.ray.strict:
            expected = float(g["length"])
        else:
            return
        if abs(float(s["length"]) - expected) > self.point_tolerance:
            shadow.problems["length"] = {"expected": expected, "student": s["length"]}

    def light_direction(self, light: str, point) -> np.ndarray | None:
        return towards_light(self.lights, light, point)


def _walk(ray: dict):
    stack = [ray]
    while stack:
        ray = stack.pop()
        yield ray
        stack.extend(ray["children"])


def _visible(spans, reach: float) -> list[tuple[float, float]]:
    """The parts of spans ``[[t0, t1], ...]`` in front of the ray's start (t > ``reach``): what a tracer
    may or may not clip at its start is not judged."""
    out = []
    for t0, t1 in spans:
        t0, t1 = float(t0), float(t1)
        if t1 > reach:
            out.append((max(t0, reach), t1))
    return out


def _same_spans(a: list, b: list, limit: float) -> bool:
    return len(a) == len(b) and all(abs(x0 - y0) <= limit and abs(x1 - y1) <= limit for (x0, x1), (y0, y1) in zip(a, b))


def diff_trees(golden: dict, student: dict | None, tolerances: Tolerances | dict | None = None) -> TreeDiff:
    """Match and compare every ray of ``student`` against ``golden`` (validated snapshot documents).

    ``student`` None (no tree submitted) leaves every golden ray ``missing``.
    Colours are compared by :func:`compare_colours` afterwards, in one batch.
    """
    tol = Tolerances.from_mapping(tolerances)
    matcher = _Matcher(golden, tol)
    probe_problems, probe_colours = [], []
    for index, probe, match in _match_probes(golden, student):
        samples = probe["samples"]
        pixel = probe.get("pixel")
        if match is None:
            if student is not None:
                where = f"pixel {probe['pixel']}" if "pixel" in probe else f"label {probe['label']!r}"
                probe_problems.append((index, f"no probe of {where} in the student's snapshot"))
            paired = [(None, frozenset(), {})] * len(samples)
        else:
            paired = _pair_samples(matcher, samples, match["samples"], pixel)
            probe_colours.append((index, match))
        for number, (g, (s, right, local_colours)) in enumerate(zip(samples, paired)):
            first_ray, first_shadow = len(matcher.rays), len(matcher.shadows)
            prefix = f"p{index}/s{number}"
            matcher.sample(prefix, g, s, pixel)
            rays = matcher.rays[first_ray:]
            _excuse_edges(rays, [x for x in matcher.shadows[first_shadow:] if not x.ray.strict], prefix, right)
            for m in rays:
                m.pixel_locals = local_colours.get(m.path[len(prefix):], [])
    diff = TreeDiff(
        rays=matcher.rays,
        shadows=matcher.shadows,
        size=matcher.size,
        max_depth=matcher.max_depth,
        lights=matcher.lights,
        probe_problems=probe_problems,
        probe_colours=probe_colours,
        tolerances=tol,
        min_weight=matcher.min_weight,
    )
    compare_colours(diff, golden.get("scene", {}).get("background"))
    for match in diff.rays:
        if match.status == "ok" and match.problems:
            match.status = "mismatch"
    return diff


def _samples_mean(probe: dict) -> np.ndarray:
    """The mean of a probe's sample colours (the share-weighted sum with ``sample_points``); black without samples."""
    samples = probe["samples"]
    if not samples:
        return np.zeros(3)
    colours = np.array([s["color"] for s in samples], dtype=np.float64)
    points = probe.get("sample_points")
    if points is not None and len(points) == len(samples):
        return np.sum(colours * np.array([float(p["share"]) for p in points])[:, None], axis=0)
    return colours.mean(axis=0)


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


def compare_colours(diff: TreeDiff, background=None) -> None:
    """Record ``local`` problems of compared hits; ``composition`` problems of student rays whose
    returned colour is not ``local + sum(weight * child colour)`` (with what the unweighted sum gives);
    and ``color`` problems of escaped student rays that do not return the golden background. One batch."""
    tol = diff.tolerances
    hits = [m for m in diff.rays if m.compared and m.golden["hit"] is not None and m.student["hit"] is not None]
    composed = [m for m in diff.rays if m.student is not None and m.golden is not None and m.student["hit"] is not None and m.followed]
    escaped = [m for m in diff.rays if m.compared and m.student["hit"] is None and m.golden["hit"] is None]
    golden_local = [m.golden["hit"]["local"] for m in hits]
    student_local = [m.student["hit"]["local"] for m in hits]
    returned = [m.student["color"] for m in composed]
    weighted = [composed_colour(m.student) for m in composed]
    unweighted = [composed_colour(m.student, weighted=False) for m in composed]
    escaped_expected = [m.golden["color"] if background is None else background for m in escaped]
    escaped_student = [m.student["color"] for m in escaped]
    probes = [student for _, student in diff.probe_colours]
    means = [_samples_mean(student) for student in probes]
    n, k, e = len(hits), len(composed), len(escaped)
    if not n + k + e + len(probes):
        return
    differences = delta_e_2000(
        golden_local + returned + returned + escaped_expected + [p["color"] for p in probes],
        student_local + weighted + unweighted + escaped_student + means,
    )
    probe_differences = differences[n + 2 * k + e :]
    diff.probe_colours = [
        (index, None if de <= tol.delta_e else {"student": student["color"], "mean_of_samples": mean.tolist(), "delta_e": float(de)})
        for (index, student), mean, de in zip(diff.probe_colours, means, probe_differences)
    ]
    for match, de in zip(hits, differences[:n]):
        limit = tol.delta_e if match.strict else tol.loose_delta_e
        if match.depth > 1 and (match.golden["hit"].get("material") or {}).get("textured"):
            limit = max(limit, tol.texture_delta_e)  # how wide a reflected or refracted ray's footprint grows is not specified
        if de > limit and not _between_samples(match, tol):
            match.problems["local"] = {"golden": match.golden["hit"]["local"], "student": match.student["hit"]["local"], "delta_e": float(de)}
    for match, de, de_unweighted in zip(composed, differences[n : n + k], differences[n + k : n + 2 * k]):
        if de > tol.delta_e:
            match.problems["composition"] = {
                "color": match.student["color"],
                "weighted_sum": composed_colour(match.student).tolist(),
                "delta_e": float(de),
                "unweighted_delta_e": float(de_unweighted),
            }
    for match, de, expected in zip(escaped, differences[n + 2 * k : n + 2 * k + e], escaped_expected):
        if de > tol.delta_e:
            match.problems["color"] = {"golden": list(expected), "student": match.student["color"], "delta_e": float(de)}
