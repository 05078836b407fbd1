"""Numbers in ray-tree snapshots: what the canonical writer keeps, what the validator accepts, at any scale."""

from __future__ import annotations

import json
import re
import math
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from whitted.cli import main
from whitted.core import ir, trace_format
from whitted.tracer.probe import probe_pixels, probe_ray
from whitted.tracer.snapshot import snapshot

from conftest import make_ir


def test_canonical_rounds_only_the_fixed_scale_numbers():
    document = {
        "t": 1e-16,
        "point": [1e-7, -0.0, 123456.78901234567],
        "color": [0.123456789, -1e-9, 2.5],
        "weight": 0.8500000000000001,
        "material": {"ka": 0.1234567, "ior": 1.3333333333333333, "specular_exponent": 120.00000001},
        "shadows": [{"transmittance": 1 / 3, "length": 1e-8, "blocked_by": {"prim": "/a", "t": 3e-12}}],
        "spans": [[1e-9, 2e-9]],
    }
    assert trace_format.canonical(document) == {
        "t": 1e-16,
        "point": [1e-7, 0.0, 123456.78901234567],
        "color": [0.123457, 0.0, 2.5],
        "weight": 0.85,
        "material": {"ka": 0.123457, "ior": 1.3333333333333333, "specular_exponent": 120.00000001},
        "shadows": [{"transmittance": 0.333333, "length": 1e-8, "blocked_by": {"prim": "/a", "t": 3e-12}}],
        "spans": [[1e-9, 2e-9]],
    }
    text = trace_format.dumps({"a": [1e-16, -2.5e300, 0.1]})
    assert '"a": [1e-16, -2.5e+300, 0.1]' in text and json.loads(text)["a"] == [1e-16, -2.5e300, 0.1]
    assert "-0.0" not in trace_format.dumps({"point": [-0.0], "color": [-1e-12]})


@pytest.fixture(scope="module")
def unit_ball(tmp_path_factory):
    scene = make_ir(spheres=[((0, 0, 0), 1.0, 0)], lights=[("point", (2, 3, 4), (1, 1, 1))])
    return ir.save(scene, tmp_path_factory.mktemp("ball") / "ball.npz")


def test_a_hit_nearer_than_the_sixth_decimal_is_written_as_traced(unit_ball, tmp_path, capsys):
    # The ray starts 1e-7 above the ball: the hit's t is about 1e-7, which six decimals made 0.
    ray = ["0", "0", "1.0000001", "0", "0", "-1"]
    assert main(["trace", str(unit_ball), "--ray", *ray, "--format", "json", "-o", str(tmp_path), "--quiet"]) == 0
    path = tmp_path / "ball.ray.tree.json"
    assert main(["validate-trace", str(path)]) == 0
    written = trace_format.load(path)["probes"][0]["samples"][0]["hit"]["t"]
    traced = probe_ray(ir.load(unit_ball), (0, 0, 1.0000001), (0, 0, -1)).tree.t[0]
    assert written == traced and 0 < written < 1e-6


def test_t_zero_is_legal_data_and_a_negative_t_is_not(unit_ball):
    document = json.loads(trace_format.dumps(snapshot(ir.load(unit_ball), [probe_ray(ir.load(unit_ball), (0, 0, 3), (0, 0, -1))])))
    hit = document["probes"][0]["samples"][0]["hit"]
    hit["t"] = 0.0  # a student's tracer hitting the surface it starts on: acne, recorded as it happened
    assert trace_format.validate(document) == []
    hit["t"] = -1e-300
    assert any("hit.t" in p and "less than the minimum of 0" in p for p in trace_format.validate(document))


# ---------------------------------------------------------------------------
# The property: any scale, any ray, whitted's snapshots are valid and exact.
# ---------------------------------------------------------------------------

unit_interval = st.floats(-1.0, 1.0, allow_nan=False)
coefficient = st.floats(0.0, 0.5, allow_nan=False)


@st.composite
def unit_vectors(draw) -> np.ndarray:
    v = np.array([draw(unit_interval) for _ in range(3)])
    length = np.linalg.norm(v)
    v = v / length if length > 0.1 else np.array([0.0, 0.0, -1.0])
    return v


@st.composite
def traced_scenes(draw):
    """A random scene at a random scale (1e-6 to 1e6), with a pixel and two rays to probe."""
    scale = 10.0 ** draw(st.floats(-6.0, 6.0))
    materials = [
        dict(kr=draw(coefficient), kt=draw(coefficient), ks=draw(coefficient), ior=draw(st.floats(1.05, 2.5)), fresnel=draw(st.integers(0, 1)))
        for _ in range(draw(st.integers(1, 3)))
    ]
    spheres = [
        ([draw(unit_interval) * scale for _ in range(3)], draw(st.floats(0.05, 0.6)) * scale, draw(st.integers(0, len(materials) - 1)))
        for _ in range(draw(st.integers(1, 3)))
    ]
    floor = -draw(st.floats(0.7, 1.5)) * scale
    planes = [((0.0, floor, 0.0), (1.5 * scale, 0, 0), (0, 0, 1.5 * scale), (0, 1, 0), 0)] if draw(st.booleans()) else []
    lights = [("point", [draw(unit_interval) * 3 * scale for _ in range(3)], (1.0, 0.9, 0.8)) for _ in range(draw(st.integers(1, 2)))]
    if draw(st.booleans()):
        lights.append(("distant", draw(unit_vectors()), (0.3, 0.3, 0.3)))
    scene = make_ir(
        spheres=spheres,
        planes=planes,
        lights=lights,
        materials=materials,
        camera=ir.look_at_camera((0.0, 0.0, 4.0 * scale), (0.0, 0.0, 0.0), aspect=8 / 6),
        width=8,
        height=6,
        max_depth=draw(st.integers(1, 5)),
        shadow_rule=draw(st.sampled_from(["opaque", "transmissive"])),
    )
    # A ray from outside every sphere towards one's centre: it hits something.
    centre, radius, _ = spheres[draw(st.integers(0, len(spheres) - 1))]
    origin = draw(unit_vectors()) * 3 * scale
    aimed = (origin, np.asarray(centre) - origin)
    # A ray that starts on a sphere's surface: the self-hits of the issue (t near 0) or the far side.
    centre, radius, _ = spheres[0]
    on_surface = (np.asarray(centre) + radius * draw(unit_vectors()), draw(unit_vectors()))
    pixel = (draw(st.integers(0, 7)), draw(st.integers(0, 5)))
    return scene, pixel, aimed, on_surface


def assert_reads_back(recorded, reread, where: str = "$", fixed_scale: bool = False) -> int:
    """``reread`` holds ``recorded``'s values (1e-12 relative; fixed-scale numbers to 6 decimals); the count of floats."""
    if isinstance(recorded, dict):
        assert isinstance(reread, dict) and set(recorded) == set(reread), where
        return sum(assert_reads_back(v, reread[k], f"{where}.{k}", fixed_scale or k in trace_format.FIXED_SCALE_KEYS) for k, v in recorded.items())
    if isinstance(recorded, (list, tuple)):
        assert isinstance(reread, list) and len(reread) == len(recorded), where
        return sum(assert_reads_back(v, w, f"{where}[{i}]", fixed_scale) for i, (v, w) in enumerate(zip(recorded, reread)))
    if isinstance(recorded, float):
        if fixed_scale:
            assert abs(reread - recorded) <= 0.5e-6 + 1e-12 * abs(recorded), (where, recorded, reread)
        else:
            assert math.isclose(reread, recorded, rel_tol=1e-12, abs_tol=0.0), (where, recorded, reread)
        return 1
    assert reread == recorded, where
    return 0


def _cli_args(ray) -> list[str]:
    # Exact, and without an exponent: argparse takes "-1e-07" for an option, "-0.0000001" for a number.
    return ["--ray", *(np.format_float_positional(float(x), unique=True, trim="0") for x in (*ray[0], *ray[1]))]


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(traced_scenes())
def test_every_snapshot_whitted_writes_is_valid_and_reads_back_at_any_scale(case):
    scene, pixel, aimed, on_surface = case
    probes = probe_pixels(scene, [pixel]) + [probe_ray(scene, *aimed), probe_ray(scene, *on_surface)]
    assert probes[1].tree.primitive[0] >= 0  # the aimed ray hit: its t, point and normal are compared below
    recorded = snapshot(scene, probes)
    assert_reads_back(recorded, trace_format.loads(trace_format.dumps(recorded)))  # loads validates

    # The same through the command line: `whitted trace` writes, `whitted validate-trace` accepts.
    with tempfile.TemporaryDirectory() as folder:
        folder = Path(folder)
        path = ir.save(scene, folder / "scene.npz")
        for ray, probe in ((aimed, probes[1]), (on_surface, probes[2])):
            args = ["trace", str(path), "--pixel", *map(str, pixel), *_cli_args(ray), "--format", "json", "-o", str(folder), "--quiet"]
            assert main(args) == 0
            assert main(["validate-trace", str(folder / "scene.ray.tree.json"), str(folder / f"scene.px{pixel[0]}_{pixel[1]}.tree.json")]) == 0
            written = trace_format.load(folder / "scene.ray.tree.json")
            assert_reads_back(snapshot(scene, [probe])["probes"], written["probes"])


def _one_hit_snapshot(**shadow) -> dict:
    """A valid one-ray snapshot whose hit has one shadow ray, with ``shadow``'s fields overriding it."""
    return {"format": "whitted-ray-tree", "version": 1, "probes": [{"label": "a", "color": [0, 0, 0], "samples": [{
        "kind": "primary", "depth": 1, "origin": [0, 0, 0], "direction": [0, 0, -1], "weight": 1, "color": [0, 0, 0],
        "hit": {"t": 1, "prim": "/a", "point": [0, 0, -1], "normal": [0, 0, 1], "entering": True, "local": [0, 0, 0],
                "shadows": [dict({"light": "/L", "direction": [0, 1, 0], "length": 2.0, "transmittance": 1,
                                  "blocked_by": None}, **shadow)]},
        "children": []}]}]}


@pytest.mark.parametrize("written, expected", [
    ("NaN", r"\$\.probes\[0\]\.samples\[0\]\.hit\.shadows\[0\]\.length: NaN is not a number in JSON; JSON has no NaN"),
    ("-Infinity", r"\.length: -Infinity is not a number in JSON; JSON has no NaN or infinity"),
    ("nan", r'not JSON: nan at line \d+ column \d+ \(the value of "length"\); JSON has no NaN'),
    ("inf", r'not JSON: inf at line \d+ column \d+ \(the value of "length"\)'),
    ('"inf"', r"\.length: must be null or a number, got the string 'inf' \(JSON has no NaN or infinity"),
])
def test_nan_and_infinity_are_named_with_their_field(written, expected):
    text = json.dumps(_one_hit_snapshot(length="@"), indent=1).replace('"@"', written)
    with pytest.raises(trace_format.TraceFormatError) as caught:
        trace_format.loads(text)
    assert len(caught.value.problems) == 1
    assert re.search(expected, caught.value.problems[0]), caught.value.problems[0]


def test_a_nan_inside_a_vector_is_named_by_its_path():
    text = json.dumps(_one_hit_snapshot(direction=[0, "@", 0])).replace('"@"', "NaN")
    with pytest.raises(trace_format.TraceFormatError, match=r"hit\.shadows\[0\]\.direction\[1\]: NaN is not a number"):
        trace_format.loads(text)


@pytest.mark.parametrize("field, value", [("normal", [0, 2, 0]), ("shadow", [0, 0.5, 0])])
def test_normals_and_shadow_directions_must_be_unit_vectors(field, value):
    document = _one_hit_snapshot()
    if field == "normal":
        document["probes"][0]["samples"][0]["hit"]["normal"] = value
    else:
        document["probes"][0]["samples"][0]["hit"]["shadows"][0]["direction"] = value
    problems = trace_format.validate(document)
    where = "hit.normal" if field == "normal" else r"hit.shadows\[0\].direction"
    assert len(problems) == 1 and re.search(where + r": must be a unit vector \(length", problems[0]), problems
    assert trace_format.validate(_one_hit_snapshot()) == []


def test_the_schema_knows_every_fresnel_mode_of_the_ir():
    modes = trace_format.schema()["$defs"]["material"]["properties"]["fresnel"]["enum"]
    assert tuple(modes) == ir.FRESNEL_MODES


def test_a_dielectric_glass_sphere_traces_to_a_valid_snapshot():
    import whitted

    builder = whitted.SceneBuilder("dielectric")
    builder.material("glass", diffuse_color=(1, 1, 1), ka=0, kd=0.05, ks=0.6, specular_exponent=120,
                     kr=0.1, kt=0.9, ior=1.5, fresnel="dielectric")
    builder.sphere((0, 0, 0), 1, material="glass", name="/Ball")
    builder.point_light((2, 3, 4), color=(1, 1, 1), name="/Lamp")
    builder.camera((0, 0, 5), (0, 0, 0))
    builder.settings(width=32, height=24, depth=3)
    tree = whitted.trace(builder.build(), pixel=(16, 12))
    document = trace_format.loads(tree.to_json())
    assert document["probes"][0]["samples"][0]["hit"]["material"]["fresnel"] == "dielectric"


def test_the_fast_validator_and_jsonschema_agree_on_valid_and_broken_snapshots():
    """jsonschema-rs decides validity, jsonschema words the problems: they must never disagree."""
    import jsonschema

    slow = jsonschema.Draft202012Validator(trace_format.schema())
    fast = trace_format._fast_validator()
    good = _one_hit_snapshot()
    broken = []
    for path, value in [
        (("format",), "other"), (("version",), 2), (("probes",), {}), (("probes", 0, "label"), 3),
        (("probes", 0, "color"), [1, 2]), (("probes", 0, "color"), [-1, 0, 0]), (("probes", 0, "samples", 0, "kind"), "bounced"),
        (("probes", 0, "samples", 0, "depth"), 0), (("probes", 0, "samples", 0, "weight"), -1),
        (("probes", 0, "samples", 0, "hit", "t"), -1), (("probes", 0, "samples", 0, "hit", "prim"), None),
        (("probes", 0, "samples", 0, "hit", "entering"), "yes"), (("probes", 0, "samples", 0, "hit", "extra"), 1),
        (("probes", 0, "samples", 0, "hit", "shadows", 0, "transmittance"), 2),
        (("probes", 0, "samples", 0, "hit", "shadows", 0, "length"), "inf"),
        (("probes", 0, "samples", 0, "hit", "shadows", 0, "blocked_by"), {"prim": "/a"}),
        (("probes", 0, "samples", 0, "hit", "material"), {"name": "m", "fresnel": "fast"}),
        (("probes", 0, "samples", 0, "children"), [{}]),
    ]:
        document = json.loads(json.dumps(good))
        node = document
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value
        broken.append(document)
    for document in [good] + broken:
        assert fast.is_valid(document) == slow.is_valid(document), json.dumps(document)[:300]
    assert not any(fast.is_valid(d) for d in broken) and fast.is_valid(good)
