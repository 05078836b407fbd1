"""The scene IR: round trip, validation, versioning, and 'only what the scene uses'."""

import dataclasses
import json
import zipfile

import numpy as np
import pytest

from whitted.core import ir

from conftest import make_ir


def full_scene():
    m = np.eye(4)
    m[:3, :3] = np.diag([2.0, 1.0, 0.5])
    return make_ir(
        spheres=[((0, 0, 0), 1.0, 0), ((2, 0, 0), 0.5, 1)],
        ellipsoids=[(m, 1)],
        planes=[((0, -1, 0), (3, 0, 0), (0, 0, 3), (0, 1, 0), 0)],
        lights=[("point", (0, 5, 0), (1, 1, 1)), ("distant", (0, 1, 1), (0.5, 0.5, 0.5))],
        materials=[{}, dict(kr=0.5, kt=0.4, fresnel=1)],
        samples_per_pixel=4,
        shadow_rule="transmissive",
    )


def assert_scenes_equal(a: ir.SceneIR, b: ir.SceneIR):
    for f in dataclasses.fields(a):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if dataclasses.is_dataclass(x):
            for g in dataclasses.fields(x):
                np.testing.assert_array_equal(getattr(x, g.name), getattr(y, g.name), err_msg=f"{f.name}.{g.name}")
        else:
            assert x == y, f.name


def test_round_trip_is_exact(tmp_path):
    scene = full_scene()
    loaded = ir.load(ir.save(scene, tmp_path / "s.npz"))
    assert_scenes_equal(scene, loaded)
    assert loaded.features == scene.features


def test_file_holds_only_present_tables_and_no_pickles(tmp_path):
    scene = make_ir(spheres=[((0, 0, 0), 1.0, 0)])
    path = ir.save(scene, tmp_path / "s.npz")
    names = zipfile.ZipFile(path).namelist()
    assert not [n for n in names if n.startswith(("planes.", "ellipsoids.", "lights."))]
    with np.load(path, allow_pickle=False) as data:  # would raise on an object array
        meta = json.loads(str(data["meta"]))
    assert meta["version"] == ir.IR_VERSION and meta["features"] == ["spheres"]


def test_features_name_only_what_is_used():
    assert make_ir(spheres=[((0, 0, 0), 1.0, 0)]).features == ("spheres",)
    assert full_scene().features == (
        "spheres", "ellipsoids", "planes", "shadows", "point_lights", "distant_lights", "reflection", "refraction", "fresnel_schlick",
    )
    # A transmissive material that no primitive uses adds nothing.
    unused = make_ir(spheres=[((0, 0, 0), 1.0, 0)], materials=[{}, dict(kt=0.9)])
    assert "refraction" not in unused.features
    # Depth 1 never spawns secondary rays, whatever the materials.
    assert "reflection" not in make_ir(spheres=[((0, 0, 0), 1.0, 0)], materials=[dict(kr=1.0)], max_depth=1).features


def test_other_version_is_refused(tmp_path):
    path = ir.save(make_ir(spheres=[((0, 0, 0), 1.0, 0)]), tmp_path / "s.npz")
    with np.load(path) as data:
        arrays = {k: data[k] for k in data.files}
    meta = json.loads(str(arrays["meta"]))
    meta["version"] = ir.IR_VERSION + 1
    arrays["meta"] = np.array(json.dumps(meta))
    np.savez(tmp_path / "new.npz", **arrays)
    with pytest.raises(ir.IRError, match="version .* not supported"):
        ir.load(tmp_path / "new.npz")


def test_not_an_ir_file(tmp_path):
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(ir.IRError, match="not a whitted IR file"):
        ir.load(tmp_path / "junk.npz")
    with pytest.raises(ir.IRError, match="no such file"):
        ir.load(tmp_path / "missing.npz")


@pytest.mark.parametrize(
    "change, message",
    [
        (lambda s: dataclasses.replace(s, spheres=dataclasses.replace(s.spheres, radius=np.array([np.nan, 1.0]))), "NaN"),
        (lambda s: dataclasses.replace(s, spheres=dataclasses.replace(s.spheres, material=np.array([0, 7], np.int32))), "out of range"),
        (lambda s: dataclasses.replace(s, spheres=dataclasses.replace(s.spheres, center=np.zeros((2, 3), np.float32))), "dtype"),
        (lambda s: dataclasses.replace(s, planes=dataclasses.replace(s.planes, normal=np.zeros((2, 3)))), "different lengths"),
    ],
)
def test_validation_names_the_bad_column(change, message):
    with pytest.raises(ir.IRError, match=message):
        ir.validate(change(full_scene()))


def test_settings_override_keeps_aspect_or_expands_the_window():
    scene = make_ir(spheres=[((0, 0, 0), 1.0, 0)], width=64, height=48)
    half = scene.with_settings(width=32)
    assert (half.settings.width, half.settings.height) == (32, 24)
    np.testing.assert_allclose(half.camera.window_u, scene.camera.window_u)
    square = scene.with_settings(width=48, height=48)
    width = np.linalg.norm(square.camera.window_u)
    height = np.linalg.norm(square.camera.window_v)
    assert width == pytest.approx(height)
    assert height == pytest.approx(np.linalg.norm(scene.camera.window_u))  # expanded, not cropped
    centre = lambda c: c.window_origin + 0.5 * (c.window_u + c.window_v)  # noqa: E731
    np.testing.assert_allclose(centre(square.camera), centre(scene.camera))
    with pytest.raises(ir.IRError, match="depth"):
        scene.with_settings(max_depth=0)


def test_saved_files_get_normal_permissions_not_a_temp_files(tmp_path):
    import os
    import stat

    old = os.umask(0o022)
    try:
        path = ir.save(make_ir(spheres=[((0, 0, 0), 1.0, 0)]), tmp_path / "s.npz")
    finally:
        os.umask(old)
    assert stat.S_IMODE(path.stat().st_mode) == 0o644
    assert [p.name for p in tmp_path.iterdir()] == ["s.npz"]  # no temporary file left behind
    with pytest.raises(ir.IRError, match="must end in .npz"):
        ir.save(make_ir(spheres=[((0, 0, 0), 1.0, 0)]), tmp_path / "s.ir")
