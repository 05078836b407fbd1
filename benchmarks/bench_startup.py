"""Start-up benchmark: a whole ``whitted render`` process at 8x6 pixels, side by side with POV-Ray.

Run from the repository root with ``make bench``, or::

    python benchmarks/bench_startup.py --output benchmarks/startup.md [--rounds N]

At 8x6 pixels (48 primary rays) a render is almost all start-up: the
interpreter, the imports, reading the scene, writing a PNG. Each round runs,
one after the other and each in a fresh process:

* ``python -c pass`` and ``python -c "import numpy"`` (the floor under any
  Python program that uses NumPy);
* ``whitted render`` of the showcase compiled to an IR file (``.npz``) and of
  the USD file itself (compiled in the same process);
* POV-Ray 3.7 rendering ``benchmarks/povray/whitted_1980.pov``, a hand
  translation of the same scene, at the same size.

Wall time is measured around each process, CPU time (user + system) from
``wait4``. Rounds are interleaved, so the two sides of a ratio ran seconds
apart under the same load; tables give medians over the rounds, ratios the
median of the per-round ratios with their range. An untimed round runs first
(it writes Python's bytecode caches and fills the page cache).

Then ``python -X importtime`` of both renders (median over a few runs) and,
as a check of the translation, the 160x120 images of both programs compared
code by code. Nothing here asserts anything about time.
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_render import environment  # noqa: E402
from processes import (  # noqa: E402
    ROOT,
    UNSET_IN_CHILDREN,
    child_environment,
    median_of,
    paired_ratios,
    povray_executable,
    povray_version,
    ratio_text,
    run_process,
    whitted_script,
)

SCENE = "scenes/whitted_1980.usda"
POV_SCENE = "benchmarks/povray/whitted_1980.pov"
WIDTH, HEIGHT = 8, 6
CHECK_WIDTH, CHECK_HEIGHT = 160, 120
CPU_GOAL_SECONDS = 0.3  # issue 16: an IR render under 0.3 s of CPU
IMPORT_RUNS = 5
LIBRARIES = ("numpy", "OpenImageIO", "tqdm", "threadpoolctl", "pxr", "colour", "jsonschema")
"""The third-party packages whose import time the profile sums (absent ones are reported absent)."""
TOP_IMPORTS = 15


def povray_command(width: int, height: int, output: Path) -> list[str] | None:
    povray = povray_executable()
    if povray is None:
        return None
    return [
        povray, f"+I{POV_SCENE}", f"+O{output}", f"+W{width}", f"+H{height}",
        "-D", "-V", "-GA", "Output_File_Type=N", "File_Gamma=sRGB",
    ]  # fmt: skip


def commands(ir_path: Path, workdir: Path) -> dict[str, tuple[list[str], dict] | None]:
    """Every measured command by name, with the variables it adds to the environment; None for a missing POV-Ray."""
    whitted = whitted_script()
    size = ["--width", str(WIDTH), "--height", str(HEIGHT), "--quiet"]
    povray = povray_command(WIDTH, HEIGHT, workdir / "povray.png")
    return {
        "python": ([sys.executable, "-c", "pass"], {}),
        "numpy": ([sys.executable, "-c", "import numpy"], {}),
        "numpy_one_thread": ([sys.executable, "-c", "import numpy"], {"OPENBLAS_NUM_THREADS": "1"}),
        "whitted_ir": ([whitted, "render", str(ir_path), *size, "-o", str(workdir / "ir.png")], {}),
        "whitted_usd": ([whitted, "render", SCENE, *size, "-o", str(workdir / "usd.png")], {}),
        "povray": None if povray is None else (povray, {}),
    }


LABELS = {
    "python": "`python -c pass` (the interpreter alone)",
    "numpy": '`python -c "import numpy"`, library defaults',
    "numpy_one_thread": '`python -c "import numpy"`, `OPENBLAS_NUM_THREADS=1` (as the CLI sets it)',
    "whitted_ir": f"`whitted render` of the IR file (.npz), {WIDTH}x{HEIGHT}",
    "whitted_usd": f"`whitted render` of the USD file, {WIDTH}x{HEIGHT}",
    "povray": f"POV-Ray 3.7, {WIDTH}x{HEIGHT}",
}


def measure(cmds: dict, rounds: int, env: dict) -> dict[str, list[dict]]:
    present = {name: (cmd[0], {**env, **cmd[1]}) for name, cmd in cmds.items() if cmd is not None}
    for argv, argv_env in present.values():  # untimed: bytecode caches, page cache, POV-Ray's first start
        run_process(argv, argv_env)
    runs: dict[str, list[dict]] = {name: [] for name in present}
    for index in range(rounds):
        for name, (argv, argv_env) in present.items():
            runs[name].append(run_process(argv, argv_env))
        print(f"round {index + 1}/{rounds}: " + ", ".join(f"{n} {r[-1]['wall']:.2f} s" for n, r in runs.items()), file=sys.stderr)
    return runs


# ---------------------------------------------------------------------------
# python -X importtime
# ---------------------------------------------------------------------------


def parse_importtime(text: str) -> list[dict]:
    """The modules of one ``-X importtime`` report, in its order, with self and cumulative microseconds,
    nesting level and importer (``parent``: the module that imported it, None at top level)."""
    modules: list[dict] = []
    pending: list[dict] = []  # importtime prints a module after everything it imported
    for line in text.splitlines():
        if not line.startswith("import time:") or "self [us]" in line:
            continue
        self_us, cumulative_us, name = line[len("import time:") :].split("|")
        module = name[1:]  # one space after the bar, then two per level of nesting
        entry = {"module": module.strip(), "level": (len(module) - len(module.lstrip(" "))) // 2, "parent": None,
                 "self": int(self_us), "cumulative": int(cumulative_us)}  # fmt: skip
        while pending and pending[-1]["level"] > entry["level"]:
            pending.pop()["parent"] = entry["module"]
        pending.append(entry)
        modules.append(entry)
    return modules


def import_profile(command: list[str], env: dict, runs: int) -> list[dict]:
    """:func:`parse_importtime` of ``runs`` runs of ``command`` (a whitted command line) under
    ``python -X importtime``: the first run's modules, with median times over the runs."""
    reports = []
    for _ in range(runs):
        proc = subprocess.run(
            [sys.executable, "-X", "importtime", "-m", "whitted.cli", *command[1:]],
            capture_output=True, text=True, env=env, cwd=ROOT, check=True,
        )  # fmt: skip
        reports.append({m["module"]: m for m in parse_importtime(proc.stderr)})
    profile = []
    for module in reports[0].values():
        seen = [r[module["module"]] for r in reports if module["module"] in r]
        profile.append({**module, **{key: statistics.median(m[key] for m in seen) for key in ("self", "cumulative")}})
    return profile


# ---------------------------------------------------------------------------
# The translation check: the same picture?
# ---------------------------------------------------------------------------


def package_times(profile: list[dict], packages) -> dict[str, float]:
    """Microseconds each package's imports took: its outermost entries' cumulative times (lazy ones too)."""
    by_name = {p["module"]: p for p in profile}
    top = lambda name: name.split(".")[0]  # noqa: E731
    times = {}
    for package in packages:
        times[package] = sum(
            p["cumulative"]
            for p in profile
            if top(p["module"]) == package and (p["parent"] is None or top(by_name[p["parent"]]["module"]) != package)
        )
    return times


def compare_images(ir_path: Path, workdir: Path, env: dict) -> dict | None:
    """POV-Ray's 160x120 image against whitted's, with whitted's shadow rule as is and as POV-Ray's."""
    pov = povray_command(CHECK_WIDTH, CHECK_HEIGHT, workdir / "check_povray.png")
    if pov is None:
        return None
    import numpy as np

    from whitted.core.image_io import read_image

    subprocess.run(pov, check=True, env=env, cwd=ROOT, capture_output=True)
    reference = np.round(read_image(workdir / "check_povray.png")[0][..., :3] * 255)
    result = {}
    for rule in ("opaque", "transmissive"):
        path = workdir / f"check_whitted_{rule}.png"
        size = ["--width", str(CHECK_WIDTH), "--height", str(CHECK_HEIGHT)]
        subprocess.run(
            [whitted_script(), "render", str(ir_path), *size, "--shadow-rule", rule, "--quiet", "-o", str(path)],
            check=True, env=env, cwd=ROOT, capture_output=True,
        )  # fmt: skip
        difference = np.abs(np.round(read_image(path)[0] * 255) - reference).max(axis=2)
        result[rule] = {
            "max_code": int(difference.max()),
            "share_differing": float((difference > 0).mean()),
            "share_over_8": float((difference > 8).mean()),
        }
    return result


# ---------------------------------------------------------------------------
# Report
# ---------------------------------------------------------------------------


def ratio_cell(runs: dict, numerator: str, denominator: str, key: str = "wall") -> str:
    return ratio_text(paired_ratios(runs[numerator], runs[denominator], key))


def report(runs: dict, profiles: tuple[list[dict], list[dict]], check: dict | None, env: dict, rounds: int, unset: list[str]) -> str:
    """The Markdown report; ``profiles`` are the import profiles of the IR and of the USD render."""
    profile, usd_profile = profiles
    lines: list[str] = []
    add = lines.append
    add("# Start-up benchmark")
    add("")
    add(f"Produced by `make bench` (`benchmarks/bench_startup.py`) on {env['date']}.")
    add("")
    add(f"- CPUs: {env['cpus']} ({env['usable_cpus']} usable by this process)" + (f", {env['cpu_model']}" if env["cpu_model"] else ""))
    add(f"- Python {env['python']}, NumPy {env['numpy']}, {env['platform']}")
    if env["commit"]:
        add(f"- Source: commit {env['commit']}")
    povray = povray_executable()
    add(f"- POV-Ray: {povray_version() if povray else 'not installed (Debian package povray; `make bench` installs it when run as root)'}")
    add(f"- Scene: `{SCENE}` (POV-Ray: `{POV_SCENE}`), {WIDTH}x{HEIGHT} pixels, max depth 5, 1 spp")
    add(f"- {rounds} interleaved rounds after an untimed one; each command a fresh process; medians over the rounds.")
    if unset:
        add(f"- Set here and unset for the measured processes (see `benchmarks/README.md`): {', '.join(f'`{name}`' for name in unset)}.")
    add("")
    add("Ratios were measured side by side in this run and are the figures to quote; absolute times depend on the")
    add("machine and its load. A ratio cell reads **median** (lowest-highest of the per-round ratios).")
    add("")
    add("## Whole process")
    add("")
    add("| command | wall s | CPU s | user s | sys s | other load CPU s |")
    add("|---|---:|---:|---:|---:|---:|")
    for name, name_runs in runs.items():
        other = [r["other"] for r in name_runs if r["other"] is not None]
        other_cell = f"{statistics.median(other):.2f}" if other else "-"
        add(
            f"| {LABELS[name]} | {median_of(name_runs, 'wall'):.3f} | {median_of(name_runs, 'cpu'):.3f} | "
            f"{median_of(name_runs, 'user'):.3f} | {median_of(name_runs, 'sys'):.3f} | {other_cell} |"
        )
    add("")
    add("'Other load' is the CPU time the rest of the machine used while the command ran: rounds with much of it are noisy.")
    add("")
    add("## Ratios and goals")
    add("")
    ir_cpu = median_of(runs["whitted_ir"], "cpu")
    add("| comparison | wall time ratio | CPU time ratio |")
    add("|---|---|---|")
    if "povray" in runs:
        add(f"| whitted, IR file / POV-Ray | {ratio_cell(runs, 'whitted_ir', 'povray')} | {ratio_cell(runs, 'whitted_ir', 'povray', 'cpu')} |")
        add(f"| whitted, USD file / POV-Ray | {ratio_cell(runs, 'whitted_usd', 'povray')} | {ratio_cell(runs, 'whitted_usd', 'povray', 'cpu')} |")
    add(f"| whitted, USD file / IR file | {ratio_cell(runs, 'whitted_usd', 'whitted_ir')} | {ratio_cell(runs, 'whitted_usd', 'whitted_ir', 'cpu')} |")
    add(f"| whitted, IR file / `import numpy` with one BLAS thread | {ratio_cell(runs, 'whitted_ir', 'numpy_one_thread')} | {ratio_cell(runs, 'whitted_ir', 'numpy_one_thread', 'cpu')} |")
    add(f"| `import numpy`: library defaults / one BLAS thread | {ratio_cell(runs, 'numpy', 'numpy_one_thread')} | {ratio_cell(runs, 'numpy', 'numpy_one_thread', 'cpu')} |")
    add("")
    if "povray" in runs:
        ratios = [a["wall"] / b["wall"] for a, b in zip(runs["whitted_ir"], runs["povray"])]
        usd = [a["wall"] / b["wall"] for a, b in zip(runs["whitted_usd"], runs["povray"])]
        add(f"- Whole-process wall time at or below POV-Ray's: IR file **{'yes' if statistics.median(ratios) <= 1 else 'no'}**, "
            f"USD file **{'yes' if statistics.median(usd) <= 1 else 'no'}** (median of the paired ratios).")  # fmt: skip
        add(
            f"- POV-Ray's wall time is mostly waiting: its CPU time is {median_of(runs['povray'], 'cpu'):.3f} s of "
            f"{median_of(runs['povray'], 'wall'):.3f} s (see `benchmarks/README.md`)."
        )
    add(f"- CPU time of the IR render under {CPU_GOAL_SECONDS} s: **{'yes' if ir_cpu < CPU_GOAL_SECONDS else 'no'}** ({ir_cpu:.3f} s).")
    add("")
    add(f"## `python -X importtime` (median of {IMPORT_RUNS} runs each)")
    add("")
    add("Import time by package, in ms (share of all imports), for the two renders:")
    add("")
    add("| package | render of the IR file | render of the USD file |")
    add("|---|---:|---:|")
    columns = []
    for prof in (profile, usd_profile):
        total = sum(p["self"] for p in prof)
        own = sum(p["self"] for p in prof if p["module"].split(".")[0] == "whitted")
        libraries = package_times(prof, LIBRARIES)
        rest = total - own - sum(libraries.values())
        columns.append({**libraries, "whitted's own modules (self times)": own, "the rest (Python's standard library)": rest, "all imports": total})
    for name in columns[0]:
        cells = [f"{c[name] / 1000:.1f} ({c[name] / c['all imports']:.0%})" if c[name] else "not imported" for c in columns]
        add(f"| {name if ' ' in name else f'`{name}`'} | {cells[0]} | {cells[1]} |")
    add("")
    roots = sorted((p for p in profile if p["level"] == 0), key=lambda p: -p["cumulative"])
    add("The IR render in detail. Top-level imports (what the interpreter, the CLI and its commands import")
    add("directly; a module's cumulative time includes what it imported first, such as NumPy), largest first:")
    add("")
    add("| module (imported at top level) | cumulative ms | self ms |")
    add("|---|---:|---:|")
    for p in roots[:TOP_IMPORTS]:
        add(f"| `{p['module']}` | {p['cumulative'] / 1000:.1f} | {p['self'] / 1000:.1f} |")
    add("")
    add("The modules with the largest self times, at any depth:")
    add("")
    add("| module | self ms | cumulative ms |")
    add("|---|---:|---:|")
    for p in sorted(profile, key=lambda p: -p["self"])[:TOP_IMPORTS]:
        add(f"| `{p['module']}` | {p['self'] / 1000:.1f} | {p['cumulative'] / 1000:.1f} |")
    add("")
    add("## The translation: the same picture?")
    add("")
    if check is None:
        add("POV-Ray is not installed: not checked.")
    else:
        add(f"POV-Ray's {CHECK_WIDTH}x{CHECK_HEIGHT} image against whitted's, 8-bit sRGB codes, largest channel difference per pixel:")
        add("")
        add("| whitted's shadow rule | largest difference (codes) | pixels differing | pixels off by more than 8 codes |")
        add("|---|---:|---:|---:|")
        for rule, c in check.items():
            name = f"`{rule}`" + (" (the scene's)" if rule == "opaque" else " (`--shadow-rule`, POV-Ray's)")
            add(f"| {name} | {c['max_code']} | {c['share_differing']:.2%} | {c['share_over_8']:.2%} |")
        add("")
        add("POV-Ray lets light through transparent objects in shadow rays (kt at each surface), as whitted's")
        add("`transmissive` rule does; the showcase uses the `opaque` rule, so with it the glass sphere's shadows differ.")
    add("")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--output", help="markdown file to write (default: print to stdout)")
    parser.add_argument("--rounds", type=int, default=15, help="interleaved rounds (default 15)")
    args = parser.parse_args(argv)
    if args.rounds < 1:
        parser.error("--rounds must be >= 1")
    env = child_environment()
    with tempfile.TemporaryDirectory(prefix="whitted-startup-") as folder:
        workdir = Path(folder)
        ir_path = workdir / "whitted_1980.npz"
        subprocess.run([whitted_script(), "compile", SCENE, "-o", str(ir_path)], check=True, env=env, cwd=ROOT, capture_output=True)
        cmds = commands(ir_path, workdir)
        if cmds["povray"] is None:
            print("POV-Ray is not installed: measuring whitted alone (Debian package povray)", file=sys.stderr)
        runs = measure(cmds, args.rounds, env)
        profile = import_profile(cmds["whitted_ir"][0], env, IMPORT_RUNS)
        usd_profile = import_profile(cmds["whitted_usd"][0], env, IMPORT_RUNS)
        check = compare_images(ir_path, workdir, env)
    text = report(runs, (profile, usd_profile), check, environment(), args.rounds, [v for v in UNSET_IN_CHILDREN if v in os.environ])
    if args.output:
        Path(args.output).write_text(text, encoding="utf-8")
        print(f"wrote {args.output}", file=sys.stderr)
    else:
        print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
