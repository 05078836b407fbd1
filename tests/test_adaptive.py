"""Adaptive supersampling (Whitted 1980): corners first, cuts only where the corners disagree."""

import numpy as np
import pytest

from whitted.core import ir as irmod
from whitted.tracer import render
from whitted.tracer.adaptive import MAX_LEVEL, adaptive_pixels

from conftest import make_ir

RED, WHITE = (0.9, 0.1, 0.1), (0.9, 0.9, 0.9)


def wall(**settings):
    """A red wall filling the view: every pixel sees the same flat colour (a distant light)."""
    return make_ir(
        planes=[((0, 0, -5), (200, 0, 0), (0, 200, 0), (0, 0, 1), 0)],
        lights=[("distant", (0, 0, 1), (1, 1, 1))],
        materials=[dict(diffuse_color=RED)],
        camera=irmod.look_at_camera((0, 0, 4), (0, 0, 0), vertical_fov_deg=30, aspect=1.0),
        width=12,
        height=10,
        **settings,
    )


def ball(**settings):
    """A white sphere on the black background: a silhouette crosses the image."""
    return make_ir(
        spheres=[((0, 0, 0), 1.0, 0)],
        lights=[("point", (0, 3, 4), (1, 1, 1))],
        materials=[dict(diffuse_color=WHITE)],
        camera=irmod.look_at_camera((0, 0, 4), (0, 0, 0), vertical_fov_deg=40, aspect=1.0),
        **{"width": 24, "height": 24, **settings},
    )


def test_a_flat_region_costs_one_sample_per_pixel_corner():
    result = render(wall(adaptive_threshold=0.01), progress=False)
    assert result.stats["primary"] == (12 + 1) * (10 + 1)
    assert np.allclose(result.image, result.image[0, 0])


def test_an_edge_is_subdivided_and_only_near_it():
    off = render(ball(), progress=False)
    on = render(ball(adaptive_threshold=0.05), progress=False)
    corners = 25 * 25
    assert on.stats["primary"] > corners  # the silhouette was cut
    assert on.stats["primary"] < 24 * 24 * 81 / 4  # most pixels were not
    silhouette = np.abs(off.image - on.image).max(axis=2) > 0.02
    assert silhouette.any() and not silhouette[0].any()  # corners of the background rows stay black
    edge_values = on.image[..., 0][(on.image[..., 0] > 0.01) & (on.image[..., 0] < 0.5)]
    assert edge_values.size > 0  # antialiased: partial coverage values on the silhouette


def test_off_is_todays_bytes():
    default = render(ball(), progress=False).image
    explicit_off = render(ball(adaptive_threshold=0.0), progress=False).image
    assert default.tobytes() == explicit_off.tobytes()


def test_the_image_is_the_same_for_any_number_of_workers_and_tiles():
    from whitted.tracer.renderer import ADAPTIVE_TILE_SPP, render_rows, tiles
    from whitted.tracer.scene import build_render_scene

    scene = ball(adaptive_threshold=0.05, width=96, height=48)
    assert len(tiles(96, 48, ADAPTIVE_TILE_SPP)) > 2  # the corners on tile edges are traced by both tiles
    one = render(scene, progress=False).image
    two = render(scene, workers=2, progress=False).image
    assert one.tobytes() == two.tobytes()
    rows = [render_rows(build_render_scene(scene, "float64"), range(y, y + 1))[0] for y in (20, 21)]
    assert np.concatenate(rows).tobytes() == one[20:22].tobytes()  # one row at a time: the same bytes


def test_cuts_stop_at_the_maximum_level_and_area_weights_sum_to_one():
    calls = []

    def ramp(x, y):  # corners of a square of side s differ by s: every level cuts (0.1 < 1/8)
        calls.append(len(x))
        return np.stack([x, y, x + y], axis=1)

    pixels = adaptive_pixels(range(0, 2), range(0, 3), 0.1, ramp)
    assert len(calls) == MAX_LEVEL + 1
    points_per_side = 3 * 2**MAX_LEVEL + 1, 2 * 2**MAX_LEVEL + 1
    assert sum(calls) == points_per_side[0] * points_per_side[1]  # every lattice point traced exactly once
    x, y = np.meshgrid(np.arange(3) + 0.5, np.arange(2) + 0.5)
    assert np.allclose(pixels, np.stack([x, y, x + y], axis=2))  # area weights: a ramp's mean is its centre


def test_bad_thresholds_and_spp_are_refused():
    with pytest.raises(irmod.IRError, match="adaptive threshold"):
        ball().with_settings(adaptive_threshold=-1.0)
    with pytest.raises(irmod.IRError, match="samples per pixel"):
        ball().with_settings(adaptive_threshold=0.1, samples_per_pixel=4)
