"""Golden folders: the contract with the grader, determinism, resuming, failures, and a batch killed mid-way."""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from whitted.batch.golden import MANIFEST, PARTIAL, build_goldens
from whitted.cli import main
from whitted.core import trace_format
from whitted.core.image_io import read_image

from conftest import ROOT, SCENES

A3 = SCENES / "assignments" / "a3"


def folder_bytes(folder: Path) -> dict[str, bytes]:
    """Every file under ``folder`` (hidden ones too), by relative path."""
    return {p.relative_to(folder).as_posix(): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


def tiny_assignment(folder: Path, cases: int = 3, width: int = 32) -> Path:
    """An assignment of ``cases`` small cases of the depth ladder and the shadows scene."""
    (folder / "scenes").mkdir(parents=True, exist_ok=True)
    for name in ("depth_ladder.usda", "shadows.usda"):
        shutil.copy(SCENES / name, folder / "scenes" / name)
    text = f'title = "tiny"\n[defaults]\nwidth = {width}\nheight = {width * 3 // 4}\n'
    for i in range(cases):
        scene = "shadows.usda" if i % 2 else "depth_ladder.usda"
        text += f'[[cases]]\nname = "c{i}"\nscene = "scenes/{scene}"\ndepth = {1 + i % 4}\nprobes = [[{i}, 3], [5, 5]]\n'
    (folder / "assignment.toml").write_text(text)
    return folder


@pytest.fixture(scope="module")
def a3_golden(tmp_path_factory):
    out = tmp_path_factory.mktemp("a3") / "golden"
    report = build_goldens(A3, out, workers=2, progress=False, say=lambda line: None)
    assert not report.failed, [(o.name, o.error) for o in report.failed]
    return out


@pytest.mark.slow
def test_the_a3_probes_show_every_ray_kind_total_internal_reflection_and_a_blocked_shadow(a3_golden):
    manifest = json.loads((a3_golden / MANIFEST).read_text())
    kinds, tir, blocked = set(), False, False
    for case in manifest["cases"]:
        for name in case["outputs"]["trees"].values():
            document = trace_format.load(a3_golden / name)
            for ray in trace_format.iter_rays(document["probes"][0]):
                kinds.add(ray["kind"])
                if ray["hit"]:
                    tir |= ray["hit"]["total_internal_reflection"]
                    blocked |= any(shadow["blocked_by"] is not None for shadow in ray["hit"]["shadows"])
    assert kinds == {"primary", "reflected", "refracted"}
    assert tir and blocked


@pytest.mark.slow
def test_the_a3_manifest_follows_the_golden_contract(a3_golden):
    manifest = json.loads((a3_golden / MANIFEST).read_text())
    assert manifest["format"] == "whitted-golden" and manifest["version"] == 1 and manifest["generator"] == "whitted 0.1.0"
    assert manifest["assignment"]["title"] == "Assignment 3: recursive ray tracing" and manifest["rubric"] == {}
    assert {"whitted", "python", "numpy", "usd-core", "OpenImageIO"} <= set(manifest["environment"])
    cases = {c["name"]: c for c in manifest["cases"]}
    assert list(cases)[:3] == ["one-level", "showcase-one", "showcase-two"]
    for case in cases.values():
        assert case["status"] == "ok"
        assert set(case["settings"]) == {"width", "height", "spp", "depth", "precision", "shadow_rule", "seed", "texture_filter"}
        names = [case["outputs"]["exr"], case["outputs"]["png"], *case["outputs"]["trees"].values()]
        assert sorted(names) == sorted(case["sha256"])
        for name, digest in case["sha256"].items():
            assert "/" not in name and not name.startswith(".")
            assert hashlib.sha256((a3_golden / name).read_bytes()).hexdigest() == digest
        assert set(case["outputs"]["trees"]) == {f"{x},{y}" for x, y in case["probes"]}
    assert cases["showcase-one"]["variants"] == {"lighting": "one"}
    assert set(cases["showcase-one"]["inputs"]) == {"showcase.usda", "scenes/whitted_1980.usda"}
    assert set(cases["textured-floor"]["inputs"]) == {"scenes/textured_room.usda", "scenes/textures/bricks.png", "scenes/textures/globe.png"}
    assert "csg" in cases["csg-lens"]["features"] and "textures" in cases["textured-floor"]["features"]
    assert "reflection" not in cases["depth-1"]["features"] and "reflection" in cases["depth-2"]["features"]
    assert [cases[f"depth-{d}"]["settings"]["depth"] for d in range(1, 6)] == [1, 2, 3, 4, 5]
    image, metadata = read_image(a3_golden / "one-level.exr")
    assert image.shape == (120, 160, 3) and "DateTime" not in metadata
    assert metadata["ImageDescription"] == "scenes/shadows.usda"


@pytest.mark.slow
def test_a3_goldens_are_byte_identical_for_one_and_two_workers_and_a_rerun_changes_nothing(a3_golden, tmp_path, capsys):
    before = folder_bytes(a3_golden)
    assert main(["golden", str(A3), "-o", str(tmp_path / "g1"), "--workers", "1", "--quiet"]) == 0
    assert folder_bytes(tmp_path / "g1") == before
    capsys.readouterr()
    assert main(["golden", str(A3), "-o", str(a3_golden), "--workers", "2", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert "rendering" not in out and "0 rendered, 12 reused, 0 failed" in out
    assert folder_bytes(a3_golden) == before


def test_a_rerun_renders_only_what_changed_and_says_why(tmp_path, capsys):
    folder = tiny_assignment(tmp_path / "a", cases=4)
    out = tmp_path / "g"
    assert main(["golden", str(folder), "-o", str(out), "--workers", "1", "--quiet"]) == 0
    first = folder_bytes(out)
    toml = folder / "assignment.toml"
    toml.write_text(toml.read_text().replace('name = "c0"\nscene = "scenes/depth_ladder.usda"\ndepth = 1', 'name = "c0"\nscene = "scenes/depth_ladder.usda"\ndepth = 5'))
    with open(folder / "scenes" / "shadows.usda", "a") as scene:  # c1 and c3 use it
        scene.write("\n")
    (out / "c2.png").unlink()
    capsys.readouterr()
    assert main(["golden", str(folder), "-o", str(out), "--workers", "1", "--quiet"]) == 0
    said = capsys.readouterr().out
    assert "c0: rendering (settings changed: depth 1 -> 5)" in said
    assert "c1: rendering (inputs changed: scenes/shadows.usda)" in said
    assert "c3: rendering (inputs changed: scenes/shadows.usda)" in said
    assert "c2: rendering (c2.png is missing)" in said
    assert "4 rendered, 0 reused" in said
    again = folder_bytes(out)
    assert again["c2.png"] == first["c2.png"] and again["c1.exr"] == first["c1.exr"]  # same pixels, re-rendered
    assert again["c0.exr"] != first["c0.exr"]
    # A case that is gone takes its files with it.
    toml.write_text(toml.read_text().split('[[cases]]\nname = "c3"')[0])
    capsys.readouterr()
    assert main(["golden", str(folder), "-o", str(out), "--workers", "1", "--quiet"]) == 0
    said = capsys.readouterr().out
    assert "removed c3.exr" in said and "0 rendered, 3 reused" in said
    assert not any(name.startswith("c3") for name in os.listdir(out))


def test_a_failed_case_has_its_row_and_the_others_are_written_on_a_cluster_given_by_address(tmp_path, capsys):
    from whitted.batch.scheduler import dask_client

    from whitted.batch.check import check_assignment

    folder = tiny_assignment(tmp_path / "a", cases=3)
    # Checked while right, then broken before it renders (a file edited during a run): only rendering finds it.
    checked = check_assignment(folder, coverage=False)
    assert checked.all_problems() == []
    (folder / "scenes" / "shadows.usda").write_text("#usda 1.0\ndef Sphere \"Ball\" {\n    double radius = -1\n}\n")
    out = tmp_path / "g"
    with dask_client(workers=2) as client:  # an existing cluster, as dask-jobqueue would start
        info = client.scheduler_info()  # and a local cluster listens on 127.0.0.1 only, one thread a worker
        assert client.scheduler.address.startswith("tcp://127.0.0.1:")
        assert len(info["workers"]) == 2 and all(address.startswith("tcp://127.0.0.1:") for address in info["workers"])
        assert all(worker["nthreads"] == 1 for worker in info["workers"].values())
        report = build_goldens(folder, out, scheduler=client.scheduler.address, progress=False, say=lambda line: None, checked=checked)
        assert len(client.scheduler_info()["workers"]) == 2  # still running: the batch only joined it
    assert [(o.name, o.status) for o in report.outcomes] == [("c0", "rendered"), ("c1", "failed"), ("c2", "rendered")]
    assert "radius must be a finite number > 0" in report.failed[0].error
    manifest = json.loads((out / MANIFEST).read_text())
    c0, c1, c2 = manifest["cases"]
    assert c0["status"] == c2["status"] == "ok" and (out / "c0.exr").is_file() and (out / "c2.png").is_file()
    assert c1["status"] == "failed" and "radius" in c1["error"] and "outputs" not in c1 and "sha256" not in c1
    assert not any(name.startswith("c1.") for name in os.listdir(out))
    # The command checks every case first: the broken scene stops it before anything is rendered, in one line.
    assert main(["golden", str(folder), "-o", str(tmp_path / "g2"), "--quiet"]) == 2
    captured = capsys.readouterr()
    assert "case 'c1' (cases[1]), scene: 'scenes/shadows.usda'" in captured.err and "radius must be" in captured.err
    assert "Traceback" not in captured.err and not (tmp_path / "g2").exists()


def test_golden_refuses_workers_with_a_scheduler(tmp_path, capsys):
    folder = tiny_assignment(tmp_path / "a", cases=1)
    assert main(["golden", str(folder), "-o", str(tmp_path / "g"), "--workers", "2", "--scheduler", "tcp://127.0.0.1:1"]) == 2
    assert "--workers does not combine with --scheduler" in capsys.readouterr().err


@pytest.mark.slow
def test_a_batch_killed_mid_way_resumes_to_the_same_folder(tmp_path):
    """SIGKILL of the whole process group (command, scheduler, workers) while cases are being written."""
    folder = tiny_assignment(tmp_path / "a", cases=6, width=64)
    command = [sys.executable, "-m", "whitted.cli", "golden", str(folder), "--workers", "1", "--quiet", "-o"]
    reference = tmp_path / "reference"
    subprocess.run([*command, str(reference)], check=True, capture_output=True, cwd=ROOT)
    killed = tmp_path / "killed"
    batch = subprocess.Popen([*command, str(killed)], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True, cwd=ROOT)
    deadline = time.monotonic() + 60
    def recorded() -> int:  # finished cases (a record being written is a hidden temporary file)
        return sum(1 for p in (killed / PARTIAL).glob("*.json") if not p.name.startswith("."))

    while time.monotonic() < deadline and recorded() < 2:
        time.sleep(0.005)
    os.killpg(batch.pid, signal.SIGKILL)
    batch.wait()
    gone = time.monotonic() + 10  # the scheduler and the workers were in the group too: none is left
    while time.monotonic() < gone:
        try:
            os.killpg(batch.pid, 0)
        except ProcessLookupError:
            break
        time.sleep(0.05)
    else:
        pytest.fail("a process of the killed batch is still running")
    done = recorded()
    assert 2 <= done < 6 and not (killed / MANIFEST).exists(), "the batch was not stopped mid-way"
    # Nothing is half-written: every file under its final name is whole, byte for byte the uninterrupted run's.
    expected = folder_bytes(reference)
    for name, data in folder_bytes(killed).items():
        if not name.startswith("."):  # not .partial/ nor a temporary file
            assert data == expected[name], name
    resumed = subprocess.run([*command, str(killed)], check=True, capture_output=True, text=True, cwd=ROOT)
    assert f"{6 - done} rendered, {done} reused" in resumed.stdout
    assert folder_bytes(killed) == folder_bytes(reference)


def test_the_tiles_of_a_case_join_into_the_image_of_a_whole_render(tmp_path):
    import numpy as np

    from whitted.batch.golden import planned_tiles
    from whitted.batch.worker import finish_case, prepare_case, render_tile, tile_rows
    from whitted.tracer import render

    assert planned_tiles({"width": 160, "height": 120}) == 3 and planned_tiles({"width": 16, "height": 12}) == 1
    assert planned_tiles({}) == 38 and planned_tiles({"width": 160, "height": 120, "spp": 4}) == 10
    assert [list(tile_rows(10, i, 3)) for i in range(3)] == [[0, 1, 2], [3, 4, 5], [6, 7, 8, 9]]
    job = {"name": "c", "scene_path": str(SCENES / "csg_lens.usda"), "scene": "csg_lens.usda", "variants": {},
           "settings": {"width": 24, "height": 7, "spp": 2}, "probes": [[3, 4]]}
    prepared = prepare_case(job)
    tiles = [render_tile(prepared, index, 9) for index in range(9)]  # more tiles than rows: two are empty
    whole = render(prepared["scene"], progress=False)
    assert np.array_equal(np.concatenate([t["pixels"] for t in tiles]), whole.image)
    result = finish_case(job, prepared, *tiles)
    assert result["rays"]["primary"] == whole.stats["primary"] == 24 * 7 * 2
    assert sorted(result["files"]) == ["c.exr", "c.png", "c.px3_4.tree.json"]
