"""whitted diff-trace MINE THEIRS: two snapshots compared ray by ray in the grader's terms; exit 0 same, 1 differ, 2 bad input."""

from __future__ import annotations

import json

from whitted.cli import main

from kit_helpers import tiny  # noqa: F401  (fixture)


def test_a_tree_against_itself_is_the_same(tiny, capsys):
    _, golden, _ = tiny
    tree = str(golden / "ball.px26_26.tree.json")
    assert main(["diff-trace", tree, tree]) == 0
    out = capsys.readouterr().out
    assert "2 of 2 of their rays matched" in out and "shadows     1/1 checks pass" in out and out.endswith("same: every check passes\n")


def test_each_difference_is_named_by_concept_path_reason_and_values_with_the_diagnoses(tiny, tmp_path, capsys):
    _, golden, _ = tiny
    theirs = golden / "ball.px26_26.tree.json"
    document = json.loads(theirs.read_text())
    primary = document["probes"][0]["samples"][0]
    reflected = primary["children"][0]
    reflected["weight"] = 1.0
    shadow = reflected["hit"]["shadows"][0]  # the floor in the ball's shadow
    shadow["transmittance"], shadow["blocked_by"] = 1.0, None
    mine = tmp_path / "mine.json"
    mine.write_text(json.dumps(document))
    assert main(["diff-trace", str(mine), str(theirs)]) == 1
    out = capsys.readouterr().out
    assert "p0/s0/reflected (ray): mismatch: weight" in out
    assert "weight: theirs 0.4, expected 0.4, mine 1" in out
    assert "p0/s0/reflected/shadow=/World/Lamp (shadow): mismatch: blocked_by, transmittance" in out
    assert "transmittance: theirs 0, mine 1" in out
    assert "reflection-unweighted (reflection)" in out and out.rstrip().endswith("differ: shadows, reflection")
    # The same as JSON, for scripts.
    assert main(["diff-trace", str(mine), str(theirs), "--json"]) == 1
    result = json.loads(capsys.readouterr().out)
    passed, judged = result["checks"]["reflection"]
    assert result["same"] is False and passed < judged == 2
    failed = {c["path"]: c for c in result["failed"]}
    assert failed["p0/s0/reflected"]["problems"]["weight"]["student"] == 1.0
    assert {d["code"] for d in result["diagnoses"]} >= {"reflection-unweighted"}


def test_a_file_that_is_not_a_valid_snapshot_is_bad_input(tiny, tmp_path, capsys):
    _, golden, _ = tiny
    broken = tmp_path / "broken.json"
    broken.write_text('{"format": "whitted-ray-tree", "version": 1, "probes": [{"label": "a", "color": [nan, 0, 0]}]}')
    assert main(["diff-trace", str(broken), str(golden / "ball.px26_22.tree.json")]) == 2
    assert "nan at line 1" in capsys.readouterr().err
    assert main(["diff-trace", str(golden / "ball.px26_22.tree.json"), str(tmp_path / "absent.json")]) == 2
