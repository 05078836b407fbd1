"""Unit tests of the independent student tracer (demo/independent_student/)."""
import json
import tomllib
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from independent_student import geometry
from independent_student.files import Recorder, snapshot, srgb_encode, write_json
from independent_student.handin import VARIANTS, hand_in, read_assignment
from independent_student.scene import load_scene
from independent_student.tracer import Options, Tracer

A3 = Path(__file__).resolve().parent.parent / "scenes" / "assignments" / "a3"
WHITTED = Path(sys.executable).with_name("whitted")

HEAD = """#usda 1.0
(
    upAxis = "Y"
    renderSettingsPrimPath = "/Render/Settings"
)
def Scope "Render"
{
    def RenderSettings "Settings" (prepend apiSchemas = ["WhittedRenderSettingsAPI"])
    {
        uniform int2 resolution = (32, 24)
        int whitted:maxDepth = %(depth)d
        color3f whitted:backgroundColor = (0.2, 0.3, 0.8)
    }
}
def Xform "World"
{
    def Camera "Camera"
    {
        float focalLength = 35
        float horizontalAperture = 36
        float verticalAperture = 27
        double3 xformOp:translate = (0, 0, 5)
        uniform token[] xformOpOrder = ["xformOp:translate"]
    }
    def SphereLight "Lamp"
    {
        double3 xformOp:translate = (0, 5, 5)
        uniform token[] xformOpOrder = ["xformOp:translate"]
    }
    def Material "Glass" (prepend apiSchemas = ["WhittedMaterialAPI"])
    {
        float whitted:ka = 0
        float whitted:kd = 0
        float whitted:kt = 1
        float whitted:ior = %(ior)s
        token whitted:fresnel = "dielectric"
    }
%(body)s
}
"""


def sphere(name, radius, center, material=None, extra=""):
    bind = f'rel material:binding = </World/{material}>' if material else ""
    schema = '(prepend apiSchemas = ["MaterialBindingAPI"])' if material else ""
    return f"""    def Sphere "{name}" {schema}
    {{
        double radius = {radius}
        double3 xformOp:translate = {tuple(center)}
        uniform token[] xformOpOrder = ["xformOp:translate"]
        {bind}
        {extra}
    }}
"""


def make_scene(tmp_path, body, depth=3, ior=1.5):
    path = tmp_path / "scene.usda"
    path.write_text(HEAD % dict(depth=depth, ior=ior, body=body))
    return load_scene(path)


def test_sphere_roots_textbook_and_stable():
    """A unit sphere 5 in front of the ray: t = 4 and 6 by both formulas."""
    w2o = np.linalg.inv(np.array([[1.0, 0, 0, 0], [0, 1, 0, 0], [0, 0, 1, -5], [0, 0, 0, 1]]))[None, :3]
    o, d = np.zeros((1, 3)), np.array([[0.0, 0, -1]])
    for textbook in (False, True):
        g = geometry.Geometry(np.float64, w2o, w2o, *[np.zeros((0, 3))] * 6, w2o[:0], w2o[:0], [],
                              textbook=textbook)
        t0, t1 = g.unit_sphere_roots(w2o, o, d)
        assert (t0[0, 0], t1[0, 0]) == pytest.approx((4.0, 6.0))
    miss = g.unit_sphere_roots(w2o, np.array([[2.0, 0, 0]]), d)[0]
    assert np.isnan(miss[0, 0])


def test_plane_containment(tmp_path):
    body = """    def Plane "Wall"
    {
        uniform token axis = "Z"
        double width = 2
        double length = 1
        double3 xformOp:translate = (0, 0, -3)
        uniform token[] xformOpOrder = ["xformOp:translate"]
    }
"""
    tr = Tracer(make_scene(tmp_path, body))
    o = np.zeros((4, 3))
    targets = np.array([[0.9, 0.4, -3], [-0.9, -0.4, -3], [1.1, 0, -3], [0, 0.6, -3]])
    t = tr.geo.plane_t(o, targets / np.linalg.norm(targets, axis=1, keepdims=True))[:, 0]
    assert np.isfinite(t[:2]).all() and np.isnan(t[2:]).all()
    assert t[0] == pytest.approx(np.linalg.norm(targets[0]))


def test_csg_spans():
    """Two unit spheres centred at z = 0 and z = -1, seen along -z from z = 5."""
    t0 = np.array([[4.0, 5.0]])
    t1 = np.array([[6.0, 7.0]])
    both = geometry.eval_tree(("intersection", [("leaf", 0), ("leaf", 1)]), t0, t1)
    assert (both.a[0, 0], both.b[0, 0], both.la[0, 0], both.lb[0, 0]) == (5, 6, 1, 0)
    one = geometry.eval_tree(("union", [("leaf", 0), ("leaf", 1)]), t0, t1)
    assert (one.a[0, 0], one.b[0, 0]) == (4, 7) and not one.valid[0, 1:].any()
    cut = geometry.eval_tree(("difference", [("leaf", 0), ("leaf", 1)]), t0, t1)
    assert (cut.a[0, 0], cut.b[0, 0], cut.lb[0, 0], bool(cut.fb[0, 0])) == (4, 5, 1, True)
    apart = geometry.eval_tree(("union", [("leaf", 0), ("leaf", 1)]), t0, np.array([[4.5, 7.0]]) * [[1.5, 1]])
    assert apart.valid[0].sum() == 1


def test_nested_glass_of_one_material_is_one_sphere(tmp_path):
    """The inner surface is no surface: crossed unbent, weight 1 (it still costs a generation)."""
    outer = sphere("Outer", 1, (0, 0, 0), "Glass")
    inner = sphere("Inner", 0.5, (0, 0, 0), "Glass")
    one = Tracer(make_scene(tmp_path, outer, depth=14)).render()
    tracer = Tracer(make_scene(tmp_path, outer + inner, depth=14))
    assert np.abs(one - tracer.render()).max() < 1e-4
    _, samples = tracer.probe(16, 12, Recorder())
    into_inner = samples[0]["children"][-1]
    assert into_inner["hit"]["prim"] == "/World/Inner"
    crossing = into_inner["children"]
    assert len(crossing) == 1 and crossing[0]["weight"] == 1.0
    assert crossing[0]["direction"] == pytest.approx(into_inner["direction"])


def test_glass_of_index_one_vanishes(tmp_path):
    scene = make_scene(tmp_path, sphere("Ball", 1, (0, 0, 0), "Glass"), ior=1.0)
    image = Tracer(scene).render()
    assert np.abs(image - scene.settings.background).max() < 1e-12


def test_dielectric_fresnel_at_the_critical_angle():
    tr = object.__new__(Tracer)
    n1, n2 = np.array([1.5]), np.array([1.0])
    sin_c = 1 / 1.5
    fs = []
    for below in (1e-2, 1e-4, 1e-8):
        sin_i = sin_c - below
        cos_i, cos_t = math.sqrt(1 - sin_i ** 2), math.sqrt(1 - (1.5 * sin_i) ** 2)
        fs.append(Tracer.fresnel(tr, "dielectric", n1, n2, np.array([cos_i]), np.array([cos_t]))[0])
    assert fs[0] < fs[1] < fs[2] and fs[2] > 0.99
    head_on = Tracer.fresnel(tr, "schlick", np.array([1.0]), np.array([1.5]), np.array([1.0]), np.array([1.0]))
    assert head_on[0] == pytest.approx(0.04)


def test_srgb_curve():
    assert srgb_encode(np.array([0.0, 1.0])) == pytest.approx([0.0, 1.0])
    assert srgb_encode(np.array([0.5]))[0] == pytest.approx(0.735357, abs=1e-6)


def test_assignment_cases_expand():
    names = [c.name for c in read_assignment(A3)]
    assert len(names) == 12 and "showcase-one" in names and "showcase-two" in names


def probe_tree(scene_file, pixel, variant="correct", **settings):
    scene = load_scene(A3 / "scenes" / scene_file, {}, dict(width=160, height=120, **settings))
    tracer = Tracer(scene, VARIANTS[variant])
    color, samples = tracer.probe(*pixel, Recorder())
    return tracer, color, samples


def rays(node):
    yield node
    for c in node["children"]:
        yield from rays(c)


def test_snapshot_passes_the_course_checker(tmp_path):
    for variant in ("correct", "minimal", "rounded"):
        tracer, color, samples = probe_tree("refraction.usda", (30, 42), variant)
        doc = snapshot([((30, 42), color, samples)], None, tracer.opts.minimal, tracer.opts.rounded)
        path = tmp_path / f"{variant}.px30_42.tree.json"
        write_json(path, doc)
    result = subprocess.run([str(WHITTED), "validate-trace", *map(str, tmp_path.glob("*.json"))],
                            capture_output=True, text=True)
    assert result.returncode == 0, result.stdout + result.stderr


def test_variants_change_what_they_should():
    _, _, good = probe_tree("refraction.usda", (30, 42))
    _, _, no_tir = probe_tree("refraction.usda", (30, 42), "no-tir")
    tir_nodes = [r for r in rays(good[0]) if r["hit"] and r["hit"]["total_internal_reflection"]]
    assert tir_nodes and all(len(r["children"]) <= 1 for r in tir_nodes)
    assert not any(r["hit"] and r["hit"]["total_internal_reflection"] for r in rays(no_tir[0]))

    depth = lambda s: max(r["depth"] for r in rays(s[0]))
    assert depth(probe_tree("depth_ladder.usda", (4, 4), "depth-deep", depth=1)[2]) == 2
    assert depth(probe_tree("depth_ladder.usda", (4, 4), "depth-short", depth=2)[2]) == 1

    _, _, lens = probe_tree("csg_lens.usda", (64, 52), "csg-operand-prim")
    assert lens[0]["hit"]["prim"] == "/World/Lens/BackSphere"

    _, _, mirror = probe_tree("depth_ladder.usda", (4, 4), "unweighted-reflection", depth=2)
    root = mirror[0]
    assert root["color"] == pytest.approx(np.add(root["hit"]["local"], root["children"][0]["color"]))

    _, _, acne = probe_tree("shadows.usda", (80, 60), "acne", depth=1)
    assert any(s["blocked_by"] and s["blocked_by"]["t"] < 1e-9 for s in acne[0]["hit"]["shadows"])

    _, _, lit = probe_tree("shadows.usda", (100, 40), depth=1)
    _, _, dark = probe_tree("shadows.usda", (100, 40), "no-shadows", depth=1)
    assert any(s["blocked_by"] for s in lit[0]["hit"]["shadows"])
    assert not any(s["blocked_by"] for s in dark[0]["hit"]["shadows"])


def test_hand_in_writes_the_files(tmp_path):
    files = hand_in(A3, tmp_path, "spp4", cases=["depth-2"])
    probes = tomllib.loads((A3 / "assignment.toml").read_text())["cases"][4]["probes"]  # depth-2's, as the assignment lists them
    assert sorted(f.name for f in files) == sorted(["depth-2.png"] + [f"depth-2.px{x}_{y}.tree.json" for x, y in probes])
    x, y = probes[0]
    doc = json.loads((tmp_path / f"depth-2.px{x}_{y}.tree.json").read_text())
    assert len(doc["probes"][0]["samples"]) == 4 and doc["scene"]["samples_per_pixel"] == 4
    mean = np.mean([s["color"] for s in doc["probes"][0]["samples"]], axis=0)
    assert doc["probes"][0]["color"] == pytest.approx(mean, abs=2e-6)


def test_options_are_frozen():
    assert VARIANTS["correct"] == Options()
    with pytest.raises(Exception):
        VARIANTS["correct"].offset = "none"


def test_probe_tree_is_what_the_image_computed():
    scene = load_scene(A3 / "scenes" / "refraction.usda", {}, dict(width=160, height=120))
    for opts in (Options(), Options(spp=4)):
        tracer = Tracer(scene, opts)
        image = tracer.render()
        for x, y in ((30, 42), (124, 40), (5, 5)):
            color, _ = tracer.probe(x, y, Recorder())
            assert color == pytest.approx(image[y, x], abs=1e-12)
