"""whitted against POV-Ray 3.7 on the same scenes: the showcase, a sphere-count series and a mesh.

Run from the repository root with ``make bench``, or::

    python benchmarks/bench_peer.py [--rounds N] [--timeout S] [--quick] [--output benchmarks/peer.md]

Every workload is rendered by fresh ``whitted render`` processes (1 sample
per pixel, the same depth), with each of whitted's engines (``--engine numpy``,
the NumPy wavefront, and ``--engine compiled``, the same bytes in C++), and by
a fresh ``povray`` process with 1 and with 2 render threads (``+WT1``,
``+WT2``, no anti-aliasing). The workloads:

* the showcase ``scenes/whitted_1980.usda`` against its hand translation
  ``benchmarks/povray/whitted_1980.pov``: 640x480 with one worker (float64
  with both engines, float32 compiled), and 1280x960 (depth 5) with
  ``--workers 2`` (both engines) and ``--workers 1`` (compiled). whitted renders
  it with the ``transmissive`` shadow rule, POV-Ray's, so that both compute
  the same picture;
* the sphere-count series (``benchmarks/sphere_scenes.py``): 10 to 100,000
  diffuse spheres at 320x240, depth 1, the same seeded layout written as USD
  for whitted and as an include file of ``benchmarks/povray/spheres.pov``.
  whitted renders the USD file (compiled in the process) and the IR file
  compiled from it beforehand (``whitted compile``; the render alone);
* the mesh scene ``scenes/mesh_teapot.usda`` at 640x480, depth 3, exported for
  POV-Ray by ``benchmarks/povray_export.py`` (mesh2), as the USD file and as
  its IR file. When the scene is not in the tree its rows are skipped, and the
  output says so.

Generated scenes and images go to a temporary folder. Rounds are
interleaved: each round runs every command of every workload once, so the two
sides of a ratio ran seconds apart under the same load. Wall time is taken
around each process, CPU time from ``wait4`` (``benchmarks/processes.py``).
Tables give medians over the rounds and ratios the median of the per-round
ratios with their range. A whitted render that runs past ``--timeout`` is
killed and reported as timed out; a workload whose whitted render took more
than :data:`LONG_SECONDS` (or timed out) is measured in the first round only.
The images of the last round are compared code by code (the check of each
translation); where the mesh scene's whitted render timed out, both programs
render it at :data:`CHECK_SIZE` for the check. Larger sphere counts than one
that timed out are not run. Nothing here asserts anything about time.

Writes ``benchmarks/peer.csv`` (every run), the section ``peer`` of
``docs/performance.md`` and ``docs/images/peer_scaling.png``.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import os
import re
import statistics
import sys
import tempfile
from pathlib import Path
from typing import NamedTuple

sys.path.insert(0, str(Path(__file__).resolve().parent))
import povray_export  # noqa: E402
import sphere_scenes  # noqa: E402
from bench_render import environment  # noqa: E402
from processes import (  # noqa: E402
    ROOT,
    TimedOut,
    child_environment,
    median_of,
    paired_ratios,
    povray_executable,
    povray_version,
    ratio_text,
    run_process,
    whitted_script,
)

SHOWCASE = "scenes/whitted_1980.usda"
SHOWCASE_POV = "benchmarks/povray/whitted_1980.pov"
SPHERES_POV = "benchmarks/povray/spheres.pov"
USD_SCENE_POV = "benchmarks/povray/usd_scene.pov"
MESH_SCENE = "scenes/mesh_teapot.usda"
SPHERE_COUNTS = (10, 100, 1_000, 10_000, 100_000)
QUICK_SPHERE_COUNTS = (10, 100)
LONG_SECONDS = 30.0
"""A workload whose whitted render takes longer than this is measured in the first round only."""
CHECK_SIZE = (80, 60)
"""The size of the mesh scene's image check when its full-size whitted render timed out (brute force today)."""
CODE_TOLERANCE = 4
"""The image check counts pixels whose largest channel differs by more than this many 8-bit codes."""

CSV_PATH = "benchmarks/peer.csv"
PAGE_PATH = "docs/performance.md"
PLOT_PATH = "docs/images/peer_scaling.png"
SECTION = "peer"

GOALS = {
    "showcase_large": ("showcase 1280x960, depth 5: whitted `--workers 2` at or below POV-Ray with 2 threads (stretch: half)",
                       "showcase_large", "workers_2", "povray_2", 1.0),
    "showcase_small": ("showcase 640x480, depth 5: whitted with one worker at or below POV-Ray with 1 thread",
                       "showcase_small", "", "povray_1", 1.0),
    "spheres_10000": ("10,000 spheres, the render (IR file): at or below POV-Ray with 1 thread", "spheres_10000", "ir", "povray_1", 1.0),
    "spheres_100000": ("100,000 spheres, the render (IR file): at or below POV-Ray with 1 thread", "spheres_100000", "ir", "povray_1", 1.0),
    "mesh": ("mesh (102,080 triangles), the render (IR file): at or below POV-Ray with 1 thread", "mesh", "ir", "povray_1", 1.0),
}
"""Goal -> (what, workload, the whitted command's key after its engine, POV-Ray's command, the largest ratio)."""

ENGINES = ("numpy", "compiled")


@dataclasses.dataclass
class Command:
    """One measured command of a workload: ``key`` names it in the CSV, ``label`` in the tables."""

    key: str
    label: str
    argv: list[str]
    image: Path
    program: str  # "whitted" or "povray"
    threads: int = 1  # POV-Ray's render threads, whitted's worker processes


@dataclasses.dataclass
class Workload:
    """A scene at one size for both programs; ``primitives`` says what it holds (for the tables)."""

    key: str
    label: str
    width: int
    height: int
    depth: int
    primitives: str
    commands: list[Command]
    spheres: int | None = None  # the sphere-count series
    known_differences: str = ""
    runs: dict[str, list[dict]] = dataclasses.field(default_factory=dict)
    timed_out: dict[str, float] = dataclasses.field(default_factory=dict)  # command key -> limit
    not_run: dict[str, str] = dataclasses.field(default_factory=dict)  # command key -> why
    long: bool = False
    check_size: tuple[int, int] | None = None  # where the full-size whitted render timed out, check the pictures at this size


def _log(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


# ---------------------------------------------------------------------------
# Commands
# ---------------------------------------------------------------------------


def whitted_command(key, label, scene, size, depth, image, *extra, threads=1, engine="compiled") -> Command:
    width, height = size
    argv = [whitted_script(), "render", str(scene), "--width", str(width), "--height", str(height),
            "--depth", str(depth), "--spp", "1", "--workers", str(threads), "--engine", engine, "--quiet", "-o", str(image), *extra]  # fmt: skip
    return Command(f"whitted_{engine}" + (f"_{key}" if key else ""), f"whitted {ENGINE_LABELS[engine]}" + (f", {label}" if label else ""),
                   argv, image, "whitted", threads)  # fmt: skip


ENGINE_LABELS = {"numpy": "NumPy", "compiled": "compiled"}


def compiled_ir(scene, folder: Path) -> Path:
    """The IR file of ``scene`` (``whitted compile``, before any measurement): the render alone, without USD."""
    import subprocess

    path = folder / (Path(scene).stem + ".npz")
    subprocess.run([whitted_script(), "compile", str(scene), "-o", str(path)], check=True, cwd=ROOT, capture_output=True)
    return path


def povray_command(key, label, template, size, image, threads, library: Path | None = None) -> Command | None:
    povray = povray_executable()
    if povray is None:
        return None
    width, height = size
    argv = [povray, f"+I{template}", f"+O{image}", f"+W{width}", f"+H{height}", f"+WT{threads}", "-A",
            "-D", "-V", "-GA", "Output_File_Type=N", "File_Gamma=sRGB"]  # fmt: skip
    if library is not None:
        argv.insert(2, f"+L{library}")
    return Command(key, label, argv, image, "povray", threads)


def povray_pair(template, size, folder: Path, library: Path | None = None) -> list[Command]:
    """POV-Ray with 1 and with 2 render threads (none when POV-Ray is missing)."""
    pair = [povray_command(f"povray_{n}", f"POV-Ray, {n} thread{'s' if n > 1 else ''}", template, size,
                           folder / f"povray_{n}.png", n, library) for n in (1, 2)]  # fmt: skip
    return [c for c in pair if c is not None]


def showcase_workloads(workdir: Path, quick: bool) -> list[Workload]:
    small, large = ((160, 120), (320, 240)) if quick else ((640, 480), (1280, 960))
    rule = ("--shadow-rule", "transmissive")  # POV-Ray's shadows through glass: the same picture
    known = ("none with the transmissive shadow rule, POV-Ray's; with the scene's opaque rule the glass sphere's shadows"
             " differ (`benchmarks/startup.md`)")
    workloads = []
    for key, size, variants in (
        ("showcase_small", small, [("numpy", "", "", ()), ("compiled", "", "", ()),
                                   ("compiled", "float32", "float32", ("--precision", "float32"))]),
        ("showcase_large", large, [("numpy", "workers_2", "`--workers 2`", ()), ("compiled", "workers_1", "`--workers 1`", ()),
                                   ("compiled", "workers_2", "`--workers 2`", ())]),
    ):  # fmt: skip
        folder = workdir / key
        folder.mkdir()
        commands = [
            whitted_command(k, label, SHOWCASE, size, 5, folder / f"{engine}_{k or 'one'}.png", *rule, *extra,
                            threads=2 if k.endswith("_2") else 1, engine=engine)  # fmt: skip
            for engine, k, label, extra in variants
        ]
        commands += povray_pair(SHOWCASE_POV, size, folder)
        workloads.append(Workload(key, "showcase", *size, 5, "2 spheres, 64 tiles, 2 lights", commands,
                                  known_differences=known))  # fmt: skip
    return workloads


def sphere_workloads(workdir: Path, counts, size) -> list[Workload]:
    workloads = []
    for count in counts:
        folder = workdir / f"spheres_{count}"
        folder.mkdir()
        layout = sphere_scenes.sphere_layout(count)
        scene = sphere_scenes.write_usd(layout, folder / "spheres.usdc", width=size[0], height=size[1], max_depth=1)
        sphere_scenes.write_povray_data(layout, folder / "spheres_data.inc", max_depth=1)
        ir = compiled_ir(scene, folder)
        commands = [whitted_command(key, label, path, size, 1, folder / f"whitted_{engine}_{key or 'usd'}.png", engine=engine)
                    for key, label, path in (("", "USD file", scene), ("ir", "IR file", ir)) for engine in ENGINES]  # fmt: skip
        commands += povray_pair(SPHERES_POV, size, folder, library=folder)
        workloads.append(Workload(f"spheres_{count}", f"{count:,} spheres", *size, 1, f"{count:,} spheres, 1 light", commands,
                                  spheres=count, known_differences="none: the same model (diffuse, one point light, no falloff)"))  # fmt: skip
    return workloads


def mesh_workload(workdir: Path, size) -> Workload | None:
    if not (ROOT / MESH_SCENE).is_file():
        return None
    folder = workdir / "mesh"
    folder.mkdir()
    counts = povray_export.export_stage(ROOT / MESH_SCENE, folder / "usd_scene_data.inc", max_depth=3)
    ir = compiled_ir(ROOT / MESH_SCENE, folder)
    commands = [whitted_command(key, label, path, size, 3, folder / f"whitted_{engine}_{key or 'usd'}.png", engine=engine)
                for key, label, path in (("", "USD file", MESH_SCENE), ("ir", "IR file", ir)) for engine in ENGINES]  # fmt: skip
    commands += povray_pair(USD_SCENE_POV, size, folder, library=folder)
    what = f"{counts['triangles']:,} triangles in {counts['meshes']} mesh(es), {counts['planes'] + counts['spheres']} other, {counts['lights']} light(s)"
    known = "none expected: POV-Ray's mesh2 interpolates the authored normals across each triangle, as whitted does"
    return Workload("mesh", f"mesh `{MESH_SCENE}`", *size, 3, what, commands, known_differences=known, check_size=CHECK_SIZE)


# ---------------------------------------------------------------------------
# Measurement
# ---------------------------------------------------------------------------


def warm_up(workdir: Path, env: dict) -> None:
    """One tiny untimed render by each program: bytecode caches, the page cache, POV-Ray's first start."""
    commands = [whitted_command("warm", "", SHOWCASE, (8, 6), 5, workdir / f"warm_{engine}.png", engine=engine) for engine in ENGINES]
    commands += povray_pair(SHOWCASE_POV, (8, 6), workdir)
    for command in commands:
        run_process(command.argv, env)


def measure(workloads: list[Workload], rounds: int, timeout: float, env: dict) -> None:
    """Fill each workload's ``runs``: ``rounds`` interleaved rounds (the first only for long workloads)."""
    for index in range(rounds):
        for workload in workloads:
            if index > 0 and workload.long:
                continue
            for command in workload.commands:
                if command.key in workload.timed_out or command.key in workload.not_run:
                    continue
                smaller = [w for w in workloads if w.spheres and workload.spheres and w.spheres < workload.spheres and command.key in w.timed_out]
                if smaller:  # the time grows with the count: a larger one would time out too
                    workload.not_run[command.key] = f"not run: {smaller[0].spheres:,} spheres timed out"
                    workload.long = True
                    _log(f"round {index + 1}/{rounds}: {workload.label}, {command.label}: {workload.not_run[command.key]}")
                    continue
                limit = timeout if command.program == "whitted" else None
                try:
                    run = run_process(command.argv, env, timeout=limit)
                except TimedOut:
                    workload.timed_out[command.key] = timeout
                    workload.long = True
                    _log(f"round {index + 1}/{rounds}: {workload.label}, {command.label}: timed out after {timeout:g} s")
                    continue
                workload.runs.setdefault(command.key, []).append(run)
                if command.program == "whitted" and run["wall"] > LONG_SECONDS:
                    workload.long = True
                _log(f"round {index + 1}/{rounds}: {workload.label}, {command.label}: {run['wall']:.2f} s wall, {run['cpu']:.2f} s CPU")


def _resized(command: Command, size: tuple[int, int], image: Path) -> list[str]:
    """``command``'s argv at another image size, writing ``image``."""
    argv = list(command.argv)
    if command.program == "whitted":
        argv[argv.index("--width") + 1], argv[argv.index("--height") + 1] = map(str, size)
        argv[argv.index("-o") + 1] = str(image)
        return argv
    replace = {r"\+W\d+": f"+W{size[0]}", r"\+H\d+": f"+H{size[1]}", r"\+O.*": f"+O{image}"}  # not +WT: the threads
    return [next((new for pattern, new in replace.items() if re.fullmatch(pattern, a)), a) for a in argv]


def small_check(workload: Workload, whitted: Command, povray: Command, env: dict, timeout: float) -> dict | None:
    """The pictures of both programs at ``workload.check_size``, compared; None if whitted times out there too."""
    folder = whitted.image.parent
    images = folder / "check_whitted.png", folder / "check_povray.png"
    _log(f"{workload.label}: checking the pictures at {workload.check_size[0]}x{workload.check_size[1]}")
    try:
        run_process(_resized(whitted, workload.check_size, images[0]), env, timeout=timeout)
    except TimedOut:
        return None
    run_process(_resized(povray, workload.check_size, images[1]), env)
    check = compare_images(*images)
    return None if check is None else {**check, "size": workload.check_size}


def compare_images(whitted_png: Path, povray_png: Path) -> dict | None:
    """The two 8-bit images code by code: largest and mean absolute difference, share of pixels off by more than
    :data:`CODE_TOLERANCE` codes in some channel. None when either image is missing (a render timed out)."""
    if not whitted_png.is_file() or not povray_png.is_file():
        return None
    import numpy as np

    from whitted.core.image_io import read_image

    ours = np.round(read_image(whitted_png)[0][..., :3] * 255)
    theirs = np.round(read_image(povray_png)[0][..., :3] * 255)
    difference = np.abs(ours - theirs)
    largest = difference.max(axis=2)
    return {
        "max_code": int(largest.max()),
        "mean_code": float(difference.mean()),
        "share_differing": float((largest > 0).mean()),
        "share_over": float((largest > CODE_TOLERANCE).mean()),
    }


# ---------------------------------------------------------------------------
# Results
# ---------------------------------------------------------------------------


def median_wall(workload: Workload, key: str) -> float | None:
    runs = workload.runs.get(key)
    return median_of(runs, "wall") if runs else None


class Ratio(NamedTuple):
    """A table cell and its number: the median ratio, or (``lower_bound``) the least it can be, for a timed-out render."""

    text: str
    value: float | None = None
    lower_bound: bool = False


def ratio(workload: Workload, key: str, povray_key: str, field: str = "wall") -> Ratio:
    """``key`` over ``povray_key`` in wall (or CPU) time; a timed-out whitted render gives a lower bound
    of the wall time ratio, its limit over POV-Ray's median."""
    if povray_key not in workload.runs:
        return Ratio("-")
    if key in workload.timed_out:
        if field != "wall":
            return Ratio("-")
        bound = workload.timed_out[key] / median_wall(workload, povray_key)
        return Ratio(f"> {bound:.1f} (timed out)", bound, lower_bound=True)
    if key not in workload.runs:
        return Ratio("-")
    ratios = paired_ratios(workload.runs[key], workload.runs[povray_key], field)
    return Ratio(ratio_text(ratios), statistics.median(ratios))


def time_cell(workload: Workload, key: str, field: str = "wall") -> str:
    if key in workload.not_run:
        return workload.not_run[key]
    if key in workload.timed_out:
        return f"timed out after {workload.timed_out[key]:g} s"
    runs = workload.runs.get(key)
    return f"{median_of(runs, field):.2f}" if runs else "-"


def goals(workloads: dict[str, Workload], quick: bool) -> list[tuple[str, str, str, str]]:
    """(goal, compiled engine measured, met, NumPy engine measured) rows; a goal whose workload did not run reads 'not measured'."""
    rows = []
    for what, key, suffix, povray_key, limit in GOALS.values():
        workload = workloads.get(key)
        if workload is None:
            rows.append((what, "not measured" + (" (`--quick`)" if quick else ""), "-", ""))
            continue
        measured = {}
        for engine in ENGINES:
            command = f"whitted_{engine}" + (f"_{suffix}" if suffix else "")
            r = ratio(workload, command, povray_key)
            measured[engine] = (r, f"{r.text}{_cpu_note(workload, command, povray_key, quick)}" if r.value is not None else r.text)
        compiled, numpy = measured["compiled"], measured["numpy"]
        met = _met(compiled[0], limit)
        if key == "showcase_large" and compiled[0].value is not None and not compiled[0].lower_bound:
            met += " (stretch, half: " + ("**met**" if compiled[0].value <= limit / 2 else "**not met**") + ")"
        rows.append((what, compiled[1], met, numpy[1]))
    return rows


def _cpu_note(workload: Workload, key: str, povray_key: str, quick: bool) -> str:
    """The CPU time ratio after a goal's wall time ratio, and the image size under ``--quick`` (not the goal's)."""
    cpu = ratio(workload, key, povray_key, "cpu")
    note = "" if cpu.value is None else f"; CPU time {cpu.text}"
    return note + (f" (at {workload.width}x{workload.height}, `--quick`)" if quick else "")


def _met(measured: Ratio, limit: float) -> str:
    if measured.value is None:
        return "-"
    if measured.lower_bound:  # timed out: known only when even the bound is past the limit
        return "**not met**" if measured.value > limit else "unknown (timed out)"
    return "**met**" if measured.value <= limit else "**not met**"


def write_csv(workloads: list[Workload], path: Path) -> None:
    from whitted.core.files import atomic_path

    columns = ["workload", "command", "program", "threads", "width", "height", "depth", "spheres", "round",
               "wall_s", "cpu_s", "user_s", "sys_s", "other_load_cpu_s", "timed_out_after_s", "note"]  # fmt: skip
    with atomic_path(path) as tmp, open(tmp, "w", newline="", encoding="utf-8") as out:
        writer = csv.writer(out)
        writer.writerow(columns)
        for w in workloads:
            for c in w.commands:
                common = [w.key, c.key, c.program, c.threads, w.width, w.height, w.depth, w.spheres or ""]
                for index, run in enumerate(w.runs.get(c.key, []), 1):
                    other = "" if run["other"] is None else f"{run['other']:.3f}"
                    writer.writerow(common + [index, f"{run['wall']:.4f}", f"{run['cpu']:.4f}", f"{run['user']:.4f}", f"{run['sys']:.4f}", other, "", ""])
                if c.key in w.timed_out:
                    writer.writerow(common + [len(w.runs.get(c.key, [])) + 1, "", "", "", "", "", f"{w.timed_out[c.key]:g}", "killed"])
                if c.key in w.not_run:
                    writer.writerow(common + ["", "", "", "", "", "", "", w.not_run[c.key]])


def write_plot(workloads: list[Workload], path: Path, timeout: float) -> None:
    """Log-log wall time against sphere count for both programs; the mesh in a panel of its own."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    from whitted.core.files import atomic_path

    series = [w for w in workloads if w.spheres]
    mesh = next((w for w in workloads if w.key == "mesh"), None)
    figure, (left, right) = plt.subplots(1, 2, figsize=(10, 4.2), gridspec_kw={"width_ratios": [2.2, 1]})
    styles = {"whitted_numpy": ("whitted NumPy, USD file", "C0", "o"), "whitted_compiled": ("whitted compiled, USD file", "C3", "D"),
              "whitted_compiled_ir": ("whitted compiled, IR file", "C4", "v"),
              "povray_1": ("POV-Ray, 1 thread", "C1", "s"), "povray_2": ("POV-Ray, 2 threads", "C2", "^")}  # fmt: skip
    for key, (label, colour, marker) in styles.items():
        done = [(w.spheres, median_wall(w, key)) for w in series if key in w.runs]
        if done:
            left.plot(*zip(*done), marker=marker, color=colour, label=label)
        cut = [(w.spheres, w.timed_out[key]) for w in series if key in w.timed_out]
        if cut:
            left.plot(*zip(*cut), marker=marker, color=colour, linestyle="none", fillstyle="none", markersize=10,
                      label=f"{label}: timed out (at least {timeout:g} s)")  # fmt: skip
    left.set_xscale("log")
    left.set_yscale("log")
    left.yaxis.set_major_locator(matplotlib.ticker.LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    left.yaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
    left.yaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    left.set_xlabel("spheres")
    left.set_ylabel("wall time of the whole process, s")
    size = f"{series[0].width}x{series[0].height}, depth 1" if series else ""
    left.set_title(f"Sphere-count series ({size})")
    left.grid(True, which="both", alpha=0.3)
    if series:
        left.legend(fontsize=8)
    else:
        left.text(0.5, 0.5, "sphere-count series not measured", transform=left.transAxes, ha="center", va="center")
    if mesh is not None:
        bars = [(styles[k][0], median_wall(mesh, k) or mesh.timed_out.get(k), styles[k][1]) for k in styles if k in mesh.runs or k in mesh.timed_out]
        right.bar([b[0].replace(", ", "\n") for b in bars], [b[1] for b in bars], color=[b[2] for b in bars])
        right.set_yscale("log")
        right.set_title(f"Mesh scene ({mesh.width}x{mesh.height}, depth {mesh.depth})", fontsize=10)
        right.set_ylabel("wall time, s")
        right.text(0.5, 0.97, mesh.primitives.split(" in ")[0], transform=right.transAxes, ha="center", va="top", fontsize=8)
    else:
        right.axis("off")
        right.text(0.5, 0.5, f"mesh scene not measured:\n{MESH_SCENE}\nis not in the tree", ha="center", va="center", fontsize=9)
    figure.tight_layout()
    with atomic_path(path) as tmp:
        figure.savefig(tmp, dpi=110, format="png")
    plt.close(figure)


def report(workloads: list[Workload], checks: dict, env: dict, args, loads: tuple, skipped: list[str]) -> str:
    by_key = {w.key: w for w in workloads}
    povray = povray_executable()
    lines: list[str] = []
    add = lines.append
    add("## whitted against POV-Ray")
    add("")
    add(f"Generated by `make bench` (`benchmarks/bench_peer.py{' --quick' if args.quick else ''}`) on {env['date']}"
        + (f", commit {env['commit']}" if env["commit"] else "") + ".")  # fmt: skip
    add(f"{env['cpus']} CPUs ({env['cpu_model'] or 'unknown model'}), Python {env['python']}, NumPy {env['numpy']}; "
        f"POV-Ray {povray_version() if povray else 'not installed: whitted measured alone (Debian package povray; `make bench` installs it when run as root)'}.")  # fmt: skip
    add(f"Load average (1 min) {loads[0]:.2f} at the start and {loads[1]:.2f} at the end; the machine may be shared, so quote the ratios.")
    add("")
    add(f"Each command is a fresh process (the whole `whitted render` or `povray`: start-up, reading the scene, rendering,"
        f" writing a PNG), 1 sample per pixel; {args.rounds} interleaved rounds, medians over the rounds. A ratio cell reads"
        f" **median** (lowest-highest of the per-round ratios) of whitted's wall time over POV-Ray's. A whitted render"
        f" longer than {LONG_SECONDS:g} s ran in the first round only; one longer than {args.timeout:g} s was killed."
        f" whitted renders the showcase with the `transmissive` shadow rule (POV-Ray's), so both compute the same picture."
        f" Scenes, CSV of every run: `benchmarks/peer.csv`; how it works: `benchmarks/README.md`.")  # fmt: skip
    for note in skipped:
        add("")
        add(f"**{note}**")
    add("")
    add("### Goals")
    add("")
    add("Met or not by the wall time ratio (median of the rounds); the CPU time ratio is given beside it.")
    add("")
    add("| goal | compiled engine: whitted / POV-Ray | | NumPy engine: whitted / POV-Ray |")
    add("|---|---|---|---|")
    for goal, measured, met, numpy in goals(by_key, args.quick):
        add(f"| {goal} | {measured} | {met} | {numpy} |")
    add("")
    add("### Every workload")
    add("")
    add("Wall time ratios, and the CPU time ratio against POV-Ray with 1 thread: CPU time (user + system, all threads")
    add("and worker processes) counts only work, so it depends less on the machine's load than wall time; POV-Ray's")
    add("wall time includes about 0.65 s of waiting between its front end and its render threads (`benchmarks/README.md`).")
    add("")
    add("| workload | what | command | wall s | CPU s | whitted / POV-Ray 1 thread | whitted / POV-Ray 2 threads | CPU: whitted / POV-Ray 1 thread |")
    add("|---|---|---|---:|---:|---|---|---|")
    for w in workloads:
        for c in w.commands:
            cells = [ratio(w, c.key, "povray_1").text, ratio(w, c.key, "povray_2").text, ratio(w, c.key, "povray_1", "cpu").text]
            cells = cells if c.program == "whitted" else ["", "", ""]
            add(f"| {w.label}, {w.width}x{w.height}, depth {w.depth} | {w.primitives} | {c.label} | {time_cell(w, c.key)} | "
                f"{time_cell(w, c.key, 'cpu')} | {' | '.join(cells)} |")  # fmt: skip
    add("")
    series = [w for w in workloads if w.spheres]
    if series:
        add("### The sphere-count series")
        add("")
        add("Wall time against the number of spheres (whitted traces them through its BVH; the whole process includes compiling the USD file, which grows with the sphere count):")
        add("")
        add("| spheres | whitted NumPy, USD s | whitted compiled, USD s | whitted compiled, IR s | POV-Ray 1 thread s | POV-Ray 2 threads s | compiled, IR / POV-Ray 1 thread |")
        add("|---:|---:|---:|---:|---:|---:|---|")
        for w in series:
            add(f"| {w.spheres:,} | {time_cell(w, 'whitted_numpy')} | {time_cell(w, 'whitted_compiled')} | {time_cell(w, 'whitted_compiled_ir')} | "
                f"{time_cell(w, 'povray_1')} | {time_cell(w, 'povray_2')} | {ratio(w, 'whitted_compiled_ir', 'povray_1').text} |")  # fmt: skip
        add("")
        add(f"![wall time against sphere count, whitted and POV-Ray]({os.path.relpath(ROOT / args.plot, (ROOT / args.page).parent) if not Path(args.plot).is_absolute() else args.plot})")
        add("")
    add("### The translations: the same picture?")
    add("")
    if not checks:
        add("POV-Ray is not installed: not checked.")
    else:
        add(f"The last round's images, whitted's against POV-Ray's (1 thread), in 8-bit sRGB codes: the largest difference, the"
            f" mean absolute difference over all channels, and the share of pixels that differ at all and by more than"
            f" {CODE_TOLERANCE} codes in some channel.")  # fmt: skip
        add("")
        add(f"| workload | whitted | largest (codes) | mean (codes) | pixels differing | pixels off by > {CODE_TOLERANCE} | known model differences |")
        add("|---|---|---:|---:|---:|---:|---|")
        for w in workloads:
            for c in w.commands:
                if (w.key, c.key) not in checks:
                    continue
                check = checks[w.key, c.key]
                cells = (f"{check['max_code']} | {check['mean_code']:.2g} | {check['share_differing']:.3%} | {check['share_over']:.3%}"
                         if check else "not compared (no whitted image: not run or timed out) | | | ")  # fmt: skip
                where = f"{w.width}x{w.height}" if not check or "size" not in check else (
                    f"{w.width}x{w.height}, checked at {check['size'][0]}x{check['size'][1]} (the full size timed out)")  # fmt: skip
                add(f"| {w.label}, {where} | {c.label} | {cells} | {w.known_differences} |")
    add("")
    pairs = [(w, c, other) for w in workloads for c in w.commands if c.key.startswith("whitted_numpy")
             for other in w.commands if other.key == c.key.replace("whitted_numpy", "whitted_compiled", 1)]  # fmt: skip
    if pairs:
        add("### The two engines: the same bytes?")
        add("")
        add("The last round's PNG files of whitted's two engines, byte for byte (`tests/test_engines.py` holds every shipped scene to this):")
        add("")
        add("| workload | commands | the same bytes |")
        add("|---|---|---|")
        for w, c, other in pairs:
            same = "-" if not (c.image.is_file() and other.image.is_file()) else ("yes" if c.image.read_bytes() == other.image.read_bytes() else "**no**")
            add(f"| {w.label}, {w.width}x{w.height} | {c.label} and {other.label} | {same} |")
        add("")
    return "\n".join(lines)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--rounds", type=int, default=3, help="interleaved rounds (default 3)")
    parser.add_argument("--timeout", type=float, default=120.0, help="seconds after which a whitted render is killed (default 120)")
    parser.add_argument("--quick", action="store_true", help="a check: 10 and 100 spheres, small images")
    parser.add_argument("--only", action="append", default=[], metavar="WORKLOAD",
                        help="measure only these workloads (showcase_small, showcase_large, spheres_N, mesh); repeatable")  # fmt: skip
    parser.add_argument("--csv", default=CSV_PATH, help=f"every run (default {CSV_PATH})")
    parser.add_argument("--page", default=PAGE_PATH, help=f"the Markdown page whose section '{SECTION}' is written (default {PAGE_PATH})")
    parser.add_argument("--plot", default=PLOT_PATH, help=f"the scaling plot (default {PLOT_PATH})")
    parser.add_argument("--output", help="also write the section as a Markdown file of its own")
    args = parser.parse_args(argv)
    if args.rounds < 1:
        parser.error("--rounds must be >= 1")
    if args.timeout <= 0:
        parser.error("--timeout must be > 0")
    from whitted.core.files import write_section

    env = child_environment()
    start_load = os.getloadavg()[0]
    skipped = []
    if povray_executable() is None:
        skipped.append("POV-Ray is not installed: whitted is measured alone (Debian package povray).")
        _log(skipped[-1])
    with tempfile.TemporaryDirectory(prefix="whitted-peer-") as folder:
        workdir = Path(folder)
        counts = QUICK_SPHERE_COUNTS if args.quick else SPHERE_COUNTS
        series_size, mesh_size = ((160, 120), (160, 120)) if args.quick else ((320, 240), (640, 480))
        wanted = lambda key: not args.only or key in args.only  # noqa: E731
        workloads = [w for w in showcase_workloads(workdir, args.quick) if wanted(w.key)]
        workloads += sphere_workloads(workdir, [n for n in counts if wanted(f"spheres_{n}")], series_size)
        if wanted("mesh"):
            mesh = mesh_workload(workdir, mesh_size)
            if mesh is None:
                skipped.append(f"The mesh scene `{MESH_SCENE}` is not in the tree: the mesh rows are skipped.")
                _log(skipped[-1])
            else:
                workloads.append(mesh)
        if not workloads:
            parser.error(f"no workload matches --only {' '.join(args.only)}")
        warm_up(workdir, env)
        measure(workloads, args.rounds, args.timeout, env)
        checks = {}  # (workload, whitted command) -> comparison with POV-Ray's image (1 thread)
        for w in workloads:
            povray = next((c for c in w.commands if c.key == "povray_1"), None)
            for c in w.commands if povray is not None else ():
                if c.program == "whitted":
                    checks[w.key, c.key] = compare_images(c.image, povray.image)
                    if checks[w.key, c.key] is None and c.key in w.timed_out and w.check_size:
                        checks[w.key, c.key] = small_check(w, c, povray, env, args.timeout)
        loads = (start_load, os.getloadavg()[0])
        text = report(workloads, checks, environment(), args, loads, skipped)
        write_csv(workloads, ROOT / args.csv)
        write_plot(workloads, ROOT / args.plot, args.timeout)
    write_section(ROOT / args.page, SECTION, text)
    _log(f"wrote {args.csv}, {args.plot} and section '{SECTION}' of {args.page}")
    if args.output:
        Path(args.output).write_text("# whitted against POV-Ray\n\n" + text.split("\n", 1)[1].lstrip("\n"), encoding="utf-8")
        _log(f"wrote {args.output}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
