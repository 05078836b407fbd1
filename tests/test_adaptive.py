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

    scene = ball(adaptive_threshold=0.05, width=192, height=96)
    assert len(tiles(192, 96, ADAPTIVE_TILE_SPP)) > 2  # the corners on tile edges are traced by both tiles
    one = render(scene, progress=False).image
    two = render(scene, workers=2, progress=False).image
    assert one.tobytes() == two.tobytes()
    rows = [render_rows(build_render_scene(scene, "float64"), range(y, y + 1))[0] for y in (20, 21)]
    assert np.concatenate(rows).tobytes() == one[20:22].tobytes()  # one row at a time: the same bytes


def test_cuts_stop_at_the_maximum_level_and_area_weights_sum_to_one():
    calls = []

    def ramp(x, y):  # corners of a square of side 1/8 differ by 1/24 in red: over 0.018 encoded (slope >= 0.44)
        calls.append(len(x))
        return np.stack([x / 3, y / 2, (x + y) / 5], axis=1)

    pixels = adaptive_pixels(range(0, 2), range(0, 3), 0.01, ramp)
    assert len(calls) == MAX_LEVEL + 1
    points_per_side = 3 * 2**MAX_LEVEL + 1, 2 * 2**MAX_LEVEL + 1
    assert sum(calls) == points_per_side[0] * points_per_side[1]  # every lattice point traced exactly once
    x, y = np.meshgrid(np.arange(3) + 0.5, np.arange(2) + 0.5)
    assert np.allclose(pixels, np.stack([x / 3, y / 2, (x + y) / 5], axis=2))  # area weights: a ramp's mean is its centre


def test_bad_thresholds_and_spp_are_refused():
    with pytest.raises(irmod.IRError, match="adaptive threshold"):
        ball().with_settings(adaptive_threshold=-1.0)
    with pytest.raises(irmod.IRError, match="samples per pixel"):
        ball().with_settings(adaptive_threshold=0.1, samples_per_pixel=4)


def test_corners_are_judged_in_srgb_encoded_values_not_linear():
    from whitted.core.colours import srgb_encode
    from whitted.tracer.adaptive import corner_spread

    dark = np.array([[[0.0] * 3, [0.0] * 3, [0.0] * 3, [0.01] * 3]])  # linear 0.01 apart: 25 of 255 once encoded
    bright = np.array([[[0.80] * 3, [0.80] * 3, [0.80] * 3, [0.85] * 3]])  # linear 0.05 apart: 6 of 255 once encoded
    assert corner_spread(dark)[0] == pytest.approx(srgb_encode(0.01) - srgb_encode(0.0))
    assert corner_spread(dark)[0] > 0.05 > corner_spread(bright)[0]
    over = np.array([[[2.0] * 3, [5.0] * 3, [2.0] * 3, [2.0] * 3]])  # both beyond white: the image cannot show it
    assert corner_spread(over)[0] == 0.0


def test_a_dark_edge_is_cut_where_linear_rgb_would_not_see_it():
    calls = []

    def dim_edge(x, y):  # linear 0.002 against 0.02: invisible in linear RGB at 0.05, 0.1 apart encoded
        calls.append(len(x))
        return np.where((x < 1.3)[:, None], 0.002, 0.02) * np.ones((1, 3))

    adaptive_pixels(range(0, 1), range(0, 2), 0.05, dim_edge)
    assert len(calls) > 1  # cut


def test_the_points_of_a_pixel_are_the_renders_and_weigh_what_the_pixel_is():
    from whitted.tracer.adaptive import pixel_points

    def edge(x, y):
        return np.stack([(x + 0.5 * y > 2.1).astype(float), np.full_like(x, 0.3), 0.1 + 0.001 * y], axis=1)

    block = adaptive_pixels(range(0, 3), range(0, 4), 0.05, edge)
    for x, y in ((1, 1), (2, 0), (3, 2)):
        points = pixel_points(x, y, 0.05, edge)
        assert points.weight.sum() == pytest.approx(1.0) and np.all(points.weight > 0)
        assert np.allclose((points.weight[:, None] * edge(points.x, points.y)).sum(axis=0), block[y, x])
        assert np.array_equal(points.value, block[y, x])
        assert list(points.level[:4]) == [0, 0, 0, 0] and np.all(np.diff(points.level) >= 0)
        assert set(zip(points.x[:4], points.y[:4])) == {(x, y), (x + 1, y), (x, y + 1), (x + 1, y + 1)}
        assert np.all((points.x >= x) & (points.x <= x + 1) & (points.y >= y) & (points.y <= y + 1))
    cut = pixel_points(1, 1, 0.05, edge)
    assert len(cut.x) > 4 and cut.level.max() >= 1  # the edge crosses pixel (1, 1)
    assert len(pixel_points(0, 0, 0.05, edge).x) == 4  # flat: its corners only


def test_a_pixel_probe_under_adaptive_supersampling_holds_the_points_the_render_traced():
    from whitted.core import trace_format
    from whitted.tracer.probe import probe_pixels
    from whitted.tracer.snapshot import snapshot

    scene = ball(adaptive_threshold=0.05)
    image = render(scene, progress=False).image
    edge = [(x, 12) for x in range(24) if 0.01 < image[12, x, 0] < 0.5]
    assert edge
    probes = probe_pixels(scene, [edge[0], (0, 0)])
    silhouette, background = probes
    assert np.allclose(silhouette.color, image[12, edge[0][0]]) and np.allclose(background.color, image[0, 0])
    points = silhouette.sample_points
    roots = silhouette.tree.roots()
    assert len(roots) == len(points.x) > 4 and len(background.tree.roots()) == 4
    assert np.allclose((points.weight[:, None] * silhouette.tree.color[roots]).sum(axis=0), silhouette.color)
    document = trace_format.loads(trace_format.dumps(snapshot(scene, probes)))  # valid against the schema
    record = document["probes"][0]
    assert document["scene"]["adaptive_threshold"] == 0.05
    assert len(record["sample_points"]) == len(record["samples"])
    assert record["sample_points"][0] == {"position": [float(edge[0][0]), 12.0], "level": 0, "share": points.weight[0]}
    assert "sample_points" not in trace_format.loads(trace_format.dumps(snapshot(ball(), probe_pixels(ball(), [(3, 3)]))))["probes"][0]


def test_a_snapshot_with_one_sample_point_too_few_is_invalid():
    from whitted.core import trace_format
    from whitted.tracer.probe import probe_pixels
    from whitted.tracer.snapshot import snapshot

    scene = ball(adaptive_threshold=0.05)
    document = snapshot(scene, probe_pixels(scene, [(0, 0)]))
    document["probes"][0]["sample_points"].pop()
    with pytest.raises(trace_format.TraceFormatError, match="sample_points: 3 entries for 4 samples"):
        trace_format.loads(trace_format.dumps(document))


def test_points_go_through_in_bounded_runs_with_the_same_result(monkeypatch):
    import whitted.tracer.adaptive as adaptive

    def edge(x, y):
        runs.append(len(x))
        return np.stack([(x + 0.5 * y > 7.3).astype(float), np.full_like(x, 0.3), 0.1 + 0.001 * y], axis=1)

    runs = []
    whole = adaptive_pixels(range(0, 6), range(0, 10), 0.05, edge)
    monkeypatch.setattr(adaptive, "CHUNK_POINTS", 7)
    runs = []
    chunked = adaptive_pixels(range(0, 6), range(0, 10), 0.05, edge)
    assert max(runs) == 7 and chunked.tobytes() == whole.tobytes()
