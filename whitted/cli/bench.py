"""``whitted bench trade SCENE...``: the speed/accuracy trade of the render settings, measured.

Per scene, every setting of the sweep (:func:`sweep`, one change at a time
from the scene's own settings at 1 spp) is rendered at :data:`DEFAULT_WIDTH`
pixels wide; its wall time is the median of interleaved repeats (every
setting once, then every setting again, ...) in this one process, and its
error is measured against a converged reference of the same size
(:data:`REFERENCE`: 256 spp, float64, depth 12, no weight cut-off): mean FLIP
(LDR, as the grader computes it) and the mean and 99th percentile of
CIEDE2000, both on the sRGB-encoded images. The reference is kept in a cache
folder (:mod:`whitted.cli.bench_cache`), keyed by the scene's content, the
reference settings and the tracer's code, so a second run does not trace it
again. Writes a CSV (one row per scene and setting), the section ``trade`` of
the performance page (a table per scene, the comparison of uniform and
adaptive supersampling at :data:`GOAL_FLIP`) and a Pareto plot (mean FLIP
against seconds, the frontier marked).
"""

from __future__ import annotations

import argparse
import csv
import statistics
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .common import EXIT_OK, BadInput, compile_options, generated_section_head, load_checked_scene, positive_int, writable_folder

REFERENCE = dict(samples_per_pixel=256, max_depth=12, min_weight=0.0, adaptive_threshold=0.0)
"""The converged reference's settings (float64), over the scene's own."""

DEFAULT_WIDTH = 160
"""Width of every render of the trade. At 80 pixels the silhouettes and texture edges are a large share of the
pixels; 160 x 120 is the size of the issue's measurements, and the 256-spp references of the three showcase scenes
take one to a few minutes each on a 2-CPU machine (cached after the first run)."""

UNIFORM_SPP = (1, 4, 16, 32, 64)
"""The uniform supersampling sweep: the issue's 1, 4, 16, 64, and 32, since at 160 px the showcase scenes cross
:data:`GOAL_FLIP` between 16 and 64 spp (a narrower bracket for :func:`interpolated_uniform`)."""

ADAPTIVE_THRESHOLDS = (0.2, 0.1, 0.05, 0.02)
"""The adaptive sweep: corner differences in sRGB-encoded values (0.02 is about 5 of 255)."""

GOAL_FLIP = 0.01
"""The mean FLIP at which the page compares uniform and adaptive supersampling (issue 10's goal: adaptive in at most
a third of uniform's time)."""

GOAL_RATIO = 1 / 3

SECTION = "trade"
PAGE_TITLE = "Performance"
"""The title of a performance page that does not exist yet (the page's head is written by hand)."""

CSV_FIELDS = ("scene", "setting", "seconds", "primary_rays", "rays", "flip_mean", "ciede2000_mean", "ciede2000_p99", "pareto")


@dataclass(frozen=True)
class Setting:
    """One point of the sweep: a name, the Settings changes over the baseline, and the precision."""

    name: str
    changes: dict
    precision: str = "float64"


def sweep(has_textures: bool) -> list[Setting]:
    """The settings measured: spp, adaptive thresholds, precision, depth, weight cut-off, texture filter.

    Each changes one thing from the baseline (the scene's settings at 1 spp,
    float64). Fresnel mode is a per-material property, not a render setting,
    so it is not swept.
    """
    settings = [Setting(f"{spp} spp", dict(samples_per_pixel=spp)) for spp in UNIFORM_SPP]
    settings += [Setting(f"adaptive {t:g}", dict(samples_per_pixel=1, adaptive_threshold=t)) for t in ADAPTIVE_THRESHOLDS]
    settings.append(Setting("float32", dict(samples_per_pixel=1), "float32"))
    settings += [Setting(f"depth {d}", dict(samples_per_pixel=1, max_depth=d)) for d in (1, 3, 8)]
    settings += [Setting(f"min weight {w:g}", dict(samples_per_pixel=1, min_weight=w)) for w in (0.0, 0.01, 0.1)]
    if has_textures:
        from whitted.core.ir import TEXTURE_FILTERS

        settings += [Setting(f"filter {f}", dict(samples_per_pixel=1, texture_filter=f)) for f in TEXTURE_FILTERS]
    return settings


def add_parser(sub) -> None:
    from . import bench_features

    p = sub.add_parser("bench", help="measure the tracer: bench trade (speed/accuracy), bench features (docs/performance.md)")
    kinds = p.add_subparsers(dest="kind", metavar="KIND", required=True)
    t = kinds.add_parser("trade", help="time and error (FLIP, CIEDE2000) of each render setting against a converged reference")
    t.add_argument("scenes", nargs="+", metavar="SCENE", help="USD scenes or IR files (.npz)")
    t.add_argument("--width", type=positive_int, default=DEFAULT_WIDTH,
                   help=f"width of every render (default {DEFAULT_WIDTH}; the aspect is the scene's)")
    t.add_argument("--repeats", type=positive_int, default=3, help="timed renders of each setting, interleaved (default 3)")
    t.add_argument("--csv", type=Path, default=Path(MEASUREMENTS), help=f"CSV written (default {MEASUREMENTS}: "
                   "shipped with whitted, for whitted render --target-error)")
    t.add_argument("--markdown", type=Path, default=Path("docs/performance.md"), help="page written (default docs/performance.md)")
    t.add_argument("--plot", type=Path, default=Path("docs/images/trade_pareto.png"), help="Pareto plot (default docs/images/trade_pareto.png)")
    t.add_argument("--cache", type=Path, default=Path("out/bench-cache"),
                   help="folder of the cached references (default out/bench-cache; see whitted.cli.bench_cache)")
    t.add_argument("--quiet", action="store_true", help="no progress lines")
    compile_options(t)
    t.set_defaults(run=run)
    bench_features.add_parser(kinds)


def run(args: argparse.Namespace) -> int:
    from whitted.core.files import write_section

    for path in (args.csv, args.markdown, args.plot):
        writable_folder(path.parent)
    started = time.perf_counter()
    rows: list[dict] = []
    references: dict[str, str] = {}
    for scene_path in args.scenes:
        scene = load_checked_scene(argparse.Namespace(scene=scene_path, variant=args.variant, strict=args.strict))
        scene = scene.with_settings(width=args.width)
        name = Path(scene_path).stem
        scene_rows, references[name] = measure_scene(name, scene, args.repeats, log=None if args.quiet else _log, cache=args.cache)
        rows += scene_rows
    write_csv(args.csv, rows)
    plot(args.plot, rows)
    write_section(args.markdown, SECTION, section(rows, args, time.perf_counter() - started, references), title=PAGE_TITLE)
    print(f"wrote {args.csv}, {args.plot} and section {SECTION!r} of {args.markdown}")
    return EXIT_OK


def _log(text: str) -> None:
    print(text, file=sys.stderr, flush=True)


def measure_scene(name: str, scene, repeats: int, log=None, cache: Path | None = None) -> tuple[list[dict], str]:
    """One CSV row per setting of :func:`sweep` for ``scene`` (its width already set), errors against the reference.

    Also returns a sentence on the reference: traced now (in how long) or read from ``cache``.
    """
    from whitted.tracer import render

    from .bench_cache import cached_reference

    started = time.perf_counter()
    linear, cached = cached_reference(scene.with_settings(**REFERENCE), cache, lambda ir: render(ir, progress=False).image)
    reference = _encoded(linear)
    how = "read from the cache" if cached else f"traced in {time.perf_counter() - started:.0f} s"
    if log:
        log(f"{name}: reference ({REFERENCE['samples_per_pixel']} spp) {how}")
    settings = sweep(scene.textures is not None)
    variants = [scene.with_settings(**setting.changes) for setting in settings]
    seconds: list[list[float]] = [[] for _ in settings]
    results = [None] * len(settings)
    for _ in range(repeats):
        for index, (setting, variant) in enumerate(zip(settings, variants)):
            result = render(variant, precision=setting.precision, progress=False)
            seconds[index].append(result.seconds)
            results[index] = results[index] or result
    rows = []
    for setting, times, result in zip(settings, seconds, results):
        flip_mean, ciede_mean, ciede_p99 = errors(reference, _encoded(result.image))
        rows.append(dict(scene=name, setting=setting.name, seconds=statistics.median(times), primary_rays=result.stats["primary"],
                         rays=sum(result.stats.get(kind, 0) for kind in ("primary", "reflected", "refracted", "shadow")),
                         flip_mean=flip_mean, ciede2000_mean=ciede_mean, ciede2000_p99=ciede_p99))
        if log:
            log(f"{name}: {setting.name}: {rows[-1]['seconds']:.3f} s, mean FLIP {flip_mean:.4f}")
    frontier = pareto(rows)
    for index, row in enumerate(rows):
        row["pareto"] = index in frontier
    return rows, how


def _encoded(linear: np.ndarray) -> np.ndarray:
    from whitted.core.colours import srgb_encode

    return srgb_encode(linear)


def errors(reference: np.ndarray, test: np.ndarray) -> tuple[float, float, float]:
    """``(mean FLIP, mean CIEDE2000, 99th-percentile CIEDE2000)`` of two sRGB-encoded ``(H, W, 3)`` images."""
    from whitted.grader.image_metrics import ciede2000, flip

    flip_mean, _ = flip(reference, test)
    delta = ciede2000(reference, test)
    return flip_mean, float(delta.mean()), float(np.percentile(delta, 99))


def pareto(rows: list[dict]) -> set[int]:
    """Indices of the rows on the frontier: no other row is at least as fast and strictly more accurate (mean FLIP)."""
    order = sorted(range(len(rows)), key=lambda i: (rows[i]["seconds"], rows[i]["flip_mean"]))
    frontier, best = set(), float("inf")
    for i in order:
        if rows[i]["flip_mean"] < best:
            frontier.add(i)
            best = rows[i]["flip_mean"]
    return frontier


def write_csv(path: Path, rows: list[dict]) -> None:
    from whitted.core.files import atomic_path

    with atomic_path(path) as tmp, open(tmp, "w", newline="") as out:
        writer = csv.DictWriter(out, fieldnames=CSV_FIELDS)
        writer.writeheader()
        for row in rows:
            writer.writerow({**row, "seconds": f"{row['seconds']:.4f}", "flip_mean": f"{row['flip_mean']:.5f}",
                             "ciede2000_mean": f"{row['ciede2000_mean']:.4f}", "ciede2000_p99": f"{row['ciede2000_p99']:.4f}",
                             "pareto": int(row["pareto"])})


MEASUREMENTS = "whitted/measurements/trade.csv"
"""Where ``whitted bench trade`` writes its CSV in the repository: package data, so that an installed whitted's
``render --target-error`` finds it (:func:`installed_measurements`)."""


def installed_measurements() -> Path:
    """The trade measurements installed with whitted (package data of ``whitted``)."""
    from importlib import resources

    return Path(str(resources.files("whitted") / "measurements" / "trade.csv"))


def read_csv(path: Path) -> list[dict]:
    """The rows :func:`write_csv` wrote, numbers as numbers; a missing or malformed file is :class:`BadInput`."""
    try:
        with open(path, newline="") as source:
            rows = list(csv.DictReader(source))
        return [dict(row, seconds=float(row["seconds"]), primary_rays=int(row["primary_rays"]), rays=int(row["rays"]), flip_mean=float(row["flip_mean"]),
                     ciede2000_mean=float(row["ciede2000_mean"]), ciede2000_p99=float(row["ciede2000_p99"]),
                     pareto=row["pareto"] == "1") for row in rows]
    except OSError as exc:
        raise BadInput(f"cannot read the measurements {path}: {exc.strerror or exc} (whitted bench trade writes them)") from None
    except (KeyError, ValueError, TypeError) as exc:
        raise BadInput(f"{path} is not a CSV written by whitted bench trade ({type(exc).__name__}: {exc})") from None


def plot(path: Path, rows: list[dict]) -> None:
    """Mean FLIP against seconds, one panel per scene, the Pareto frontier joined, every point labelled, the goal a line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    from whitted.core.files import atomic_path

    scenes = list(dict.fromkeys(row["scene"] for row in rows))
    figure, axes = plt.subplots(1, len(scenes), figsize=(5.5 * len(scenes), 4.5), squeeze=False)
    for axis, scene in zip(axes[0], scenes):
        mine = [row for row in rows if row["scene"] == scene]
        axis.scatter([r["seconds"] for r in mine], [r["flip_mean"] for r in mine], c=["C3" if r["pareto"] else "C0" for r in mine], s=18)
        front = sorted((r for r in mine if r["pareto"]), key=lambda r: r["seconds"])
        axis.plot([r["seconds"] for r in front], [r["flip_mean"] for r in front], "C3-", lw=1, label="Pareto frontier")
        for r in mine:
            axis.annotate(r["setting"], (r["seconds"], r["flip_mean"]), fontsize=6, xytext=(3, 2), textcoords="offset points")
        axis.set_xscale("log")
        axis.xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())  # crowded labels otherwise
        axis.axhline(GOAL_FLIP, color="0.5", ls="--", lw=0.8, label=f"goal: mean FLIP {GOAL_FLIP:g}")
        # Log scale; symlog only when a setting matches the reference exactly (FLIP 0), which log cannot show.
        if all(r["flip_mean"] > 0 for r in mine):
            axis.set_yscale("log")
        else:
            axis.set_yscale("symlog", linthresh=1e-3)
        axis.set_xlabel("wall time (s, median)")
        axis.set_ylabel("mean FLIP against the reference")
        axis.set_title(scene)
        axis.legend(fontsize=7)
    figure.tight_layout()
    with atomic_path(path) as tmp:
        figure.savefig(tmp, dpi=110, format="png")
    plt.close(figure)


def section(rows: list[dict], args: argparse.Namespace, elapsed: float, references: dict[str, str]) -> str:
    """The section ``trade`` of the performance page: how it was measured, the command, the goal, a table per scene, the plot."""
    import os
    import platform

    command = "whitted bench trade " + " ".join(str(s) for s in args.scenes)
    if args.width != DEFAULT_WIDTH or args.repeats != 3:
        command += f" --width {args.width} --repeats {args.repeats}"
    scenes = list(dict.fromkeys(row["scene"] for row in rows))
    lines = [
        *generated_section_head("The speed/accuracy trade", command),
        f"The run took {elapsed / 60:.1f} minutes (references: "
        + "; ".join(f"{name} {how}" for name, how in references.items())
        + f"; they are cached in `{args.cache.as_posix()}` by the scene's content, the reference settings and the tracer's code). "
        f"Every setting renders each scene at {args.width} pixels wide in one process with one worker "
        f"({platform.machine()}, {os.cpu_count()} CPUs); its time is the median of {args.repeats} interleaved "
        "renders. Each setting changes one thing from the baseline (the scene's own settings at 1 spp, float64). "
        f"The error is against a converged reference of the same size ({REFERENCE['samples_per_pixel']} spp, "
        f"float64, depth {REFERENCE['max_depth']}, no weight cut-off): mean FLIP (LDR, NVIDIA's flip-evaluator, "
        "as the grader computes it) and the mean and 99th percentile of CIEDE2000 (colour-science), both on the "
        "sRGB-encoded images. A setting marked * is on the Pareto frontier: no setting is at least as fast and "
        "more accurate. Fresnel mode is a per-material property, not a render setting, so it is not swept. "
        f"The numbers are in `{args.csv.as_posix()}`.",
        "",
        "Adaptive supersampling (`--adaptive-threshold T`, Whitted 1980) traces the corners of every pixel and cuts a "
        "pixel into quarters where its corners differ by more than T in any channel of the sRGB-encoded values (the "
        "values the image is written and its error measured in), up to 3 times (at most 81 points a pixel); it needs "
        "`--spp 1`. It is a render setting of the command line and the Python API "
        "(`whitted.render(scene, adaptive_threshold=T)`), not a USD attribute. The tables give the rays of every kind "
        "each setting traced and how many that is per primary ray: where an adaptive row has more rays per primary than "
        "the uniform rows, the pixels it cut lie where rays branch (glass and mirrors), so a point there costs more than "
        "the image's average sample.",
        "",
        f"`whitted render SCENE --target-error E` reads `{args.csv.as_posix()}` (or `--measurements CSV`) and renders with "
        "the fastest setting whose mean FLIP is at most E, measured on that scene (by its file's stem) or, for a scene not "
        "measured, on every measured scene; it prints which it chose.",
        "",
        f"![mean FLIP against time]({os.path.relpath(args.plot, args.markdown.parent).replace(os.sep, '/')})",
        "",
        f"### The goal: adaptive supersampling at a mean FLIP of {GOAL_FLIP:g} in at most a third of uniform's time",
        "",
        "Per scene, the cheapest measured uniform and adaptive settings whose mean FLIP is at most "
        f"{GOAL_FLIP:g}, and where uniform supersampling would reach it between the two measured spp that bracket it "
        "(mean FLIP interpolated linearly in log spp against log FLIP, time linearly in spp). The goal is judged against "
        "that interpolated time, the stricter of the two comparisons.",
        "",
        "| scene | cheapest uniform | seconds | uniform, interpolated | cheapest adaptive | seconds | time, adaptive / uniform "
        "| time, adaptive / interpolated | rays, adaptive / interpolated | goal met |",
        "|---|---|---:|---|---|---:|---:|---:|---:|---|",
    ]
    lines += [goal_row(scene, [row for row in rows if row["scene"] == scene]) for scene in scenes]
    lines.append("")
    for scene in scenes:
        lines += [f"### {scene}", "", "| setting | seconds | primary rays | rays (all kinds) | rays per primary | mean FLIP "
                  "| mean CIEDE2000 | p99 CIEDE2000 |", "|---|---:|---:|---:|---:|---:|---:|---:|"]
        for r in (row for row in rows if row["scene"] == scene):
            mark = " *" if r["pareto"] else ""
            lines.append(f"| {r['setting']}{mark} | {r['seconds']:.3f} | {r['primary_rays']:,} | {r['rays']:,} | "
                         f"{r['rays'] / r['primary_rays']:.2f} | {r['flip_mean']:.4f} | "
                         f"{r['ciede2000_mean']:.3f} | {r['ciede2000_p99']:.2f} |")
        lines.append("")
    return "\n".join(lines)


def cheapest(rows: list[dict], kind: str, bound: float = GOAL_FLIP) -> dict | None:
    """The fastest row of ``kind`` (``"uniform"``: the spp settings; ``"adaptive"``) whose mean FLIP is at most ``bound``."""
    mine = [r for r in rows if (r["setting"].endswith(" spp") if kind == "uniform" else r["setting"].startswith("adaptive "))
            and r["flip_mean"] <= bound]
    return min(mine, key=lambda r: r["seconds"]) if mine else None


def interpolated_uniform(rows: list[dict], bound: float = GOAL_FLIP) -> tuple[float, float, float] | None:
    """``(spp, seconds, rays)`` at which uniform supersampling would reach ``bound``, between the two measured spp around it.

    The sweep's spp double or quadruple, so the cheapest measured spp can
    overshoot the bound by far; comparing adaptive against it would flatter
    adaptive. Mean FLIP is interpolated linearly in log(spp) against
    log(FLIP) (error falls about as a power of spp), time and rays linearly in
    spp. ``None`` when no measured spp reaches the bound; the lowest spp's
    figures when it already does.
    """
    uniform = sorted(((int(r["setting"].split()[0]), r) for r in rows if r["setting"].endswith(" spp")), key=lambda item: item[0])
    if uniform and uniform[0][1]["flip_mean"] <= bound:
        spp, row = uniform[0]
        return float(spp), row["seconds"], float(row["rays"])
    for (spp_a, a), (spp_b, b) in zip(uniform, uniform[1:]):
        if a["flip_mean"] > bound >= b["flip_mean"]:
            if b["flip_mean"] <= 0:
                return float(spp_b), b["seconds"], float(b["rays"])
            fraction = np.log(a["flip_mean"] / bound) / np.log(a["flip_mean"] / b["flip_mean"])
            spp = float(np.exp(np.log(spp_a) + fraction * np.log(spp_b / spp_a)))
            along = (spp - spp_a) / (spp_b - spp_a)
            return spp, a["seconds"] + along * (b["seconds"] - a["seconds"]), a["rays"] + along * (b["rays"] - a["rays"])
    return None


def goal_row(scene: str, rows: list[dict]) -> str:
    """A table row: the cheapest uniform and adaptive settings reaching :data:`GOAL_FLIP`, the ratios, the verdict.

    The verdict is taken on time against the interpolated uniform setting (:func:`interpolated_uniform`), the
    stricter comparison; the ratio of rays traced, which the machine's load does not change, is shown beside it.
    """
    uniform, adaptive, between = cheapest(rows, "uniform"), cheapest(rows, "adaptive"), interpolated_uniform(rows)
    cells = [f"{r['setting']} (FLIP {r['flip_mean']:.4f}) | {r['seconds']:.3f}" if r else "none measured | -" for r in (uniform, adaptive)]
    cells.insert(1, f"{between[0]:.0f} spp, {between[1]:.3f} s" if between else "-")
    if uniform and adaptive:
        ratio, strict, rays = adaptive["seconds"] / uniform["seconds"], adaptive["seconds"] / between[1], adaptive["rays"] / between[2]
        verdict = f"{ratio:.2f} | {strict:.2f} | {rays:.2f} | {'yes' if strict <= GOAL_RATIO else 'no'}"
    else:
        verdict = "- | - | - | no"
    return f"| {scene} | {cells[0]} | {cells[1]} | {cells[2]} | {verdict} |"


TARGET_CONFLICTS = ("spp", "adaptive_threshold", "depth", "min_weight", "texture_filter")
"""Options that ``--target-error`` chooses itself, so they do not combine with it."""


def cheapest_meeting(rows: list[dict], scene: str, target: float) -> tuple[Setting, str]:
    """The fastest measured setting whose mean FLIP is at most ``target``, and a sentence saying why it was chosen.

    With rows of ``scene`` (the scene file's stem) those are used; otherwise
    a setting must meet the bound on every measured scene, and the fastest in
    total time wins. No setting meeting it is :class:`BadInput`.
    """
    if not target > 0:
        raise BadInput(f"--target-error must be a mean FLIP above 0, got {target:g}")
    mine = [r for r in rows if r["scene"] == scene]
    basis = f"measured on {scene}" if mine else f"measured on every scene of the measurements ({', '.join(sorted({r['scene'] for r in rows}))})"
    pool = mine or rows
    by_setting: dict[str, list[dict]] = {}
    for row in pool:
        by_setting.setdefault(row["setting"], []).append(row)
    known = {s.name: s for s in sweep(has_textures=True)}
    meeting = [(sum(r["seconds"] for r in rs), max(r["flip_mean"] for r in rs), name)
               for name, rs in by_setting.items() if name in known and all(r["flip_mean"] <= target for r in rs)]
    if not meeting:
        best = min(pool, key=lambda r: r["flip_mean"])
        raise BadInput(f"no measured setting reaches a mean FLIP of {target:g} ({basis}; the best is {best['setting']} "
                       f"at {best['flip_mean']:.4f}); raise --target-error or render with more samples")
    seconds, error, name = min(meeting)
    return known[name], f"{name} (mean FLIP {error:.4f} <= {target:g} in {seconds:.3f} s, {basis})"
