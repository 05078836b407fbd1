"""Whole-tracer behaviour on small IR scenes built without USD."""

import subprocess
import sys

import numpy as np
import pytest

from whitted.tracer import render
from whitted.tracer.camera import sample_offsets, strata
from whitted.tracer.scene import build_render_scene
from whitted.tracer.wavefront import radiance as trace
from whitted.core import ir as irmod

from conftest import ROOT, make_ir

RED, WHITE = (0.9, 0.1, 0.1), (0.9, 0.9, 0.9)


def mirror_room(**settings):
    """A mirror sphere in front of a red wall; the camera sees the sphere only in the middle."""
    return make_ir(
        spheres=[((0, 0, 0), 1.0, 1)],
        planes=[((0, 0, 6), (20, 0, 0), (0, 20, 0), (0, 0, -1), 0)],  # wall behind the camera
        lights=[("point", (0, 3, 4), (1, 1, 1))],
        materials=[dict(diffuse_color=RED), dict(diffuse_color=WHITE, kd=0.1, ka=0.0, kr=0.9)],
        camera=irmod.look_at_camera((0, 0, 4), (0, 0, 0), vertical_fov_deg=30, aspect=1.0),
        width=32,
        height=32,
        **settings,
    )


def centre(image):
    return image[16, 16]


def test_depth_one_is_local_illumination_only():
    image = render(mirror_room(max_depth=1), progress=False).image
    c = centre(image)
    assert c[0] == pytest.approx(c[1]) == pytest.approx(c[2])  # grey: the sphere's own colour, no red


def test_depth_two_shows_one_reflection():
    one = centre(render(mirror_room(max_depth=1), progress=False).image)
    two = centre(render(mirror_room(max_depth=2), progress=False).image)
    assert two[0] > one[0] + 0.1 and two[0] > 3 * two[1]  # the red wall appears in the mirror


def test_absent_features_spawn_no_rays():
    scene = make_ir(spheres=[((0, 0, 0), 1.0, 0)], width=16, height=12, max_depth=5)
    stats = render(scene, progress=False).stats
    assert stats["primary"] == 16 * 12
    assert stats.get("reflected", 0) == stats.get("refracted", 0) == stats.get("shadow", 0) == 0
    assert set(stats["seconds_per_generation"]) == {1}


def test_refraction_rays_only_with_transmissive_materials():
    stats = render(mirror_room(max_depth=4), progress=False).stats
    assert stats["reflected"] > 0 and stats.get("refracted", 0) == 0
    assert "refraction" not in mirror_room().features


def glass_scene(**settings):
    return make_ir(
        spheres=[((0, 0, 0), 1.0, 1)],
        planes=[((0, -1, 0), (4, 0, 0), (0, 0, 4), (0, 1, 0), 0)],
        lights=[("point", (2, 4, 3), (1, 1, 1)), ("distant", (-1, 1, 0.5), (0.3, 0.3, 0.3))],
        materials=[dict(diffuse_color=RED), dict(kd=0.05, ks=0.5, specular_exponent=50, kr=0.1, kt=0.85, fresnel=1)],
        width=48,
        height=36,
        background=(0.2, 0.3, 0.8),
        **settings,
    )


def test_same_seed_same_bytes_and_any_workers(tmp_path):
    from whitted.core.image_io import write_image

    # 160 x 120 at 4 spp is several tiles, so two workers really split the image.
    scene = glass_scene(samples_per_pixel=4, seed=7).with_settings(width=160, height=120)
    from whitted.tracer.renderer import tile_rows

    assert len(tile_rows(160, 120, 4)) >= 4
    paths = []
    for i, workers in enumerate((1, 1, 2)):
        result = render(scene, progress=False, workers=workers)
        paths.append(write_image(tmp_path / f"{i}.png", result.image))
    data = [p.read_bytes() for p in paths]
    assert data[0] == data[1] == data[2]
    other = render(glass_scene(samples_per_pixel=4, seed=8), progress=False).image
    assert not np.array_equal(other, render(scene, progress=False).image)


def test_stratified_jitter_covers_every_stratum():
    assert strata(16) == (4, 4) and strata(8) == (2, 4) and strata(7) == (1, 7)
    offsets = sample_offsets(seed=3, row=5, width=10, spp=8)
    assert offsets.shape == (10, 8, 2) and np.all((offsets >= 0) & (offsets < 1))
    columns = np.floor(offsets[..., 0] * 2).astype(int)
    rows = np.floor(offsets[..., 1] * 4).astype(int)
    for pixel in range(10):
        assert len(set(zip(columns[pixel], rows[pixel]))) == 8
    np.testing.assert_array_equal(offsets, sample_offsets(seed=3, row=5, width=10, spp=8))


def test_float32_path_stays_float32_and_close_to_float64():
    scene = glass_scene(max_depth=5)
    render32 = build_render_scene(scene, "float32")
    for name in ("window_origin", "ambient", "background"):
        assert getattr(render32, name).dtype == np.float32
    assert render32.materials.kt.dtype == np.float32 and render32.primitives["spheres"].center.dtype == np.float32
    origins = np.array([[0, 0, 5]], np.float32)
    directions = np.array([[0, 0, -1]], np.float32)
    assert trace(render32, origins, directions).dtype == np.float32
    image32 = render(scene, precision="float32", progress=False).image
    image64 = render(scene, precision="float64", progress=False).image
    assert image32.dtype == np.float32 and image64.dtype == np.float64
    diff = np.abs(image32 - image64).max(axis=2)
    assert np.mean(diff < 1e-3) > 0.99  # silhouettes may flip a pixel or two
    assert diff.mean() < 1e-3


@pytest.mark.parametrize("scale, shift", [(1e-4, 0.0), (1e5, 0.0), (1.0, 1e5), (1e3, 1e6)])
def test_image_does_not_depend_on_scene_scale(scale, shift):
    """Scaling and moving the whole scene (camera included) must not create acne or leaks."""

    def scaled(s, t):
        base = glass_scene(max_depth=4)
        move = lambda p: np.asarray(p) * s + t  # noqa: E731
        sp = base.spheres
        pl = base.planes
        li = base.lights
        cam = base.camera
        import dataclasses

        return dataclasses.replace(
            base,
            spheres=dataclasses.replace(sp, center=move(sp.center), radius=sp.radius * s),
            planes=dataclasses.replace(pl, center=move(pl.center), half_u=pl.half_u * s, half_v=pl.half_v * s),
            lights=dataclasses.replace(li, position=np.where(li.kind[:, None] == 0, move(li.position), 0)),
            camera=dataclasses.replace(
                cam, eye=move(cam.eye), window_origin=move(cam.window_origin), window_u=cam.window_u * s, window_v=cam.window_v * s
            ),
        )

    reference = render(scaled(1.0, 0.0), progress=False).image
    image = render(scaled(scale, shift), progress=False).image
    assert np.all(np.isfinite(image))
    close = np.abs(image - reference).max(axis=2) < 1e-3
    assert close.mean() > 0.995, f"{(~close).sum()} pixels differ"


def test_camera_inside_a_glass_sphere_stays_finite():
    scene = make_ir(
        spheres=[((0, 0, 0), 10.0, 0)],
        lights=[("point", (0, 0, 0), (1, 1, 1))],
        materials=[dict(kt=0.9, kr=0.1, fresnel=1)],
        camera=irmod.look_at_camera((0, 0, 0), (0, 0, -1)),
        max_depth=8,
        width=16,
        height=12,
    )
    image = render(scene, progress=False).image
    assert np.all(np.isfinite(image)) and image.max() > 0


def test_rendering_an_ir_file_never_imports_usd(tmp_path):
    path = irmod.save(glass_scene(), tmp_path / "scene.npz")
    code = (
        "import sys; from whitted.core import ir; from whitted.tracer import render; from whitted.core.image_io import write_image;"
        f"r = render(ir.load({str(path)!r}), progress=False);"
        f"write_image({str(tmp_path / 'x.png')!r}, r.image);"
        "from whitted.cli import main; assert main(['render', %r, '-o', %r, '--quiet']) == 0;"
        "assert not [m for m in sys.modules if m == 'pxr' or m.startswith('pxr.')], 'pxr was imported'"
    ) % (str(path), str(tmp_path / "y.png"))
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


def _blas_threads() -> set[int]:
    from threadpoolctl import threadpool_info

    return {pool["num_threads"] for pool in threadpool_info() if pool["user_api"] == "blas"}


def test_process_tuning_gives_one_blas_thread_and_malloc_keeping_memory():
    from threadpoolctl import threadpool_limits

    from whitted.tracer.tuning import freed_memory_kept, keep_freed_memory, tuned_process

    assert keep_freed_memory() and freed_memory_kept()  # glibc on every machine this project runs on
    with threadpool_limits(limits=2, user_api="blas"):
        with tuned_process():
            assert _blas_threads() == {1}
        assert _blas_threads() == {2}  # restored after the block


def _blas_threads_during_render(monkeypatch, **options) -> tuple[set[int], list]:
    """BLAS thread counts seen while ``render`` works (callers start at 2), and the calls to keep_freed_memory."""
    from whitted.tracer import renderer, tuning

    seen, tuned = set(), []
    render_rows = renderer.render_rows

    def watched(*args):
        seen.update(_blas_threads())
        return render_rows(*args)

    monkeypatch.setattr(renderer, "render_rows", watched)
    monkeypatch.setattr(tuning, "keep_freed_memory", lambda: tuned.append(True) or True)
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=2, user_api="blas"):
        render(mirror_room(max_depth=2), progress=False, **options)
        assert _blas_threads() == {2}  # as the caller left it, either way
    return seen, tuned


def test_render_leaves_the_calling_process_alone_unless_asked(monkeypatch):
    # One BLAS thread while it renders, restored after it; malloc untouched unless asked.
    assert _blas_threads_during_render(monkeypatch) == ({1}, [])
    assert _blas_threads_during_render(monkeypatch, tune_process=True) == ({1}, [True])


def test_the_command_line_tunes_its_own_process(tmp_path):
    path = tmp_path / "room.npz"
    irmod.save(mirror_room(max_depth=2), path)
    code = (
        "from threadpoolctl import threadpool_info, threadpool_limits;"
        "from whitted.cli import main; from whitted.tracer import tuning;"
        "threadpool_limits(limits=2, user_api='blas');"
        "assert not tuning.freed_memory_kept();"
        f"assert main(['render', {str(path)!r}, '-o', {str(tmp_path / 'room.png')!r}, '--quiet']) == 0;"
        "assert tuning.freed_memory_kept();"
        "assert {p['num_threads'] for p in threadpool_info() if p['user_api'] == 'blas'} == {1}"
    )
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)


def test_importing_the_renderer_does_not_load_the_image_writers():
    code = "import sys, whitted.tracer.renderer; assert 'colour' not in sys.modules and 'OpenImageIO' not in sys.modules"
    subprocess.run([sys.executable, "-c", code], check=True, cwd=ROOT)
