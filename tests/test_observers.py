"""The wavefront's observers: the do-nothing default, a counting observer, render statistics, recording."""

import numpy as np
import pytest

from whitted.core import ir as irmod
from whitted.tracer import render
from whitted.tracer.camera import row_samples
from whitted.tracer.observers import NO_OBSERVER, TraceObserver
from whitted.tracer.rays import RAY_KINDS
from whitted.tracer.raytree import RayTreeRecorder
from whitted.tracer.scene import build_render_scene
from whitted.tracer.stats import RenderStats
from whitted.tracer.wavefront import radiance as trace

from conftest import make_ir

RED = (0.9, 0.1, 0.1)


def glass_camera_inside(**settings):
    """The camera inside a glass sphere over a red floor: every kind of ray, total internal reflection too."""
    return make_ir(
        spheres=[((0, 0, 0), 1.0, 1)],
        planes=[((0, -1, 0), (4, 0, 0), (0, 0, 4), (0, 1, 0), 0)],
        lights=[("point", (2, 4, 3), (1, 1, 1)), ("distant", (-1, 1, 0.5), (0.3, 0.3, 0.3))],
        materials=[dict(diffuse_color=RED), dict(kd=0.05, ks=0.5, specular_exponent=50, kr=0.1, kt=0.85, fresnel=1)],
        camera=irmod.look_at_camera((0.3, 0.2, 0.7), (0, 0, -1), vertical_fov_deg=100, aspect=4 / 3),
        width=24,
        height=18,
        background=(0.2, 0.3, 0.8),
        **settings,
    )


def primary_rays(scene):
    return row_samples(scene, range(scene.settings.height))


class Counting(TraceObserver):
    """Logs every call: (event, depth or None, number of rays)."""

    def __init__(self):
        self.calls = []
        self.depth = None

    def intersected(self, depth, rays, hits, seconds):
        assert len(hits.t) == rays.size and seconds >= 0
        self.depth = depth
        self.calls.append(("intersected", depth, rays.size, int(hits.hit.sum())))

    def shadow_rays(self, shadows, seconds):
        self.calls.append(("shadow_rays", self.depth, int(shadows.rows.size), shadows.light))

    def shaded(self, rays, hits, shading):
        assert len(hits.t) == rays.size == len(shading.local) and np.all(hits.hit)
        self.calls.append(("shaded", self.depth, rays.size, shading.fresnel is not None))

    def generation_done(self, depth, seconds):
        assert depth == self.depth and seconds >= 0
        self.calls.append(("generation_done", depth, None, None))


def test_the_default_observer_sees_nothing_and_changes_nothing():
    scene = build_render_scene(glass_camera_inside(max_depth=4))
    origins, directions = primary_rays(scene)
    before = (origins.copy(), directions.copy())
    plain = trace(scene, origins, directions)
    assert vars(NO_OBSERVER) == {} and type(NO_OBSERVER) is TraceObserver
    np.testing.assert_array_equal(origins, before[0])
    np.testing.assert_array_equal(directions, before[1])
    recorder = RayTreeRecorder(scene)
    for observer in (NO_OBSERVER, TraceObserver(), RenderStats(), recorder, Counting()):
        np.testing.assert_array_equal(trace(scene, origins, directions, observer), plain)
    tree = recorder.build()
    np.testing.assert_allclose(tree.color[tree.roots()], plain, rtol=0, atol=1e-12)


def test_a_counting_observer_sees_every_generation_in_order():
    max_depth = 4
    scene = build_render_scene(glass_camera_inside(max_depth=max_depth))
    origins, directions = primary_rays(scene)
    observer = Counting()
    trace(scene, origins, directions, observer)
    recorder = RayTreeRecorder(scene)
    trace(scene, origins, directions, recorder)
    tree = recorder.build()
    generations = [c for c in observer.calls if c[0] == "intersected"]
    assert [c[1] for c in generations] == list(range(1, max_depth + 1))
    lights = len(scene.lights.color)
    for _, depth, rays, hit in generations:
        assert rays == int(np.sum(tree.depth == depth))  # every ray of the generation, as the tree holds them
        calls = [c for c in observer.calls if c[1] == depth]
        names = [c[0] for c in calls]
        assert names[0] == "intersected" and names[-2:] == ["shaded", "generation_done"]
        assert set(names[1:-2]) <= {"shadow_rays"} and len(names) - 3 <= lights
        shaded = calls[-2]
        assert shaded[2] == hit  # the rays that hit
        assert shaded[3] == (depth < max_depth)  # Fresnel terms exactly where secondary rays are spawned
        shadow_rows = sum(c[2] for c in calls if c[0] == "shadow_rays")
        assert shadow_rows == int(np.isin(tree.shadow_ray, np.flatnonzero(tree.depth == depth)).sum())


def test_a_generation_without_hits_is_reported_and_ends_the_trace():
    scene = build_render_scene(make_ir(spheres=[((0, 0, -50), 1.0, 0)], width=4, height=3, max_depth=3))
    observer = Counting()
    trace(scene, *primary_rays(scene), observer)
    assert observer.calls == [("intersected", 1, 12, 0), ("generation_done", 1, None, None)]


# Ray counts of the tracer before statistics became an observer (same scene, same settings).
OLD_COUNTS = {"primary": 432, "reflected": 1296, "refracted": 975, "shadow": 2638, "total_internal_reflections": 321}


@pytest.mark.parametrize("shadow_rule", ["opaque", "transmissive"])
def test_render_statistics_equal_the_old_numbers_and_the_ray_tree(shadow_rule):
    ir = glass_camera_inside(max_depth=4, shadow_rule=shadow_rule)
    stats = render(ir, progress=False).stats
    assert {k: stats[k] for k in OLD_COUNTS} == OLD_COUNTS
    assert set(stats["seconds_by_kind"]) == {"primary", "reflected", "refracted", "shadow"}
    assert set(stats["seconds_per_generation"]) == {1, 2, 3, 4}
    assert all(v >= 0 for v in [*stats["seconds_by_kind"].values(), *stats["seconds_per_generation"].values()])
    # The same numbers counted another way: from the recorded tree of every sample.
    scene = build_render_scene(ir)
    recorder = RayTreeRecorder(scene)
    trace(scene, *primary_rays(scene), recorder)
    tree = recorder.build()
    for code, kind in enumerate(RAY_KINDS):
        assert stats[kind] == int(np.sum(tree.kind == code))
    assert stats["shadow"] == len(tree.shadow_ray)
    assert stats["total_internal_reflections"] == int(tree.total_internal[tree.depth < 4].sum())


def test_statistics_keep_only_the_kinds_traced():
    stats = render(glass_camera_inside(max_depth=1), progress=False).stats
    assert "reflected" not in stats and "refracted" not in stats and "total_internal_reflections" not in stats
    assert set(stats["seconds_by_kind"]) == {"primary", "shadow"} and set(stats["seconds_per_generation"]) == {1}
