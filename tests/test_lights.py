"""The light kinds (tracer.lights): the registry, directions and distances, and their snapshot descriptions."""

import dataclasses

import numpy as np
import pytest

from whitted.core import ir
from whitted.tracer.lights import LIGHTS
from whitted.tracer.scene import build_render_scene
from whitted.tracer.shading import local_illumination
from whitted.tracer.snapshot import scene_header

from conftest import make_ir

IR_LIGHT_KINDS = {name: value for name, value in vars(ir).items() if name.startswith("LIGHT_") and isinstance(value, int)}


def test_the_registry_serves_every_ir_light_kind():
    assert IR_LIGHT_KINDS  # the IR declares its kinds as LIGHT_* codes
    assert set(LIGHTS) == set(IR_LIGHT_KINDS.values())
    assert all(LIGHTS[code].name == name.removeprefix("LIGHT_").lower() for name, code in IR_LIGHT_KINDS.items())


def two_lights():
    return build_render_scene(make_ir(lights=[("point", (0, 4, 0), (1, 1, 1)), ("distant", (0, 0, 2), (1, 1, 1))]), camera_relative=False)


def test_a_point_light_is_at_its_distance_along_the_unit_direction():
    scene = two_lights()
    points = np.array([[0.0, 0.0, 0.0], [3.0, 4.0, 0.0], [0.0, 4.0, 0.0]])
    direction, distance = LIGHTS[ir.LIGHT_POINT].towards(scene.lights, 0, points)
    np.testing.assert_allclose(distance, [4, 3, 0])
    np.testing.assert_allclose(direction, [[0, 1, 0], [-1, 0, 0], [0, 0, 0]])  # at the light: no direction
    starts = points + [0, 0.5, 0]
    np.testing.assert_allclose(LIGHTS[ir.LIGHT_POINT].shadow_length(scene.lights, 0, starts, distance), [3.5, np.hypot(3, 0.5), 0.5])


def test_a_distant_light_is_infinitely_far_in_one_direction():
    scene = two_lights()
    points = np.array([[0.0, 0.0, 0.0], [7.0, -2.0, 1.0]])
    direction, distance = LIGHTS[ir.LIGHT_DISTANT].towards(scene.lights, 1, points)
    np.testing.assert_allclose(direction, [[0, 0, 1], [0, 0, 1]])
    assert np.all(np.isinf(distance))
    assert np.all(np.isinf(LIGHTS[ir.LIGHT_DISTANT].shadow_length(scene.lights, 1, points, distance)))


def test_float32_scenes_get_float32_light_columns():
    scene = build_render_scene(make_ir(lights=[("point", (0, 4, 0), (1, 1, 1))]), "float32", camera_relative=False)
    assert scene.lights.position.dtype == np.float32 and scene.lights.color.dtype == np.float32
    assert scene.lights.kind.dtype == np.int8


def test_snapshot_headers_place_lights_by_position_or_direction():
    lights = scene_header(make_ir(lights=[("point", (0, 4, 0), (1, 0.5, 1)), ("distant", (0, 0, 2), (1, 1, 1))]))["lights"]
    assert lights[0] == {"prim": "/light0", "kind": "point", "color": [1.0, 0.5, 1.0], "position": [0.0, 4.0, 0.0]}
    assert lights[1] == {"prim": "/light1", "kind": "distant", "color": [1.0, 1.0, 1.0], "direction": [0.0, 0.0, 1.0]}


def test_a_light_kind_no_module_traces_is_a_clear_error():
    scene = make_ir(lights=[("point", (0, 4, 0), (1, 1, 1))])
    bad = dataclasses.replace(scene, lights=dataclasses.replace(scene.lights, kind=np.array([7], dtype=np.int8)))
    with pytest.raises(ir.IRError, match="lights.kind: 7 is not a light kind whitted traces"):
        build_render_scene(bad, camera_relative=False)


def test_shading_lights_a_point_by_the_kind_of_each_light():
    """A point light above and a distant light from +z: N.L of each, through local_illumination."""
    ir_scene = make_ir(
        lights=[("point", (0, 4, 0), (1, 0, 0)), ("distant", (0, 1, 1), (0, 1, 0))],
        materials=[dict(ka=0, kd=1, diffuse_color=(1, 1, 1))],
        spheres=[((0, -100, 0), 1.0, 0)],  # uses the material (unused ones are dropped) and blocks neither light
    )
    scene = build_render_scene(ir_scene, camera_relative=False)
    point, normal = np.zeros((1, 3)), np.array([[0.0, 1.0, 0.0]])
    color = local_illumination(scene, point, normal, normal, np.zeros(1, np.int64))[0]
    np.testing.assert_allclose(color, [1, np.sqrt(0.5), 0], atol=1e-12)


def test_a_light_kind_decides_the_intensity_arriving_at_each_point(monkeypatch):
    """The per-point hook a spot light or a falloff needs: shading scales by what the kind returns."""
    from whitted.tracer import shading
    from whitted.tracer.lights import LIGHTS
    from whitted.tracer.lights.point import PointLight

    class HalfPoint(PointLight):
        def intensity(self, lights, light, points, direction):
            return 0.5 * np.broadcast_to(lights.color[light], points.shape)

    ir_scene = make_ir(
        lights=[("point", (0, 4, 0), (1, 1, 1))], materials=[dict(ka=0, kd=1, diffuse_color=(1, 1, 1))],
        spheres=[((0, -100, 0), 1.0, 0)],
    )
    scene = build_render_scene(ir_scene, camera_relative=False)
    point, normal = np.zeros((1, 3)), np.array([[0.0, 1.0, 0.0]])
    full = shading.local_illumination(scene, point, normal, normal, np.zeros(1, np.int64))[0]
    monkeypatch.setitem(LIGHTS, ir.LIGHT_POINT, HalfPoint())
    half = shading.local_illumination(scene, point, normal, normal, np.zeros(1, np.int64))[0]
    np.testing.assert_allclose(half, 0.5 * full, atol=1e-12)
    assert full[0] == pytest.approx(1.0)
