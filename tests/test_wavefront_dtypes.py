"""Every float array the wavefront makes stays in the render's precision: no silent float64 promotion in float32."""

from __future__ import annotations

import numpy as np
import pytest

from whitted.compiler import compile_file
from whitted.tracer import render
from whitted.tracer.camera import row_samples
from whitted.tracer.observers import TraceObserver
from whitted.tracer.scene import build_render_scene
from whitted.tracer.wavefront import radiance as trace

from conftest import SCENES

SHIPPED = sorted(SCENES.glob("*.usda"))


class DtypeCheck(TraceObserver):
    """Records every float array it is shown whose dtype is not ``dtype``, as ``(where, field, dtype)``."""

    def __init__(self, dtype):
        self.dtype = np.dtype(dtype)
        self.seen: set[str] = set()
        self.wrong: set[tuple[str, str, str]] = set()

    def check(self, where: str, fields: dict) -> None:
        for name, array in fields.items():
            if array is None:
                continue
            self.seen.add(f"{where}.{name}")
            if array.dtype != self.dtype:
                self.wrong.add((where, name, str(array.dtype)))

    def intersected(self, depth, rays, hits, seconds):
        self.check("rays", {f: getattr(rays, f) for f in ("origin", "direction", "weight", "cone", "attenuation")})
        self.check("hits", {"t": hits.t})

    def shadow_rays(self, shadows, seconds):
        self.check("shadow", {f: getattr(shadows, f) for f in ("origin", "direction", "length", "transmittance")})

    def shaded(self, rays, hits, shading):
        self.check("shading", {f: getattr(shading, f) for f in ("point", "normal", "local", "fresnel")})


@pytest.mark.parametrize("precision", ["float32", "float64"])
@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_every_array_of_the_wavefront_keeps_the_precision(path, precision):
    scene = build_render_scene(compile_file(path).with_settings(width=32, height=24), precision)
    origins, directions = row_samples(scene, range(24))
    check = DtypeCheck(precision)
    radiance = trace(scene, origins, directions, check)
    check.check("trace", {"origins": origins, "directions": directions, "radiance": radiance})
    assert not check.wrong, sorted(check.wrong)
    assert {"rays.weight", "hits.t", "shading.local", "trace.radiance"} <= check.seen  # the checks really ran
    assert np.all(np.isfinite(radiance))


@pytest.mark.parametrize("path", SHIPPED, ids=[p.stem for p in SHIPPED])
def test_a_float32_render_is_float32_and_finite(path):
    result = render(compile_file(path).with_settings(width=32, height=24), precision="float32", progress=False)
    assert result.image.dtype == np.float32
    assert np.all(np.isfinite(result.image))
    assert not any("not finite" in warning for warning in result.warnings), result.warnings
