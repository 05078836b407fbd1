"""docs/submitting.md, the tutorial from handout to grade: its commands run as written, and say what they do.

Every ``sh`` block runs in order, from a folder that holds the repository's
``scenes/``: ``whitted`` commands in this process, ``python`` and the built
example as processes, the ``g++`` line as the session's build of it (the same
command, run once: ``kit_helpers.cpp_programs``). A ``# exit N`` comment is
the expected exit code. Then the page's worked snapshot and ``diff-trace``
output are what the commands wrote, and the submission gets every point of
the cases the examples trace, against the goldens.
"""

from __future__ import annotations

import json
import re
import shlex
import shutil
import subprocess
import sys

from whitted.cli import main

from conftest import ROOT
from kit_helpers import a3_golden, cpp_programs, tutorial_compile_command  # noqa: F401  (fixtures)

PAGE = ROOT / "docs" / "submitting.md"


def _commands():
    """``(command, expected exit code)`` of every line of the page's ``sh`` blocks, in order."""
    text = PAGE.read_text()
    out = []
    for block in re.findall(r"^```sh\n(.*?)^```", text, re.S | re.M):
        for line in block.splitlines():
            command, _, comment = line.partition("#")
            if command.strip():
                expected = re.match(r"\s*exit (\d+)", comment)
                out.append((command.strip(), int(expected.group(1)) if expected else 0))
    return out


def _block_after(text: str, marker: str, fence: str | None) -> str:
    """The first fenced block (``fence`` language) or indented block after ``marker`` in ``text``."""
    rest = text[text.index(marker) + len(marker):]
    if fence is not None:
        return re.search(rf"^```{fence}\n(.*?)^```", rest, re.S | re.M).group(1)
    lines = re.search(r"\n\n((?:    .*\n)+)", rest).group(1).splitlines()
    return "\n".join(line[4:] for line in lines) + "\n"


def test_the_tutorial_runs_as_written_and_its_outputs_are_the_commands(tmp_path, monkeypatch, capsys, cpp_programs, a3_golden):
    example_binary, _ = cpp_programs
    (tmp_path / "scenes").symlink_to(ROOT / "scenes")
    cwd = tmp_path
    outputs = {}
    commands = _commands()
    assert len(commands) >= 8 and commands[0][0].startswith("whitted handout")
    for command, expected in commands:
        argv = shlex.split(command)
        if argv[0] == "cd":
            cwd = cwd / argv[1]
            continue
        if argv[0] == "whitted":
            monkeypatch.chdir(cwd)
            capsys.readouterr()
            code = main(argv[1:])
            outputs[command] = capsys.readouterr().out
        elif argv[0] == "g++":
            assert argv == tutorial_compile_command()
            shutil.copy2(example_binary, cwd / argv[argv.index("-o") + 1])  # built by this very command, once a session
            code = 0
        else:
            program = [sys.executable, *argv[1:]] if argv[0] == "python" else [str(cwd / argv[0]), *argv[1:]]
            proc = subprocess.run(program, cwd=cwd, capture_output=True, text=True, timeout=300)
            code, outputs[command] = proc.returncode, proc.stdout + proc.stderr
        assert code == expected, f"{command}: exit {code}, expected {expected}\n{outputs.get(command, '')}"

    text = PAGE.read_text()
    handout = tmp_path / "a3-handout"
    # The worked snapshot is the file the Python example wrote, byte for byte.
    worked = _block_after(text, "## A worked snapshot", "json")
    assert (handout / "submission" / "depth-2.px40_43.tree.json").read_text() == worked
    # The diff-trace output shown is the command's.
    diff = next(c for c in outputs if c.startswith("whitted diff-trace"))
    assert outputs[diff] == _block_after(text, diff + "\n```", None)
    selfcheck = next(c for c in outputs if c.startswith("whitted selfcheck"))
    shown = [line for line in _block_after(text, selfcheck, None).splitlines() if line.strip() != "..."]
    assert all(line in outputs[selfcheck].splitlines() for line in shown), outputs[selfcheck]
    # The page's Python snippet runs in the handout, with the kit.
    snippet = _block_after(text, "## Reading the JSON scene", "python")
    run = subprocess.run([sys.executable, "-c", snippet], cwd=handout, env={"PYTHONPATH": str(handout / "kit")},
                         capture_output=True, text=True, timeout=60)
    assert run.returncode == 0 and "/World/" in run.stdout, run.stderr
    # Handed in, what the examples traced gets every point.
    from whitted.grader.golden import load_golden
    from whitted.grader.grade import grade_submission
    from whitted.grader.rubric import make_rubric

    golden = load_golden(a3_golden)
    feedback = grade_submission(handout / "submission", golden, make_rubric(golden.rubric))
    scores = {case["case"]: (case["score"], case["points"], [d["code"] for d in case["diagnoses"]]) for case in feedback["cases"]}
    for case in ("one-level", "depth-2"):
        assert scores[case][0] == scores[case][1] and scores[case][2] == [], scores[case]
    assert json.loads((handout / "handin.json").read_text())["cases"][0]["name"] == "one-level"
