"""Whole renders: the same bytes for any workers and any tile size, memory that does not grow with the frame, phase times."""

from __future__ import annotations

import tracemalloc

import numpy as np
import pytest

from whitted.compiler import compile_file
from whitted.tracer import render, renderer
from whitted.tracer.observers import PHASES

from conftest import SCENES


@pytest.fixture(scope="module")
def refraction():
    return compile_file(SCENES / "refraction.usda")


def test_any_number_of_workers_gives_the_same_bytes_and_counts(showcase, refraction, monkeypatch):
    monkeypatch.setattr(renderer, "TILE_SAMPLES", 512)  # 20 tiles: every process renders several
    for ir in (showcase.with_settings(width=64, height=160), refraction.with_settings(width=64, height=160)):
        results = [render(ir, workers=workers, progress=False) for workers in (1, 2, 3)]
        assert len(renderer.tiles(64, 160, 1)) == 20
        for other in results[1:]:
            assert other.image.tobytes() == results[0].image.tobytes()
            for kind in ("primary", "reflected", "refracted", "shadow"):
                assert other.stats.get(kind) == results[0].stats.get(kind)
        assert np.all(np.isfinite(results[0].image))


@pytest.mark.parametrize("precision", ["float64", "float32"])
def test_any_tile_size_gives_the_same_bytes(showcase, monkeypatch, precision):
    ir = showcase.with_settings(width=128, height=96, samples_per_pixel=4)  # 49,152 samples
    images = []
    for tile_samples in (4096, 8192, 16384, 32768, 65536):
        monkeypatch.setattr(renderer, "TILE_SAMPLES", tile_samples)
        images.append(render(ir, precision=precision, progress=False).image.tobytes())
    assert len(renderer.tiles(128, 96, 4)) == 1  # the last size is the whole frame in one tile
    assert all(image == images[0] for image in images[1:])


@pytest.mark.parametrize("workers", [1, 2])
def test_render_memory_does_not_grow_with_the_frame(showcase, monkeypatch, workers):
    """Beyond the image itself, a render's peak (this process, traced by tracemalloc) is the tiles' working set."""
    monkeypatch.setattr(renderer, "TILE_SAMPLES", 1024)
    beyond_image = []
    for width, height in ((64, 48), (512, 384)):  # 64 times the pixels
        tracemalloc.start()
        try:
            image = render(showcase.with_settings(width=width, height=height), workers=workers, progress=False).image
            peak = tracemalloc.get_traced_memory()[1]
        finally:
            tracemalloc.stop()
        beyond_image.append(peak - image.nbytes)
    small, large = beyond_image
    # The peak is the busiest tile's working set, and a bigger frame has more tiles to be the busiest, so the
    # two peaks differ by some tile-to-tile variation (up to about 1 MB here). Keeping the tiles' results, or any
    # other temporary as large as the image, would add at least the image itself: 4.7 MB.
    assert large - small < image.nbytes / 2, beyond_image


def test_seconds_by_phase_add_up_to_the_generations(showcase):
    stats = render(showcase.with_settings(width=48, height=36), progress=False).stats
    by_phase = stats["seconds_by_phase"]
    assert set(by_phase) == {"intersect", "surface", "shading", "shadow", "secondary", "spawn"}
    assert set(PHASES) - {"lighting"} <= set(by_phase)
    assert all(seconds >= 0 for seconds in by_phase.values()) and by_phase["shadow"] > 0
    assert sum(by_phase.values()) == pytest.approx(sum(stats["seconds_per_generation"].values()), rel=1e-9)
    assert by_phase["shadow"] == pytest.approx(stats["seconds_by_kind"]["shadow"], rel=1e-9)
