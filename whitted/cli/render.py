"""``whitted render``: a scene to a PNG (sRGB) or EXR (linear) image; several scenes, or an assignment folder, to a folder."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from .common import (
    EXIT_BAD_INPUT, EXIT_OK, BadInput, apply_overrides, cluster_options, cluster_settings, finite_float, load_checked_scene,
    parse_variants, positive_int, refuse, scene_options, tune_this_process, warn, writable_folder,
)


def add_parser(sub) -> None:
    p = sub.add_parser("render", help="render USD scenes or IR files to PNG or EXR (several, or an assignment folder, on Dask)")
    p.add_argument("scene", nargs="+", help="USD scene or compiled IR (.npz); several, or an assignment folder, render as a batch")
    p.add_argument("-o", "--output", help="one scene: the image, .png (sRGB) or .exr (linear), default out/SCENE.png; "
                   "a batch: the folder (default out/)")
    scene_options(p)
    p.add_argument("--workers", type=positive_int, help="processes that render (one scene: default 1, this one included, the image is "
                   "identical for any number; a batch: the local Dask cluster's, default the usable cores)")
    p.add_argument("--scheduler", metavar="ADDRESS", help="a batch: use the existing Dask cluster of this scheduler (tcp://HOST:PORT, tls://HOST:PORT)")
    cluster_options(p)
    p.add_argument("--format", choices=("png", "exr"), default="png", help="a batch: the image format (default png)")
    p.add_argument("--bits", type=int, choices=(8, 16), help="PNG bit depth (default 8; not for EXR)")
    p.add_argument("--bvh", choices=("auto", "on", "off"), default="auto", help="one scene: the bounding volume "
                   "hierarchy, on from 16 primitives (auto, the default), always or never; the image is the same")
    p.add_argument("--engine", choices=("auto", "numpy", "compiled"), default="auto", help="one scene: the NumPy "
                   "wavefront or the compiled engine, the same image; auto (the default) takes the compiled one where it "
                   "traces the scene and the image is not tiny")
    p.add_argument("--target-error", type=finite_float, metavar="E", help="one scene: render with the cheapest setting "
                   "measured by `whitted bench trade` whose mean FLIP is at most E, and say which")
    p.add_argument("--measurements", type=Path, default=None,
                   help="the CSV of `whitted bench trade` that --target-error chooses from (default: the measurements "
                   "installed with whitted, whitted/measurements/trade.csv)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from whitted.batch.assignment import ASSIGNMENT_FILE

    if len(args.scene) > 1 or (Path(args.scene[0]) / ASSIGNMENT_FILE).is_file():
        if args.bvh != "auto":
            refuse(f"--bvh {args.bvh}", "a batch", "a batch renders with the BVH where it pays (auto)")
        if args.engine != "auto":
            refuse(f"--engine {args.engine}", "a batch", "a batch renders with the engine its workers choose (auto)")
        return run_batch(args)
    if args.scheduler:
        refuse("--scheduler", "one scene", "a single image renders in this process; give several scenes or a folder")
    cluster_settings(args)  # refuses the cluster options without --scheduler
    args.scene = args.scene[0]
    tune_this_process()
    output = Path(args.output or Path("out") / (Path(args.scene).stem + ".png"))
    if output.suffix.lower() not in (".png", ".exr"):
        raise BadInput(f"{output}: the output must end in .png or .exr")
    if args.bits is not None and output.suffix.lower() == ".exr":
        refuse("--bits", f"-o {output}", "--bits is the bit depth of a PNG; an EXR holds 32-bit floats")
    scene = load_checked_scene(args)
    warn(scene.warnings)
    scene = apply_overrides(scene, args)
    precision = args.precision
    if args.target_error is not None:
        scene, precision = _target_setting(scene, args)
    writable_folder(output.parent)
    if output.is_dir():  # found now, not after the whole render
        raise BadInput(f"{output}: is a directory; give the image a file name")
    from whitted.core.image_io import write_image
    from whitted.tracer import render

    accelerate = {"auto": None, "on": True, "off": False}[args.bvh]
    from whitted.tracer.engines import EngineUnavailable

    try:
        result = render(scene, precision=precision, workers=args.workers or 1, progress=not args.quiet, accelerate=accelerate,
                        engine=args.engine)  # fmt: skip
    except EngineUnavailable as exc:
        raise BadInput(str(exc)) from None
    warn(result.warnings)
    metadata = {
        "ImageDescription": scene.source,
        "whitted:settings": {**vars(scene.settings), "precision": precision},
    }
    write_image(output, result.image, bits=args.bits or 8, metadata=metadata)
    print(f"rendered {result.summary()} -> {output}")
    return EXIT_OK




def _target_setting(scene, args: argparse.Namespace):
    """``(scene, precision)`` with the cheapest measured setting meeting ``--target-error``, which is printed."""
    from .bench import TARGET_CONFLICTS, cheapest_meeting, installed_measurements, read_csv

    for name in TARGET_CONFLICTS:
        if getattr(args, name, None) is not None:
            refuse(f"--{name.replace('_', '-')}", "--target-error", "--target-error chooses that setting from the measurements")
    if args.precision != "float64":
        refuse(f"--precision {args.precision}", "--target-error", "--target-error chooses the precision from the measurements")
    setting, reason = cheapest_meeting(read_csv(args.measurements or installed_measurements()), Path(args.scene).stem, args.target_error)
    print(f"--target-error {args.target_error:g}: chose {reason}")
    return scene.with_settings(**setting.changes), setting.precision


def run_batch(args: argparse.Namespace) -> int:
    """Several scenes, or the cases of an assignment folder, each a Dask task; the images go into one folder."""
    from whitted.batch.golden import GoldenReport, summary_table
    from whitted.batch.images import ImageJob, render_images

    if args.target_error is not None:
        refuse("--target-error", "several scenes", "it chooses a setting for one scene; render each scene with it")
    if args.scheduler and args.workers:
        refuse("--workers", "--scheduler", "the workers are those of the scheduler's cluster")
    cluster = cluster_settings(args)
    if args.bits is not None and args.format == "exr":
        refuse("--bits", "--format exr", "--bits is the bit depth of a PNG; an EXR holds 32-bit floats")
    if args.strict:
        refuse("--strict", "several scenes", "check an assignment with `whitted check`, or compile each scene with --strict")
    folder = Path(args.output or "out")
    if folder.suffix.lower() in (".png", ".exr"):
        raise BadInput(f"-o {folder}: several scenes render into a folder, not one image")
    from whitted.options import SETTING_FIELDS  # the option names, which assignment.toml shares

    overrides = {name: getattr(args, name) for name in SETTING_FIELDS if getattr(args, name, None) is not None}
    overrides = {k: tuple(v) if isinstance(v, list) else v for k, v in overrides.items()}
    overrides["precision"] = args.precision
    variants = parse_variants(args.variant)
    jobs = []
    for item in args.scene:
        path = Path(item)
        if path.is_dir():
            jobs.extend(_assignment_jobs(path, overrides, variants))
        else:
            if not path.is_file():
                raise BadInput(f"{path}: no such scene file or folder")
            jobs.append(ImageJob(path.stem, path, variants, dict(overrides)))
    seen: dict[str, Path] = {}
    for job in jobs:
        if job.name in seen:
            raise BadInput(f"{job.scene_path} and {seen[job.name]} would both be written as {job.name}.{args.format}; render them apart")
        seen[job.name] = job.scene_path
    writable_folder(folder)
    started = time.perf_counter()
    from whitted.batch.scheduler import ClusterError

    try:
        outcomes = render_images(jobs, folder, suffix=f".{args.format}", bits=args.bits or 8, workers=args.workers,
                                 scheduler=args.scheduler, progress=not args.quiet, **cluster)
    except ClusterError as exc:
        raise BadInput(str(exc)) from None
    report = GoldenReport(folder, outcomes, seconds=time.perf_counter() - started)
    print(summary_table(report).replace("0 reused, ", ""))
    failed = [o for o in outcomes if o.status == "failed"]
    for outcome in failed:
        print(f"error: {outcome.name} failed: {outcome.error}", file=sys.stderr)
    return EXIT_BAD_INPUT if failed else EXIT_OK


def _assignment_jobs(folder: Path, overrides: dict, variants: dict):
    """An assignment folder's cases as image jobs: each case's settings, then the command line's."""
    from whitted.batch.assignment import AssignmentError, expand_variants, load_assignment
    from whitted.batch.images import ImageJob

    try:
        assignment = expand_variants(load_assignment(folder))
    except AssignmentError as exc:
        raise BadInput("\n".join(exc.problems)) from None
    jobs = []
    for case in assignment.cases:
        # The command line's settings win, but a case that sets its precision keeps it (--precision has a default).
        settings = {**case.settings, **overrides, "precision": case.settings.get("precision", overrides["precision"])}
        for given, other in (("width", "height"), ("height", "width")):
            if given in overrides and other not in overrides:
                settings.pop(other, None)  # --width alone keeps the scene's aspect ratio, as for one scene
        jobs.append(ImageJob(case.name, assignment.scene_path(case), {**case.variants, **variants}, settings))
    return jobs
