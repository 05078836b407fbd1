"""The command line: subcommands, outputs and their encodings, metadata."""

import json
import subprocess
import sys
import sysconfig
from pathlib import Path

import numpy as np
import pytest

from whitted.core.image_io import read_image
from whitted.core.image_io import encode_srgb
from whitted import __version__
from whitted.core import ir
from whitted.cli import main

from conftest import ROOT, SCENES, make_ir


def test_help_lists_the_subcommands():
    proc = subprocess.run([sys.executable, "-m", "whitted.cli", "--help"], capture_output=True, text=True, check=True)
    for command in ("compile", "render"):
        assert command in proc.stdout


def test_console_script_is_installed():
    # The script sits beside the interpreter that runs the suite, whatever its environment is called.
    script = Path(sysconfig.get_path("scripts")) / "whitted"
    proc = subprocess.run([str(script), "--version"], capture_output=True, text=True)
    assert proc.returncode == 0 and __version__ in proc.stdout


def test_compile_writes_ir_and_prints_a_summary(tmp_path, capsys):
    out = tmp_path / "w.npz"
    assert main(["compile", str(SCENES / "whitted_1980.usda"), "-o", str(out)]) == 0
    text = capsys.readouterr().out
    assert "primitives: 2 spheres, 64 planes" in text and "lights: 2 point, 0 distant" in text
    assert "features: spheres, planes, shadows, point_lights, reflection, refraction" in text
    assert f"wrote {out}" in text
    assert ir.load(out).primitive_count() == 66


@pytest.fixture(scope="module")
def small_ir(tmp_path_factory):
    path = tmp_path_factory.mktemp("ir") / "scene.npz"
    scene = make_ir(
        spheres=[((0, 0, 0), 1.0, 0)],
        lights=[("point", (2, 3, 4), (1.5, 1.5, 1.5))],
        materials=[dict(ks=0.8, specular_exponent=20)],
        background=(0.05, 0.1, 0.2),
    )
    return ir.save(scene, path)


def test_png_is_srgb_encoded_in_8_and_16_bits(small_ir, tmp_path, capsys):
    exr, png8, png16 = tmp_path / "a.exr", tmp_path / "a.png", tmp_path / "b.png"
    for out, extra in ((exr, []), (png8, []), (png16, ["--bits", "16"])):
        assert main(["render", str(small_ir), "-o", str(out), "--quiet", *extra]) == 0
    linear, exr_meta = read_image(exr)
    assert linear.max() > 1.0  # EXR keeps linear values beyond 1 (the highlight)
    eight, meta = read_image(png8)
    sixteen, _ = read_image(png16)
    np.testing.assert_allclose(eight, encode_srgb(linear, 8) / 255, atol=1e-6)
    # One code of slack: the EXR holds float32, the PNG was encoded from float64.
    np.testing.assert_allclose(sixteen, encode_srgb(linear, 16) / 65535, atol=1.01 / 65535)
    # Background 0.05 linear is 0.248 in sRGB: the transfer function was applied.
    assert eight[0, 0, 0] == pytest.approx(0.2484, abs=2 / 255)
    assert meta["Software"] == f"whitted {__version__}"
    settings = json.loads(meta["whitted:settings"])
    assert settings["max_depth"] == 5 and settings["precision"] == "float64"
    assert exr_meta["oiio:ColorSpace"].startswith("lin_rec709")  # OIIO 3 names it lin_rec709_scene
    assert "rendered 64x48" in capsys.readouterr().out


def test_render_overrides_apply(small_ir, tmp_path, capsys):
    out = tmp_path / "o.png"
    args = ["render", str(small_ir), "-o", str(out), "--quiet", "--width", "20", "--depth", "1", "--spp", "4", "--background", "1", "0", "0"]
    assert main(args) == 0
    image, meta = read_image(out)
    assert image.shape == (15, 20, 3)
    np.testing.assert_allclose(image[0, 0], (1, 0, 0))
    settings = json.loads(meta["whitted:settings"])
    assert (settings["max_depth"], settings["samples_per_pixel"]) == (1, 4)
    assert "4 spp" in capsys.readouterr().out


def test_render_usd_directly_with_default_output(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    assert main(["render", str(SCENES / "whitted_1980.usda"), "--width", "40", "--quiet"]) == 0
    image, meta = read_image(tmp_path / "out" / "whitted_1980.png")
    assert image.shape == (30, 40, 3) and meta["ImageDescription"].endswith("whitted_1980.usda")


def _modules_loaded_by(argv: list[str], env: dict | None = None) -> set[str]:
    """Top-level names of the modules a CLI run loads (in a fresh interpreter), after it succeeded."""
    code = (
        "import json, sys; from whitted.cli import main; code = main(sys.argv[1:]);"
        "print(json.dumps(sorted(sys.modules))); sys.exit(code)"
    )
    proc = subprocess.run([sys.executable, "-c", code, *argv], capture_output=True, text=True, env=env, cwd=ROOT)
    assert proc.returncode == 0, proc.stderr
    return set(json.loads(proc.stdout.strip().splitlines()[-1]))


def test_rendering_an_ir_file_loads_only_what_rendering_needs(small_ir, tmp_path):
    loaded = _modules_loaded_by(["render", str(small_ir), "-o", str(tmp_path / "x.png"), "--quiet"])
    assert "whitted.tracer" in loaded and "OpenImageIO" in loaded
    unneeded = ("pxr", "whitted.compiler", "colour", "jsonschema", "whitted.simulation")
    assert not [m for m in loaded if any(m == name or m.startswith(name + ".") for name in unneeded)]


def test_validating_a_snapshot_loads_no_tracer_and_no_usd(tmp_path):
    snapshot = tmp_path / "one.tree.json"
    snapshot.write_text(json.dumps({"format": "whitted-ray-tree", "version": 1, "probes": []}))
    loaded = _modules_loaded_by(["validate-trace", str(snapshot)])
    assert "jsonschema" in loaded
    assert not [m for m in loaded if m.split(".")[0] == "pxr" or m.startswith(("whitted.tracer", "whitted.compiler"))]


def test_the_cli_asks_openblas_for_one_thread_unless_told_otherwise():
    import os

    code = (
        "import os, whitted.cli; from threadpoolctl import threadpool_info;"
        "print(os.environ['OPENBLAS_NUM_THREADS'], [p['num_threads'] for p in threadpool_info() if p['user_api'] == 'blas'])"
    )
    env = {k: v for k, v in os.environ.items() if k != "OPENBLAS_NUM_THREADS"}
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env).stdout
    assert out.split()[0] == "1" and "[1]" in out  # no BLAS thread pool was started
    env["OPENBLAS_NUM_THREADS"] = "2"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True, env=env).stdout
    assert out.split()[0] == "2"
