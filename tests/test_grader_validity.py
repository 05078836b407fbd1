"""The grader judged against a tracer it did not write (demo/independent_student/), and the tolerance model's lines.

The independent tracer was written from the student documents only, with
conventions of its own (epsilon offsets, its own jitter, no weight cut-off,
Fresnel on the last generation). Its correct variants must get every point
with no diagnosis; each of its bugs must be named by its code. The other
tests here pin single lines of ``docs/grading.md``: the weight cut-off, a CSG
hit that names its operand, the accounting of missing files, a dielectric
golden, the messages.
"""

from __future__ import annotations

import copy
import json
import re

import pytest

import whitted
from whitted.cli import main
from whitted.core import trace_format
from whitted.grader.trees import grade_trees
from whitted.tracer import probe, snapshot

from conftest import ROOT, a3_subset

from independent_student.handin import hand_in

CASES = ["refraction", "csg-lens", "textured-floor", "depth-3"]
CORRECT = ["correct", "tmin", "offset-along-ray", "offset-1e-4", "minimal", "rounded", "float32", "spp4"]
BUGS = {  # variant -> (case, the code it must get there)
    "inverted-ratio": ("refraction", "inverted-ratio"),
    "csg-operand-prim": ("csg-lens", "csg-operand-named"),
    "depth-short": ("depth-3", "depth-off-by-one"),
    "no-texture": ("textured-floor", "texture-color"),
    "acne": ("csg-lens", "self-intersection"),
}
BUG_CASES = {  # the cases each bug is handed in on: its own, and those where a knock-on code could wrongly appear
    "inverted-ratio": ["refraction", "csg-lens"],
    "csg-operand-prim": ["csg-lens"],
    "depth-short": CASES,
    "no-texture": ["textured-floor"],
    "acne": ["csg-lens", "depth-3"],
}


@pytest.fixture(scope="module")
def graded(tmp_path_factory):
    """Goldens of a few a3 cases; the independent tracer's correct variants and bugs handed in and graded."""
    folder = tmp_path_factory.mktemp("validity")
    assignment = a3_subset(folder / "a3", CASES)
    golden, submissions, report = folder / "golden", folder / "submissions", folder / "report"
    assert main(["golden", str(assignment), "-o", str(golden), "--workers", "1", "--quiet"]) == 0
    for variant in CORRECT:
        hand_in(assignment, submissions / variant, variant)
    for variant in BUGS:  # a bug where it shows (make demo hands in every bug on every case)
        hand_in(assignment, submissions / variant, variant, cases=BUG_CASES[variant])
    assert main(["grade", "--golden", str(golden), "--submissions", str(submissions), "-o", str(report), "--workers", "0", "--quiet"]) == 0
    return {variant: json.loads((report / variant / "feedback.json").read_text()) for variant in CORRECT + list(BUGS)}


@pytest.mark.parametrize("variant", CORRECT)
def test_a_correct_tracer_of_other_conventions_gets_every_point_and_no_diagnosis(graded, variant):
    feedback = graded[variant]
    for case in feedback["cases"]:
        assert case["diagnoses"] == [] and case["score"] == case["points"], (case["case"], case["concepts"], case["diagnoses"])


@pytest.mark.parametrize("variant", sorted(BUGS))
def test_each_bug_of_the_independent_tracer_is_named_by_its_code(graded, variant):
    name, code = BUGS[variant]
    case = next(c for c in graded[variant]["cases"] if c["case"] == name)
    codes = [d["code"] for d in case["diagnoses"]]
    assert code in codes and case["score"] < case["points"], (codes, case["concepts"])
    for other in graded[variant]["cases"]:
        if other["case"] in BUG_CASES[variant] and other["score"] < other["points"]:
            assert {d["code"] for d in other["diagnoses"]} & {code, "surface-acne"}, (other["case"], other["diagnoses"])


def test_the_inverted_ratio_names_the_hit_both_indices_and_both_angles(graded):
    case = next(c for c in graded["inverted-ratio"]["cases"] if c["case"] == "refraction")
    (diagnosis,) = [d for d in case["diagnoses"] if d["code"] == "inverted-ratio"]
    message = diagnosis["message"]
    assert re.search(r"at /World/[\w/]+ \(p\d/s\d[/a-z]*\)", message), message
    assert re.search(r"(n1 = 1, n2 = 1\.5|index 1 into one of 1\.5)", message), message
    assert len(re.findall(r"\d+\.\d degrees", message)) >= 2, message  # the incidence, and Snell's (and the student's)
    assert "n2/n1" in message and "n1/n2" in message
    assert [d["code"] for d in case["diagnoses"]] == ["inverted-ratio"]  # no knock-on codes in other concepts
    assert all(credit == 1 for concept, credit in case["concepts"].items() if concept not in ("refraction",)), case["concepts"]


def test_a_tree_one_level_short_gets_the_depth_code_only(graded):
    """The missing last generation is the depth's: no "no total internal reflection" where the tree just stops."""
    for case in graded["depth-short"]["cases"]:
        codes = {d["code"] for d in case["diagnoses"]}
        assert codes <= {"depth-off-by-one"}, (case["case"], codes)


def test_a_missing_texture_loses_the_image_credit_too(graded):
    case = next(c for c in graded["no-texture"]["cases"] if c["case"] == "textured-floor")
    assert case["image"]["level"] != "full" and case["image"]["metrics"]["lost_detail"] > 0.005, case["image"]
    assert case["concepts"]["textures"] < 1 and "local" not in {d["concept"] for d in case["diagnoses"]}


# ---------------------------------------------------------------- single lines of the tolerance model


@pytest.fixture(scope="module")
def refraction_scene():
    return whitted.load(ROOT / "scenes" / "assignments" / "a3" / "scenes" / "refraction.usda").with_settings(width=160, height=120)


def _document(scene, pixels):
    return trace_format.loads(trace_format.dumps(snapshot.snapshot(scene, probe.probe_pixels(scene, pixels))))


def test_rays_below_the_cut_off_that_one_side_omits_are_not_errors(refraction_scene):
    golden = _document(refraction_scene, [(124, 40), (30, 42)])
    assert golden["scene"]["min_weight"] == 1e-5
    uncut = _document(refraction_scene.with_settings(min_weight=0), [(124, 40), (30, 42)])
    assert sum(1 for p in uncut["probes"] for _ in trace_format.iter_rays(p)) > sum(1 for p in golden["probes"] for _ in trace_format.iter_rays(p))
    grade = grade_trees(golden, uncut, features=refraction_scene.features)
    assert grade.diagnoses == [] and all(v == 1 for v in grade.credit.values()), grade.failed_checks
    assert "negligible" in [m.status for m in grade.diff.rays]
    # A tree of an earlier build (no cut-off, no min_weight in its header) against it, and the other way round.
    old = copy.deepcopy(uncut)
    del old["scene"]["min_weight"]
    assert grade_trees(golden, old, features=refraction_scene.features).diagnoses == []
    assert grade_trees(old, golden, features=refraction_scene.features).diagnoses == []


def test_a_csg_hit_that_names_its_operand_loses_csg_credit_with_a_line_and_garbage_costs_more():
    scene = whitted.load(ROOT / "scenes" / "assignments" / "a3" / "scenes" / "csg_lens.usda").with_settings(width=160, height=120)
    golden = _document(scene, [(70, 76)])
    named = copy.deepcopy(golden)
    for ray in trace_format.iter_rays(named["probes"][0]):
        if ray["hit"] is not None and "csg" in ray["hit"]:
            ray["hit"]["prim"] = ray["hit"]["csg"]["operand"]
    grade = grade_trees(golden, trace_format.loads(trace_format.dumps(named)), features=scene.features)
    assert grade.credit["csg"] < 1 and all(v == 1 for k, v in grade.credit.items() if k != "csg"), grade.credit
    (diagnosis,) = grade.diagnoses
    assert diagnosis.code == "csg-operand-named"
    assert re.search(r"CSG hits name /World/Lens/\w+ where the golden names /World/Lens", diagnosis.message)
    # The same tree with garbage in every local colour, span and transmittance: it loses far more.
    for ray in trace_format.iter_rays(named["probes"][0]):
        if ray["hit"] is not None:
            ray["hit"]["local"] = [0.9, 0.0, 0.5]
            for shadow in ray["hit"]["shadows"]:
                shadow["transmittance"] = 0.5
            if "csg" in ray["hit"]:
                ray["hit"]["csg"]["spans"] = [[0.0, 1.0]]
    grade = grade_trees(golden, trace_format.loads(trace_format.dumps(named)), features=scene.features)
    assert grade.credit["local"] == 0 and grade.credit["shadows"] < 0.5, grade.credit


def test_a_case_with_no_files_reports_no_encoding_loss_and_names_each_missing_tree(tmp_path):
    assignment = a3_subset(tmp_path / "a3", ["depth-3"])
    golden = tmp_path / "golden"
    assert main(["golden", str(assignment), "-o", str(golden), "--workers", "1", "--quiet"]) == 0
    (tmp_path / "submissions" / "nobody").mkdir(parents=True)
    (tmp_path / "submissions" / "nobody" / "readme.txt").write_text("sorry")
    assert main(["grade", "--golden", str(golden), "--submissions", str(tmp_path / "submissions"), "-o", str(tmp_path / "report"), "--workers", "0", "--quiet"]) == 0
    (case,) = json.loads((tmp_path / "report" / "nobody" / "feedback.json").read_text())["cases"]
    assert "encoding" not in case["concepts"] and all(v == 0 for v in case["concepts"].values()), case["concepts"]
    (missing,) = [d for d in case["diagnoses"] if d["code"] == "missing-tree"]
    assert len(missing["evidence"]["probes"]) == 4 and all(f"depth-3.px{x}_{y}.tree.json" in missing["message"] for x, y in missing["evidence"]["probes"])
    header = (tmp_path / "report" / "grades.csv").read_text().splitlines()[0]
    assert "concept:encoding" not in header
    page = (tmp_path / "report" / "nobody" / "index.html").read_text()
    assert "none credit" not in page and "no credit" in page


DIELECTRIC_SCENE = """#usda 1.0
(
    defaultPrim = "World"
    upAxis = "Y"
    metersPerUnit = 1
)

def Xform "World"
{
    def Camera "Camera"
    {
        double3 xformOp:translate = (0, 0, 6)
        uniform token[] xformOpOrder = ["xformOp:translate"]
    }
    def SphereLight "Lamp"
    {
        float inputs:intensity = 1
        double3 xformOp:translate = (2, 3, 4)
        uniform token[] xformOpOrder = ["xformOp:translate"]
    }
    def Sphere "Ball" (prepend apiSchemas = ["MaterialBindingAPI"])
    {
        double radius = 1
        rel material:binding = </World/Glass>
    }
    def Material "Glass" (prepend apiSchemas = ["WhittedMaterialAPI"])
    {
        color3f whitted:diffuseColor = (1, 1, 1)
        float whitted:kd = 0.05
        float whitted:kr = 0.1
        float whitted:kt = 0.9
        float whitted:ior = 1.5
        token whitted:fresnel = "dielectric"
    }
}
"""


def test_a_golden_with_dielectric_fresnel_grades(tmp_path):
    folder = tmp_path / "a9"
    (folder / "scenes").mkdir(parents=True)
    (folder / "scenes" / "ball.usda").write_text(DIELECTRIC_SCENE)
    (folder / "assignment.toml").write_text('title = "Dielectric"\n\n[[cases]]\nname = "ball"\nscene = "scenes/ball.usda"\n'
                                            'width = 32\nheight = 24\ndepth = 3\nprobes = [[16, 12]]\npoints = 1\n')
    assert main(["check", str(folder)]) == 0
    golden = tmp_path / "golden"
    assert main(["golden", str(folder), "-o", str(golden), "--workers", "1", "--quiet"]) == 0
    tree = json.loads((golden / "ball.px16_12.tree.json").read_text())
    assert tree["probes"][0]["samples"][0]["hit"]["material"]["fresnel"] == "dielectric"
    student = tmp_path / "submissions" / "self"
    student.mkdir(parents=True)
    for name in ("ball.png", "ball.px16_12.tree.json"):
        student.joinpath(name).write_bytes((golden / name).read_bytes())
    assert main(["grade", "--golden", str(golden), "--submissions", str(student.parent), "-o", str(tmp_path / "report"), "--workers", "0", "--quiet"]) == 0
    feedback = json.loads((tmp_path / "report" / "self" / "feedback.json").read_text())
    assert feedback["total"] == feedback["max"] == 1


def test_check_prints_the_coverage_of_a3_and_no_warning(capsys):
    assert main(["check", str(ROOT / "scenes" / "assignments" / "a3")]) == 0
    out, err = capsys.readouterr()
    assert "warning" not in err, err
    assert "depth-5: ok; probes judge" in out and "rays to depth 5 of 5" in out and "csg-lens: ok; probes judge" in out


def test_check_warns_of_a_concept_no_probe_judges_and_probes_suggests_robust_pixels(tmp_path, capsys):
    assignment = a3_subset(tmp_path / "a3", ["depth-3"])
    text = (assignment / "assignment.toml").read_text()
    (assignment / "assignment.toml").write_text(re.sub(r"probes = \[.*\]", "probes = [[4, 4], [64, 76]]", text))
    assert main(["check", str(assignment)]) == 0
    _, err = capsys.readouterr()
    assert "warning: assignment.toml: case 'depth-3' (cases[0]): no probe judges depth: the deepest golden ray of its probes has depth 2, the limit is 3" in err
    assert main(["probes", str(assignment), "depth-3", "--count", "2", "--stride", "8"]) == 0
    out, _ = capsys.readouterr()
    picked = re.search(r"^probes = (\[.*\])$", out, re.M)
    assert picked and "reaches depth 3" in out, out
    (assignment / "assignment.toml").write_text(re.sub(r"probes = \[.*\]", f"probes = {picked.group(1)}", text))
    assert main(["check", str(assignment)]) == 0
    _, err = capsys.readouterr()
    assert "no probe judges depth" not in err and "is not robust" not in err, err
