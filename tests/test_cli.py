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
from whitted.core import ir, trace_format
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


TYPO_SCENE = '''
def Sphere "Ball"
{
    double radiuss = 2
}
def RenderSettings "Settings" (prepend apiSchemas = ["WhittedRenderSettingsAPI"])
{
    uniform int2 resolution = (16, 12)
    int whitted:maxDeph = 2
}
'''


def test_compile_prints_each_warning_and_the_count(usda, tmp_path, capsys):
    path = usda(TYPO_SCENE)
    assert main(["compile", str(path), "-o", str(tmp_path / "t.npz")]) == 0
    out = capsys.readouterr().out
    assert "warnings: 2" in out
    assert f"warning: {path}: /Ball.radiuss: unread attribute; did you mean radius?" in out
    assert f"warning: {path}: /Settings.whitted:maxDeph: unread attribute; did you mean whitted:maxDepth?" in out


@pytest.mark.parametrize("command", ["compile", "render", "trace", "scan"])
def test_strict_makes_every_compile_warning_an_error(command, usda, tmp_path, capsys):
    path = usda(TYPO_SCENE)
    out = tmp_path / "out"
    output = {"compile": ["-o", str(out / "t.npz")], "render": ["-o", str(out / "t.png"), "--quiet"]}.get(
        command, ["-o", str(out), "--quiet"]
    )
    probe = ["--pixel", "1", "1"] if command == "trace" else []
    assert main([command, str(path), *output, *probe, "--strict"]) == 2
    err = capsys.readouterr().err
    assert f"error: {path}: /Ball.radiuss: unread attribute" in err and "/Settings.whitted:maxDeph" in err
    assert "--strict: the 2 compile warnings above are errors" in err
    assert not out.exists() or not any(out.iterdir())  # nothing written


def test_strict_passes_a_clean_scene_and_holds_for_an_ir_file(usda, tmp_path, capsys):
    assert main(["compile", str(SCENES / "shadows.usda"), "-o", str(tmp_path / "s.npz"), "--strict"]) == 0
    assert main(["compile", str(usda(TYPO_SCENE)), "-o", str(tmp_path / "t.npz")]) == 0
    capsys.readouterr()
    # The IR keeps its compile warnings, so --strict refuses it as it refuses the USD file.
    assert main(["render", str(tmp_path / "t.npz"), "-o", str(tmp_path / "t.png"), "--strict", "--quiet"]) == 2
    assert "unread attribute" in capsys.readouterr().err


@pytest.mark.parametrize(
    "command, extra, message",
    [
        ("render", ["-o", "{out}/x.exr", "--bits", "16"], "--bits does not combine with -o {out}/x.exr"),
        ("render", ["-o", "{out}/x.png", "--variant", "a=b"], "--variant applies to USD scenes"),
        ("trace", ["--grid", "8", "--format", "json,svg"], "--format json,svg does not combine with --grid"),
        ("trace", ["--grid", "8", "--animate"], "--animate does not combine with --grid"),
        ("trace", ["--grid", "8", "--image", "x.png"], "--image does not combine with --grid"),
        ("trace", ["--grid", "8", "--observer", "0", "0"], "--observer does not combine with --grid"),
        ("trace", ["--pixel", "1", "1", "--format", "json,ply", "--animate"], "--animate does not combine with --format json,ply"),
        ("trace", ["--pixel", "1", "1", "--format", "json", "--image", "x.png"], "--image does not combine with --format json"),
        ("trace", ["--pixel", "1", "1", "--format", "ply", "--observer", "0", "0"], "--observer does not combine with --format ply"),
    ],
)
def test_options_that_do_not_combine_are_refused(command, extra, message, small_ir, tmp_path, capsys):
    out = tmp_path / "out"
    args = [a.format(out=out) for a in extra]
    if command == "trace":
        args += ["-o", str(out)]
    assert main([command, str(small_ir), "--quiet", *args]) == 2
    assert f"error: {message.format(out=out)}" in capsys.readouterr().err
    assert not out.exists()


def test_a_grid_probe_takes_the_ray_pixels_and_scene_too(small_ir, tmp_path, capsys):
    args = ["trace", str(small_ir), "--grid", "16", "--pixel", "5", "7", "--ray", "0", "0", "5", "0", "0", "-1", "--with-scene"]
    assert main([*args, "--format", "json", "-o", str(tmp_path)]) == 0
    (snapshot,) = tmp_path.glob("*.json")
    probes = trace_format.load(snapshot)["probes"]
    assert len(probes) == 4 * 3 + 1 + 1  # the 64x48 grid, --pixel and --ray
    assert [5, 7] in [p.get("pixel") for p in probes] and probes[-1]["label"] == "ray"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["scene.grid16.tree.json", "scene.scene.ply"]


def test_scan_probes_in_the_precision_asked_for(small_ir, tmp_path, monkeypatch, capsys):
    from whitted.tracer import probe

    asked = []
    real = probe.probe_pixels
    monkeypatch.setattr(probe, "probe_pixels", lambda *a, **k: asked.append(k.get("precision")) or real(*a, **k))
    assert main(["scan", str(small_ir), "--format", "svg", "--precision", "float32", "-o", str(tmp_path), "--quiet"]) == 0
    assert asked == ["float32"]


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
    assert "jsonschema_rs" in loaded and "jsonschema" not in loaded  # a valid file never needs the slow wording validator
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
