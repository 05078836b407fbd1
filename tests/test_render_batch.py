"""``whitted render`` of several scenes, or of an assignment folder: one Dask task per scene, one folder of images."""

from __future__ import annotations

import shutil

from whitted.cli import main
from whitted.core.image_io import read_image

from conftest import SCENES
from test_golden import tiny_assignment


def test_several_scenes_and_an_assignment_render_into_one_folder_and_a_bad_scene_is_its_own_row(tmp_path, capsys):
    folder = tiny_assignment(tmp_path / "a", cases=2)
    shutil.copy(SCENES / "refraction.usda", tmp_path / "glass.usda")
    (tmp_path / "broken.usda").write_text('#usda 1.0\ndef Sphere "Ball" {\n    double radius = -1\n}\n')
    out = tmp_path / "images"
    code = main(["render", str(folder), str(tmp_path / "glass.usda"), str(tmp_path / "broken.usda"),
                 "-o", str(out), "--width", "16", "--workers", "2", "--quiet"])
    captured = capsys.readouterr()
    assert code == 2
    assert "error: broken failed:" in captured.err
    assert sorted(p.name for p in out.iterdir()) == ["c0.png", "c1.png", "glass.png"]
    assert "3 rendered, 1 failed" in captured.out
    for name in ("c0.png", "glass.png"):
        image, metadata = read_image(out / name)
        assert image.shape[1] == 16 and image.shape[0] == 12  # --width alone keeps each scene's 4:3
    assert '"depth": 1' in read_image(out / "c0.png")[1]["whitted:settings"]  # the case's own setting


def test_a_batch_refuses_an_image_as_its_output_and_two_scenes_of_one_name(tmp_path, capsys):
    (tmp_path / "x").mkdir()
    shutil.copy(SCENES / "shadows.usda", tmp_path / "x" / "shadows.usda")
    assert main(["render", str(SCENES / "shadows.usda"), str(SCENES / "refraction.usda"), "-o", str(tmp_path / "a.png")]) == 2
    assert "several scenes render into a folder" in capsys.readouterr().err
    assert main(["render", str(SCENES / "shadows.usda"), str(tmp_path / "x" / "shadows.usda"), "-o", str(tmp_path / "o")]) == 2
    assert "would both be written as shadows.png" in capsys.readouterr().err
