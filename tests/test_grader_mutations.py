"""Garbage in any judged field of a tree never keeps full credit; a field the grader does not judge changes nothing.

Each golden tree below (Assignment 3's scenes at its size, probes that reach
glass, mirrors, total internal reflection, a CSG lens, a texture and blocked
shadows) is handed in as a student's with one field changed to another valid
but wrong value, every field of every ray, hit and shadow ray in turn. The
fields and whether each is judged are those of ``docs/grading.md`` ("The
tolerance model").
"""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

import whitted
from whitted.core import trace_format
from whitted.grader.trees import grade_trees
from whitted.tracer import probe, snapshot

from conftest import ROOT

A3 = ROOT / "scenes" / "assignments" / "a3" / "scenes"
CASES = {
    # scene, depth, probes: glass, a mirror, total internal reflection, a lens, a texture, shadows
    "showcase": ("whitted_1980.usda", 5, [(100, 40), (64, 52)]),
    "refraction": ("refraction.usda", None, [(30, 42)]),
    "csg-lens": ("csg_lens.usda", None, [(64, 52)]),
    "textured": ("textured_room.usda", 3, [(52, 64)]),
    "one-level": ("shadows.usda", 1, [(100, 40)]),
}

INFORMATIONAL = {"material", "label", "generator", "scene", "sample_points"}
"""Keys the grader does not judge (it reads the golden's): a student may write anything valid there."""


@pytest.fixture(scope="module", params=sorted(CASES))
def case(request):
    scene, depth, pixels = CASES[request.param]
    ir = whitted.load(A3 / scene).with_settings(width=160, height=120, **({} if depth is None else {"max_depth": depth}))
    golden = trace_format.loads(trace_format.dumps(snapshot.snapshot(ir, probe.probe_pixels(ir, pixels, "float64"))))
    return request.param, ir, golden


def _rotated(v, degrees=20.0):
    """A unit vector ``degrees`` away from unit ``v``."""
    v = np.asarray(v, dtype=float)
    helper = np.array([1.0, 0, 0]) if abs(v[0]) < 0.9 else np.array([0, 1.0, 0])
    axis = np.cross(v, helper)
    axis /= np.linalg.norm(axis)
    a = math.radians(degrees)
    return (v * math.cos(a) + np.cross(axis, v) * math.sin(a)).tolist()


def _other_colour(c):
    return [c[2] + 0.4, c[0] * 0.2 + 0.1, c[1] + 0.3]


def _mutations(node: dict, where: str, size: float, max_depth: int, ray_depth: int | None, refraction: bool = True):
    """``(label, judged, apply)`` for every field of ``node`` (a probe, ray, hit, shadow or csg record)."""
    for key, value in node.items():
        label = f"{where}.{key}"
        if key == "label":
            yield label, False, lambda n=node: n.__setitem__("label", "mine")
        elif key in INFORMATIONAL:
            yield label, False, lambda n=node, k=key: n.pop(k)
        elif key in ("direction", "normal"):
            yield label, True, lambda n=node, k=key, v=value: n.__setitem__(k, _rotated(v))
        elif key in ("origin", "point"):
            yield label, True, lambda n=node, k=key, v=value: n.__setitem__(k, [v[0] + 0.05 * size, v[1], v[2]])
        elif key in ("color", "local"):
            yield label, True, lambda n=node, k=key, v=value: n.__setitem__(k, _other_colour(v))
        elif key == "t" and where.endswith("hit"):
            yield label, True, lambda n=node, v=value: n.__setitem__("t", v * 1.3 + 0.02 * size)
        elif key == "weight":
            yield label, True, lambda n=node, v=value: n.__setitem__("weight", 0.6 if v > 0.8 else min(1.0, v + 0.3))
        elif key == "prim" and where.endswith("hit"):
            yield label, True, lambda n=node: n.__setitem__("prim", "/Garbage")
        elif key == "entering":
            yield label, True, lambda n=node, v=value: n.__setitem__("entering", not v)
        elif key in ("fresnel", "total_internal_reflection"):
            judged = refraction and ray_depth is not None and ray_depth < max_depth
            new = (not value) if key == "total_internal_reflection" else (0.5 if value < 0.3 else 0.0)
            yield label, judged, lambda n=node, k=key, x=new: n.__setitem__(k, x)
        elif key == "light":
            yield label, True, lambda n=node: n.__setitem__("light", "/Garbage/Light")
        elif key == "length":
            yield label, True, lambda n=node, v=value: n.__setitem__("length", 3.0 * size if v is None else v * 1.5 + 0.1 * size)
        elif key == "transmittance":
            yield label, True, lambda n=node, v=value: n.__setitem__("transmittance", 0.25 if 0.3 < v < 0.7 else 1.0 - v)
        elif key == "blocked_by":
            if value is None:
                yield label, True, lambda n=node: n.__setitem__("blocked_by", {"prim": "/Garbage", "t": 1.0})
            else:
                yield label, True, lambda n=node: n.__setitem__("blocked_by", None)
                yield f"{label}.prim", True, lambda b=value: b.__setitem__("prim", "/Garbage")
                yield f"{label}.t", True, lambda b=value: b.__setitem__("t", b["t"] * 1.5 + 0.05 * size)
        elif key in ("solid", "operand"):
            yield label, True, lambda n=node, k=key: n.__setitem__(k, "/Garbage")
        elif key == "spans":
            # [[0, 1]] (garbage a student handed in), unless the golden spans happen to lie near it: then moved spans.
            near = all(abs(t0) < 0.05 * size and abs(t1 - 1) < 0.05 * size for t0, t1 in value)
            garbage = [[t0 + 0.05 * size, t1 + 0.05 * size] for t0, t1 in value] if near else [[0.0, 1.0]]
            yield label, True, lambda n=node, g=garbage: n.__setitem__("spans", g)
        elif key == "operands":
            for i, operand in enumerate(value):
                yield f"{label}[{i}].prim", True, lambda o=operand: o.__setitem__("prim", "/Garbage")
                if operand["span"] is None:
                    yield f"{label}[{i}].span", True, lambda o=operand: o.__setitem__("span", [1.0, 2.0])
                else:
                    yield f"{label}[{i}].span", True, lambda o=operand: o.__setitem__("span", [x + 0.05 * size for x in o["span"]])
        elif key == "hit" and value is not None:
            yield f"{label}=null", True, lambda n=node: (n.__setitem__("hit", None), n.__setitem__("children", []))
        elif key == "children":
            for i in range(len(value)):
                yield f"{label}[{i}] removed", True, lambda n=node, i=i: n["children"].pop(i)


def _walk(document: dict, size: float, max_depth: int, refraction: bool):
    """Every mutation of ``document``: ``(label, judged, path to the node, apply)``, by walking a copy's structure."""
    found = []

    def ray(node, where, depth):
        for m in _mutations(node, where, size, max_depth, depth, refraction):
            found.append(m)
        if node["hit"] is not None:
            hit = node["hit"]
            for m in _mutations(hit, f"{where}.hit", size, max_depth, depth, refraction):
                found.append(m)
            for i, shadow in enumerate(hit["shadows"]):
                for m in _mutations(shadow, f"{where}.hit.shadows[{i}]", size, max_depth, depth, refraction):
                    found.append(m)
            if "csg" in hit:
                for m in _mutations(hit["csg"], f"{where}.hit.csg", size, max_depth, depth, refraction):
                    found.append(m)
        kinds = [c["kind"] for c in node["children"]]
        for i, child in enumerate(node["children"]):
            other = {"reflected": "refracted", "refracted": "reflected"}[child["kind"]]
            if other not in kinds:
                found.append((f"{where}.children[{i}].kind", True, lambda c=child, k=other: c.__setitem__("kind", k)))
            ray(child, f"{where}.children[{i}]", depth + 1)

    for p, probe_record in enumerate(document["probes"]):
        for m in _mutations(probe_record, f"probes[{p}]", size, max_depth, None):
            if m[0].endswith((".color", ".label")):
                found.append(m)
        for s, sample in enumerate(probe_record["samples"]):
            ray(sample, f"probes[{p}].samples[{s}]", 1)
    return found


def test_garbage_in_any_judged_field_costs_credit_and_unjudged_fields_cost_nothing(case):
    name, ir, golden = case
    from whitted.grader.tree_geometry import scene_size

    size, features = scene_size(golden), ir.features
    baseline = grade_trees(golden, copy.deepcopy(golden), features=features)
    assert baseline.diagnoses == [] and all(v == 1 for v in baseline.credit.values()), baseline.credit
    count = len(_walk(copy.deepcopy(golden), size, ir.settings.max_depth, "refraction" in features))
    assert count > 40, count  # the trees are rich enough to mean something
    kept, costly = [], []
    for index in range(count):
        student = copy.deepcopy(golden)
        label, judged, apply = _walk(student, size, ir.settings.max_depth, "refraction" in features)[index]
        apply()
        student = trace_format.loads(trace_format.dumps(student))  # still a valid snapshot
        grade = grade_trees(golden, student, features=features)
        full = all(v == 1 for v in grade.credit.values()) and set(grade.credit) == set(baseline.credit)
        if judged and full:
            kept.append(label)
        if not judged and (not full or grade.diagnoses):
            costly.append((label, grade.credit, [d.code for d in grade.diagnoses]))
    assert kept == [], f"{name}: garbage kept full credit in {kept}"
    assert costly == [], f"{name}: a field that is not judged cost credit: {costly}"
