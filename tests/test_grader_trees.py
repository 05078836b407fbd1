"""Ray-tree credit and diagnoses: whitted's own tracer, made wrong one bug at a time, against its goldens.

Each wrong tracer (demo/wrong_tracers.py) patches one of whitted's functions (the bug a student
makes); its trees of small shipped scenes must lose credit under the right
concept with the right code, while correct trees (float64, float32, another
spp) get full credit and no diagnosis at all.
"""

from __future__ import annotations

import copy
import json

import pytest

import whitted
from whitted.core import trace_format
from whitted.grader.diagnosis import Diagnosis
from whitted.grader.tree_colours import delta_e_2000, linear_rgb_to_lab
from whitted.grader.tree_diff import Tolerances, ray_at
from whitted.grader.trees import grade_trees, mismatched_paths
from whitted.tracer import probe, snapshot

from conftest import SCENES
from wrong_tracers import BUGS, exit_with_entry_ratio, patch

WIDTH = 32  # 32x24: tiny images, a grid of 48 probes


@pytest.fixture(scope="module")
def scenes():
    return {name: whitted.load(SCENES / f"{name}.usda").with_settings(width=WIDTH) for name in ("whitted_1980", "refraction", "csg_showcase")}


@pytest.fixture(scope="module")
def goldens(scenes):
    """The golden snapshot of each scene's probe grid, traced once for the module."""
    return {name: document(ir, grid(ir)) for name, ir in scenes.items()}


def grid(ir):
    s = ir.settings
    return [(x, y) for y in range(2, s.height, 4) for x in range(2, s.width, 4)]


def document(ir, pixels, precision="float64"):
    """The snapshot of ``pixels`` as a student's file would be read: written canonically, then validated."""
    probes = probe.probe_pixels(ir, pixels, precision)
    return trace_format.loads(trace_format.dumps(snapshot.snapshot(ir, probes)))


@pytest.mark.parametrize("scene, target, wrong, concept, code", BUGS, ids=[f"{b[4]}:{b[1].rsplit('.', 1)[1]}" for b in BUGS])
def test_a_wrong_tracer_loses_credit_under_its_concept_with_its_code(scenes, goldens, monkeypatch, scene, target, wrong, concept, code):
    ir = scenes[scene]
    pixels = grid(ir)
    golden = goldens[scene]
    patch(monkeypatch, target, wrong)
    student = document(ir, pixels)
    monkeypatch.undo()
    grade = grade_trees(golden, student, features=ir.features, case="a3")
    assert grade.credit[concept] < 1
    found = [(d.concept, d.code) for d in grade.diagnoses]
    assert (concept, code) in found, found
    diagnosis = next(d for d in grade.diagnoses if d.code == code)
    assert diagnosis.case == "a3" and diagnosis.message and diagnosis.evidence
    assert set(diagnosis.to_json()) == {"case", "concept", "code", "message", "evidence"}
    assert json.loads(json.dumps(grade.to_json()))["diagnoses"][0]["case"] == "a3"
    assert grade.matched_rays < grade.golden_rays or grade.extra_rays or any(s != "ok" for s in grade.shadow_status.values())


# At 32x24 one of whitted_1980's grid probes lies on a shadow's edge, which another sampling
# of the pixel crosses: its spp test probes the pixels inside regions that reach glass and mirror.
SPP_PROBES = {"whitted_1980": [(18, 10), (10, 10), (14, 6), (22, 10), (26, 14)], "refraction": None, "csg_showcase": None}


@pytest.mark.parametrize("scene", ["whitted_1980", "refraction", "csg_showcase"])
def test_correct_trees_get_full_credit_and_no_diagnosis(scenes, goldens, scene):
    ir = scenes[scene]
    pixels = grid(ir)
    golden = goldens[scene]
    for student in (copy.deepcopy(golden), document(ir, pixels, "float32")):
        grade = grade_trees(golden, student, features=ir.features)
        assert grade.diagnoses == []
        assert set(grade.credit) >= {"primary", "local", "shadows", "reflection", "depth"}
        assert all(share == 1 for share in grade.credit.values()), grade.credit
        assert grade.matched_rays == grade.golden_rays
    # Another spp samples other points of each pixel: compared by the optics of the student's own hits.
    pixels = SPP_PROBES[scene] or pixels
    golden = goldens[scene] if SPP_PROBES[scene] is None else document(ir, pixels)
    grade = grade_trees(golden, document(ir.with_settings(samples_per_pixel=4), pixels), features=ir.features)
    assert grade.diagnoses == [] and all(share == 1 for share in grade.credit.values()), grade.credit
    assert grade.golden_rays > len(pixels)  # the probes reach reflected and refracted rays


SAMPLED_ELSEWHERE = [BUGS[i] for i in (0, 4, 5, 8)]  # self-intersection, reflection-unweighted, depth, light-direction


@pytest.mark.parametrize("scene, target, wrong, concept, code", SAMPLED_ELSEWHERE, ids=[b[4] for b in SAMPLED_ELSEWHERE])
def test_a_wrong_tracer_sampling_elsewhere_is_diagnosed_too(scenes, goldens, monkeypatch, scene, target, wrong, concept, code):
    """The leniency for another spp (edges, highlights, terminators) does not hide a bug."""
    ir = scenes[scene]
    patch(monkeypatch, target, wrong)
    student = document(ir.with_settings(samples_per_pixel=4), grid(ir))
    monkeypatch.undo()
    grade = grade_trees(goldens[scene], student, features=ir.features)
    assert grade.credit[concept] < 1
    assert (concept, code) in [(d.concept, d.code) for d in grade.diagnoses]


def test_a_missing_tree_loses_all_tree_credit(scenes):
    ir = scenes["whitted_1980"]
    golden = document(ir, [(18, 10)])
    grade = grade_trees(golden, None, features=ir.features)
    assert grade.credit and all(share == 0 for share in grade.credit.values())
    assert [d.code for d in grade.diagnoses] == ["missing-tree"]
    assert set(grade.ray_status.values()) <= {"missing", "unmatched"} and grade.matched_rays == 0


def test_a_self_hit_at_t_zero_is_read_and_diagnosed(scenes):
    """A snapshot rounded to 6 decimals turns t ~ 1e-16 into 0: legal data, diagnosed, never dropped."""
    ir = scenes["whitted_1980"]
    golden = document(ir, [(18, 10)])
    student = copy.deepcopy(golden)
    hit = student["probes"][0]["samples"][0]["hit"]
    shadow = next(s for s in hit["shadows"] if s["blocked_by"] is None)
    shadow.update(transmittance=0.0, blocked_by={"prim": hit["prim"], "t": 0.0})
    student = trace_format.loads(trace_format.dumps(student))
    grade = grade_trees(golden, student, features=ir.features)
    assert ("shadows", "self-intersection") in [(d.concept, d.code) for d in grade.diagnoses]
    assert grade.credit["shadows"] < 1


def test_mismatched_paths_name_golden_rays_for_the_drawing(scenes, goldens, monkeypatch):
    ir = scenes["whitted_1980"]
    pixels = grid(ir)
    golden = goldens["whitted_1980"]
    monkeypatch.setattr("whitted.tracer.wavefront.refract", exit_with_entry_ratio)
    student = document(ir, pixels)
    grade = grade_trees(golden, student, features=ir.features)
    paths = mismatched_paths(grade)
    assert paths and set(paths.values()) <= {"mismatch", "off-course", "wrong-hit", "missing", "unmatched", "extra"}
    for path, status in paths.items():
        assert ray_at(student if status == "extra" else golden, path) is not None, path
    assert all(grade.ray_status[p] in ("ok", "edge") for p in grade.ray_status if p not in paths)
    assert ray_at(golden, "p0/s0/refracted/refracted/refracted/refracted") is None


def test_colour_differences_use_linear_rgb_in_lab():
    white = linear_rgb_to_lab([[1.0, 1.0, 1.0]])[0]
    # sRGB's published matrix maps white to D65 to 4 digits: a* and b* of white stay below 0.01.
    assert white[0] == pytest.approx(100) and abs(white[1]) < 0.01 and abs(white[2]) < 0.01
    # Linear 0.214 is sRGB-encoded 0.5: mid grey, L about 53.4 (a decoded reading would give about 21).
    assert linear_rgb_to_lab([[0.214041, 0.214041, 0.214041]])[0, 0] == pytest.approx(53.39, abs=0.05)
    assert delta_e_2000([[0.2, 0.3, 0.4]], [[0.2, 0.3, 0.4]]) == pytest.approx([0])
    assert delta_e_2000([[0.2, 0.3, 0.4]], [[0.4, 0.3, 0.2]])[0] > 10


def test_tolerances_are_checked_and_scale_with_the_scene(scenes):
    with pytest.raises(ValueError, match="unknown tree tolerance 'pointt'"):
        Tolerances.from_mapping({"pointt": 1})
    with pytest.raises(ValueError, match="angle_degrees must be a number > 0"):
        Tolerances.from_mapping({"angle_degrees": -1})
    ir = scenes["whitted_1980"]
    golden = document(ir, [(18, 10)])
    moved = copy.deepcopy(golden)
    root = moved["probes"][0]["samples"][0]
    hit = root["hit"]
    # The hit 0.1 scene units further along the ray (beyond 1e-3 of the scene's size), with t, the new rays'
    # and the shadow rays' origins moved with it: consistent numbers, at another point.
    shift = [0.1 * c for c in root["direction"]]
    hit["point"] = [p + d for p, d in zip(hit["point"], shift)]
    hit["t"] += 0.1
    for ray in root["children"] + hit["shadows"]:
        ray["origin"] = [p + d for p, d in zip(ray["origin"], shift)]
    grade = grade_trees(golden, moved, features=ir.features)
    assert grade.ray_status["p0/s0"] == "off-course" and grade.credit["primary"] < 1
    wide = grade_trees(golden, moved, features=ir.features, tolerances={"point": 0.05, "angle_degrees": 10})
    assert wide.credit["primary"] == 1, wide.failed_checks


def test_a_diagnosis_is_json_ready():
    d = Diagnosis("", "depth", "depth-off-by-one", "words", {"count": 1}).for_case("showcase")
    assert d.to_json() == {"case": "showcase", "concept": "depth", "code": "depth-off-by-one", "message": "words", "evidence": {"count": 1}}


def test_a_csg_cavity_normal_not_flipped_costs_csg_credit_only(scenes, goldens):
    """The image of an opaque solid is the same either way: only the tree's normal and entering show it."""
    ir = scenes["csg_showcase"]
    golden = goldens["csg_showcase"]
    grade = grade_trees(golden, document(ir, grid(ir), "float32"), features=ir.features)
    assert grade.credit["csg"] == 1 and grade.diagnoses == []
    student = copy.deepcopy(golden)
    flipped = 0
    for probe_record in student["probes"]:
        for ray in trace_format.iter_rays(probe_record):
            hit = ray["hit"]
            if hit is not None and "csg" in hit and ray["kind"] == "primary":
                # The operand's own normal kept (a difference's cavity not flipped): the ray seems to leave the solid.
                hit["normal"] = [-c for c in hit["normal"]]
                hit["entering"] = not hit["entering"]
                flipped += 1
    assert flipped  # the probes see CSG solids
    grade = grade_trees(golden, student, features=ir.features)
    assert grade.credit["csg"] < 1 and grade.credit["primary"] == 1
    assert ("csg", "csg-mismatch") in [(d.concept, d.code) for d in grade.diagnoses]


SCENE_UNIT_KEYS = ("origin", "point", "t", "length", "eye", "window_origin", "window_u", "window_v", "position", "points", "span", "spans")


def scaled(document: dict, factor: float):
    """``document`` with the whole scene scaled by ``factor``: positions and lengths, not directions or colours."""

    def walk(value, key=None):
        if isinstance(value, dict):
            if key == "blocked_by":
                return {k: walk(v, "t" if k == "t" else None) for k, v in value.items()}
            return {k: walk(v, k) for k, v in value.items()}
        if isinstance(value, list):
            if key == "object_to_world":
                return [[c * factor for c in row] if i < 3 else row for i, row in enumerate(value)]
            return [walk(v, key) for v in value]
        if isinstance(value, float | int) and not isinstance(value, bool) and key in SCENE_UNIT_KEYS:
            return value * factor
        return value

    return trace_format.loads(trace_format.dumps(walk(document)))


def test_the_grade_does_not_depend_on_the_scene_units(scenes, goldens, monkeypatch):
    ir = scenes["whitted_1980"]
    golden = goldens["whitted_1980"]
    monkeypatch.setattr("whitted.tracer.wavefront.refract", exit_with_entry_ratio)
    student = document(ir, grid(ir))
    reference = grade_trees(golden, student, features=ir.features)
    for factor in (1e-3, 1e3):
        grade = grade_trees(scaled(golden, factor), scaled(student, factor), features=ir.features)
        assert grade.credit == reference.credit and grade.ray_status == reference.ray_status
        assert [d.code for d in grade.diagnoses] == [d.code for d in reference.diagnoses]


def test_odd_but_valid_student_trees_are_graded_not_crashed_on(scenes, goldens):
    """Student files are untrusted: a reversed normal, a material without an index, thousands of samples."""
    ir = scenes["whitted_1980"]
    golden = document(ir, [(18, 10)])
    student = copy.deepcopy(golden)
    root = student["probes"][0]["samples"][0]
    root["hit"]["normal"] = [-c for c in root["hit"]["normal"]]
    for ray in trace_format.iter_rays(student["probes"][0]):
        if ray["hit"] is not None:
            ray["hit"]["material"] = {"name": "mine"}
    grade = grade_trees(golden, trace_format.loads(trace_format.dumps(student)), features=ir.features)
    assert grade.credit["primary"] < 1 and any(d.concept == "primary" for d in grade.diagnoses)
    many = copy.deepcopy(golden)
    many["probes"][0]["samples"] = [golden["probes"][0]["samples"][0]] * 4096  # the schema's limit; valid as copied
    grade = grade_trees(golden, many, features=ir.features)
    assert grade.diagnoses == [] and all(share == 1 for share in grade.credit.values())
    other_pixel = copy.deepcopy(golden)
    other_pixel["probes"][0]["pixel"] = [0, 0]
    grade = grade_trees(golden, other_pixel, features=ir.features)
    assert [d.code for d in grade.diagnoses] == ["missing-probe"]
    assert grade.matched_rays == 0
