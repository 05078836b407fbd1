"""The ``whitted`` command line.

Exit codes: 0 success, 2 bad input (scene or arguments), 1 internal error.
Each command imports what it needs when it runs: USD only when a USD file
has to be compiled (rendering an IR file, ``.npz``, never loads ``pxr``), the
tracer only for commands that trace. Options that do not combine are refused
(exit 2, naming both), never silently dropped. Importing this module (which
only the ``whitted`` command does) sets ``OPENBLAS_NUM_THREADS=1`` unless it
is set (see below).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import NoReturn

# Every render runs with one BLAS thread (whitted.tracer.tuning), and nothing
# else a command does uses BLAS. Asked for before NumPy loads, OpenBLAS starts no
# thread pool at all; otherwise its idle threads spin while NumPy imports, which
# costs about 0.1 s of CPU per command on two cores. An explicit setting wins.
# (So the imports below come after this statement.)
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

from whitted import __version__  # noqa: E402
from whitted.core.diagnostics import CompileError, Diagnostic  # noqa: E402
from whitted.core.ir import SHADOW_RULES, TEXTURE_FILTERS, IRError, SceneIR  # noqa: E402

EXIT_OK, EXIT_INTERNAL, EXIT_BAD_INPUT = 0, 1, 2
USD_SUFFIXES = (".usd", ".usda", ".usdc", ".usdz")


class BadInput(Exception):
    """A problem with what the user gave us; reported without a traceback."""


def _parse_variants(items: list[str] | None) -> dict[str, str]:
    variants: dict[str, str] = {}
    for item in items or []:
        name, sep, value = item.partition("=")
        if not sep or not name.strip() or not value.strip():
            raise BadInput(f"--variant must look like SET=NAME, got {item!r}")
        variants[name.strip()] = value.strip()
    return variants


def load_scene(path: str, variants: dict[str, str] | None = None) -> SceneIR:
    """A scene IR from a USD file (compiled now) or from an IR file (``.npz``)."""
    suffix = Path(path).suffix.lower()
    if suffix == ".npz":
        if variants:
            raise BadInput("--variant applies to USD scenes; an IR file is already compiled")
        from whitted.core import ir

        return ir.load(path)
    if suffix not in USD_SUFFIXES:
        raise BadInput(f"{path}: expected a USD scene ({', '.join(USD_SUFFIXES)}) or a compiled IR (.npz)")
    from whitted.compiler import compile_file  # imports pxr

    return compile_file(path, variants)


def _warn(messages) -> None:
    for message in messages:
        print(f"warning: {message}", file=sys.stderr)


def _refuse(option: str, other: str, reason: str) -> NoReturn:
    """Stop on two options that do not combine, rather than drop one silently."""
    raise BadInput(f"{option} does not combine with {other}: {reason}")


def load_checked_scene(args: argparse.Namespace) -> SceneIR:
    """The scene of ``args``; with ``--strict``, a compile warning stops here as an error (all of them listed)."""
    scene = load_scene(args.scene, _parse_variants(args.variant))
    if args.strict and scene.warnings:
        count = len(scene.warnings)
        verdict = "the compile warning above is an error" if count == 1 else f"the {count} compile warnings above are errors"
        raise CompileError([Diagnostic(w) for w in scene.warnings] + [Diagnostic(f"--strict: {verdict}")])
    return scene


def cmd_compile(args: argparse.Namespace) -> int:
    scene = load_checked_scene(args)
    if args.strict:
        _refuse_usd_validation_errors(args)
    from whitted.core import ir

    output = Path(args.output or Path("out") / (Path(args.scene).stem + ".npz"))
    ir.save(scene, output)
    print(scene.summary())
    print(f"wrote {output}")
    return EXIT_OK


def _refuse_usd_validation_errors(args: argparse.Namespace) -> None:
    """``compile --strict``: the scene must also pass USD's own validators (what usdchecker runs)."""
    if Path(args.scene).suffix.lower() not in USD_SUFFIXES:
        return
    from whitted.compiler.stage import open_stage
    from whitted.compiler.validation import usd_validation_errors

    errors = usd_validation_errors(open_stage(args.scene, _parse_variants(args.variant)))
    if errors:
        count = len(errors)
        verdict = "USD's validators found this error" if count == 1 else f"USD's validators found these {count} errors"
        raise CompileError(errors + [Diagnostic(f"--strict: {verdict}")])


def _tune_this_process() -> None:
    """Process tuning for fast renders (whitted.tracer.tuning): this process is the command's own."""
    from whitted.tracer.tuning import tune_this_process

    tune_this_process()


def cmd_render(args: argparse.Namespace) -> int:
    _tune_this_process()
    output = Path(args.output or Path("out") / (Path(args.scene).stem + ".png"))
    if output.suffix.lower() not in (".png", ".exr"):
        raise BadInput(f"{output}: the output must end in .png or .exr")
    if args.bits is not None and output.suffix.lower() == ".exr":
        _refuse("--bits", f"-o {output}", "--bits is the bit depth of a PNG; an EXR holds 32-bit floats")
    scene = load_checked_scene(args)
    _warn(scene.warnings)
    scene = _apply_overrides(scene, args)
    _writable_folder(output.parent)
    from whitted.core.image_io import write_image
    from whitted.tracer import render

    result = render(scene, precision=args.precision, workers=args.workers, progress=not args.quiet)
    _warn(result.warnings)
    metadata = {
        "ImageDescription": scene.source,
        "whitted:settings": {
            **{k: v for k, v in vars(scene.settings).items()},
            "precision": args.precision,
        },
    }
    write_image(output, result.image, bits=args.bits or 8, metadata=metadata)
    print(f"rendered {result.summary()} -> {output}")
    return EXIT_OK


def _apply_overrides(scene: SceneIR, args: argparse.Namespace) -> SceneIR:
    return scene.with_settings(
        width=getattr(args, "width", None),
        height=getattr(args, "height", None),
        samples_per_pixel=getattr(args, "spp", None),
        max_depth=getattr(args, "depth", None),
        seed=getattr(args, "seed", None),
        shadow_rule=getattr(args, "shadow_rule", None),
        background=tuple(args.background) if getattr(args, "background", None) else None,
        ambient=tuple(args.ambient) if getattr(args, "ambient", None) else None,
        texture_filter=getattr(args, "texture_filter", None),
    )


TRACE_FORMATS = ("json", "svg", "ply")
DEFAULT_OBSERVER = (60.0, 25.0)  # degrees of azimuth and elevation around the camera
MAX_GRID_PROBES = 10000  # a snapshot stays readable (and under the format's limits)


def _trace_formats(text: str) -> list[str]:
    formats = [f.strip().lower() for f in text.split(",") if f.strip()]
    unknown = [f for f in formats if f not in TRACE_FORMATS]
    if unknown or not formats:
        raise BadInput(f"--format takes a comma-separated list of {', '.join(TRACE_FORMATS)}; got {text!r}")
    return formats


def _rendered_png(scene: SceneIR, args: argparse.Namespace, directory: Path, name: str) -> bytes:
    """The image for the simulation's third panel: --image, or rendered now (and kept)."""
    if args.image:
        path = Path(args.image)
        if not path.is_file():
            raise BadInput(f"--image {path}: no such file")
        return path.read_bytes()
    from whitted.core.image_io import write_image
    from whitted.tracer import render

    result = render(scene, precision=args.precision, progress=not args.quiet)
    _warn(result.warnings)
    path = write_image(directory / f"{name}.png", result.image, metadata={"ImageDescription": scene.source})
    print(f"wrote {path} (rendered {result.summary()})")
    return path.read_bytes()


def _trace_outputs(args: argparse.Namespace) -> list[str]:
    """The formats ``trace`` writes; refuse options that would have nothing to act on.

    A grid probe writes one JSON snapshot (with every --pixel and --ray probe
    in it), so it takes no SVG or PLY format and no option of the SVG.
    """
    if args.grid:
        formats = _trace_formats(args.format or "json")
        if formats != ["json"]:
            _refuse(f"--format {args.format}", "--grid", "a grid probe writes one JSON snapshot; use --format json")
    else:
        formats = _trace_formats(args.format or ",".join(TRACE_FORMATS))
    for option, given in (("--animate", args.animate), ("--image", args.image is not None), ("--observer", args.observer is not None)):
        if not given:
            continue
        if args.grid:
            _refuse(option, "--grid", f"{option} is an option of the SVG drawing, and a grid probe writes only a JSON snapshot")
        if "svg" not in formats:
            _refuse(option, f"--format {args.format}", f"{option} is an option of the SVG drawing, which --format leaves out")
    return formats


def cmd_trace(args: argparse.Namespace) -> int:
    _tune_this_process()
    formats = _trace_outputs(args)
    scene = _apply_overrides(load_checked_scene(args), args)
    _warn(scene.warnings)
    from whitted.tracer.probe import probe_pixels, probe_ray
    from whitted.tracer.scene import build_render_scene
    from whitted.tracer.snapshot import snapshot, write_snapshot
    from whitted.core import trace_format
    from whitted.simulation.ply import write_scene_ply, write_tree_ply
    from whitted.simulation.svg import simulation_svg

    s = scene.settings
    pixels = [tuple(p) for p in args.pixel or []]
    for x, y in pixels:
        if not (0 <= x < s.width and 0 <= y < s.height):
            raise BadInput(f"--pixel {x} {y} is outside the {s.width}x{s.height} image (0 0 is the top-left pixel)")
    if args.grid:
        count = -(-s.width // args.grid) * -(-s.height // args.grid)
        if count > MAX_GRID_PROBES:
            raise BadInput(f"--grid {args.grid} probes {count} pixels; at most {MAX_GRID_PROBES}: use a larger N")
        pixels += [(x, y) for y in range(0, s.height, args.grid) for x in range(0, s.width, args.grid)]
    if not pixels and not args.ray:
        raise BadInput("say what to probe: --pixel X Y, --grid N or --ray OX OY OZ DX DY DZ")
    directory = _writable_folder(Path(args.output))
    name = Path(args.scene).stem
    render_scene = build_render_scene(scene, args.precision)
    written: list[Path] = []
    probes = probe_pixels(scene, pixels, scene=render_scene)
    if args.ray:
        try:
            probes.append(probe_ray(scene, args.ray[:3], args.ray[3:], scene=render_scene))
        except ValueError as exc:
            raise BadInput(f"--ray: {exc}") from None
    if args.grid:
        path = write_snapshot(directory / f"{name}.grid{args.grid}.tree.json", scene, probes)
        print(f"wrote {path} ({len(probes)} probes)")
    one_file_each = [] if args.grid else probes  # a grid's probes are all in its one snapshot
    image_png = _rendered_png(scene, args, directory, name) if one_file_each and "svg" in formats else None
    observer = args.observer or DEFAULT_OBSERVER
    for probe in one_file_each:
        stem = directory / f"{name}.{probe.label}"
        document = snapshot(scene, [probe])
        if "json" in formats:
            written.append(write_snapshot(stem.with_name(stem.name + ".tree.json"), scene, [probe]))
        canonical = trace_format.loads(trace_format.dumps(document))  # draw exactly what the file says
        if "svg" in formats:
            text = simulation_svg(canonical, 0, image_png, azimuth=observer[0], elevation=observer[1], animate=args.animate)
            written.append(_write_text(stem.with_name(stem.name + ".svg"), text))
        if "ply" in formats:
            written.append(write_tree_ply(stem.with_name(stem.name + ".tree.ply"), canonical))
    if args.with_scene:
        scene_only = trace_format.loads(trace_format.dumps(snapshot(scene, [])))  # draw exactly what a file says
        written.append(write_scene_ply(directory / f"{name}.scene.ply", scene_only))
    for path in written:
        print(f"wrote {path}")
    return EXIT_OK


def _writable_folder(folder: Path) -> Path:
    """Make ``folder`` (and parents) or say why not, before any long work starts."""
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise BadInput(f"cannot write into {folder}: {exc.strerror or exc}") from None
    if not os.access(folder, os.W_OK):
        raise BadInput(f"cannot write into {folder}: permission denied")
    return folder


def _write_text(path: Path, text: str) -> Path:
    from whitted.core.files import atomic_path

    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return path


def cmd_scan(args: argparse.Namespace) -> int:
    _tune_this_process()
    scene = _apply_overrides(load_checked_scene(args), args)
    _warn(scene.warnings)
    formats = [f.strip() for f in args.format.split(",") if f.strip()]
    if not formats or any(f not in ("png", "svg") for f in formats):
        raise BadInput(f"--format takes png, svg or png,svg; got {args.format!r}")
    from whitted.core.image_io import write_image
    from whitted.tracer import render
    from whitted.tracer.probe import probe_pixels
    from whitted.tracer.snapshot import snapshot
    from whitted.core import trace_format
    from whitted.simulation.scan import current_pixels, default_stride, frame_images, scan_svg

    s = scene.settings
    stride = args.stride or default_stride(s.height)
    directory = _writable_folder(Path(args.output))
    name = Path(args.scene).stem
    result = render(scene, precision=args.precision, progress=not args.quiet)
    _warn(result.warnings)
    image_path = write_image(directory / f"{name}.png", result.image)
    print(f"wrote {image_path} (rendered {result.summary()})")
    if "png" in formats:
        frames = directory / f"{name}.scan"
        count = 0
        for index, frame in frame_images(result.image, stride):
            write_image(frames / f"frame_{index:04d}.png", frame)
            count += 1
        print(f"wrote {count} frames to {frames}/ ({stride} rows a frame)")
    if "svg" in formats:
        probes = probe_pixels(scene, current_pixels(s.width, s.height, stride), precision=args.precision)
        document = trace_format.loads(trace_format.dumps(snapshot(scene, probes)))
        path = _write_text(directory / f"{name}.scan.svg", scan_svg(document, image_path.read_bytes(), stride))
        print(f"wrote {path} ({len(probes)} frames, {stride} rows a frame)")
    return EXIT_OK


def cmd_validate_trace(args: argparse.Namespace) -> int:
    from whitted.core import trace_format

    bad = 0
    for name in args.files:
        try:
            data = trace_format.load(name)
        except trace_format.TraceFormatError as exc:
            print(f"error: {exc}", file=sys.stderr)
            bad += 1
            continue
        rays = sum(1 for probe in data["probes"] for _ in trace_format.iter_rays(probe))
        print(f"{name}: valid ray-tree snapshot, version {data['version']} ({len(data['probes'])} probes, {rays} rays)")
    return EXIT_BAD_INPUT if bad else EXIT_OK


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
    return value


def _finite_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if value != value or value in (float("inf"), float("-inf")):
        raise argparse.ArgumentTypeError(f"must be a finite number, got {text!r}")
    return value


def _non_negative_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a number, got {text!r}") from None
    if not value >= 0 or value == float("inf"):
        raise argparse.ArgumentTypeError(f"must be a finite number >= 0, got {text!r}")
    return value


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="whitted",
        description="Compile USD scenes, render them with a recursive (Whitted) ray tracer, and draw the ray trees of pixels.",
    )
    parser.add_argument("--version", action="version", version=f"whitted {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks of internal errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    def compile_options(p: argparse.ArgumentParser) -> None:
        """How a USD scene is compiled: variant selections, and --strict."""
        p.add_argument(
            "--variant", action="append", metavar="SET=NAME", help="select variant NAME of variant set SET (repeatable)"
        )
        p.add_argument("--strict", action="store_true", help="every compile warning is an error (exit 2, all listed)")

    def scene_options(p: argparse.ArgumentParser) -> None:
        """The render settings every command that traces can override, and how it traces."""
        p.add_argument("--width", type=_positive_int, help="image width in pixels (alone: keeps the aspect ratio)")
        p.add_argument("--height", type=_positive_int, help="image height in pixels (alone: keeps the aspect ratio)")
        p.add_argument("--spp", type=_positive_int, help="samples per pixel (stratified, jittered)")
        p.add_argument("--depth", type=_positive_int, help="max recursion depth; 1 = no reflection or refraction")
        p.add_argument("--seed", type=int, help="seed of the sample jitter")
        p.add_argument("--shadow-rule", choices=SHADOW_RULES, help="opaque: anything blocks; transmissive: occluders pass kt")
        p.add_argument("--background", type=_non_negative_float, nargs=3, metavar=("R", "G", "B"), help="linear RGB of escaped rays")
        p.add_argument("--ambient", type=_non_negative_float, nargs=3, metavar=("R", "G", "B"), help="ambient light Ia, linear RGB")
        p.add_argument("--texture-filter", choices=TEXTURE_FILTERS, help="filter every texture this way (default: each texture's own)")
        p.add_argument("--precision", choices=("float64", "float32"), default="float64", help="floating-point precision (default float64)")
        p.add_argument("--quiet", action="store_true", help="no progress bar")
        compile_options(p)

    p = sub.add_parser("compile", help="compile a USD scene into a scene IR file (.npz)")
    p.add_argument("scene", help="USD scene (.usda, .usdc, .usdz)")
    p.add_argument("-o", "--output", help="IR file to write (default: out/SCENE.npz)")
    compile_options(p)
    p.set_defaults(run=cmd_compile)

    p = sub.add_parser("render", help="render a USD scene or an IR file to PNG or EXR")
    p.add_argument("scene", help="USD scene or compiled IR (.npz)")
    p.add_argument("-o", "--output", help="image to write, .png (sRGB) or .exr (linear); default out/SCENE.png")
    scene_options(p)
    p.add_argument("--workers", type=_positive_int, default=1, help="worker processes (the image is identical for any number)")
    p.add_argument("--bits", type=int, choices=(8, 16), help="PNG bit depth (default 8; not for EXR)")
    p.set_defaults(run=cmd_render)

    p = sub.add_parser(
        "trace",
        help="probe pixels or rays: ray trees as JSON snapshots, SVG drawings (the process simulation) and PLY",
        description="Trace the ray tree of pixels (0 0 is the top-left pixel) or of any ray, with the render's own code.",
    )
    p.add_argument("scene", help="USD scene or compiled IR (.npz)")
    p.add_argument("--pixel", type=int, nargs=2, action="append", metavar=("X", "Y"), help="probe pixel X Y (repeatable)")
    p.add_argument("--ray", type=_finite_float, nargs=6, metavar=("OX", "OY", "OZ", "DX", "DY", "DZ"), help="probe one ray (world space)")
    p.add_argument("--grid", type=_positive_int, metavar="N",
                   help="probe every N-th pixel in both directions, with any --pixel and --ray, into one JSON snapshot")
    p.add_argument("-o", "--output", default="out", help="folder for the files (default: out)")
    p.add_argument("--format", help="which files: any of json,svg,ply (default: all three; with --grid: json)")
    p.add_argument("--animate", action="store_true", help="SVG: draw the rays one generation at a time (SMIL)")
    p.add_argument("--with-scene", action="store_true", help="also write SCENE.scene.ply: objects, frustum and view plane")
    p.add_argument("--observer", type=_finite_float, nargs=2, metavar=("AZIMUTH", "ELEVATION"),
                   help="SVG viewpoint in degrees around the camera (default 60 25; 0 0 is behind the camera)")
    p.add_argument("--image", help="rendered image to show in the SVG (default: render it now)")
    scene_options(p)
    p.set_defaults(run=cmd_trace)

    p = sub.add_parser("scan", help="the image built up in scan-line order: PNG frames and an animated SVG with ray trees")
    p.add_argument("scene", help="USD scene or compiled IR (.npz)")
    p.add_argument("-o", "--output", default="out", help="folder for the files (default: out)")
    p.add_argument("--stride", type=_positive_int, help="rows per frame (default: height / 24, rounded up)")
    p.add_argument("--format", default="png,svg", help="png (frames), svg (animated) or both (default)")
    scene_options(p)
    p.set_defaults(run=cmd_scan)

    p = sub.add_parser("validate-trace", help="check ray-tree snapshot files against the format (docs/trace-format.md)")
    p.add_argument("files", nargs="+", help="snapshot files (.json)")
    p.set_defaults(run=cmd_validate_trace)
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.run(args)
    except BrokenPipeError:
        # The reader of our output went away (``whitted ... | head``): not an error.
        # Point stdout at /dev/null so that Python's exit flush does not fail again.
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return EXIT_OK
    except (BadInput, IRError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except CompileError as exc:
        for diagnostic in exc.diagnostics:
            print(f"error: {diagnostic}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except OSError as exc:
        # A file we were asked to read or write: the user's path, not whitted's bug.
        print(f"error: {exc.filename or ''}: {exc.strerror or exc}".replace("error: : ", "error: "), file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as exc:  # noqa: BLE001 - the boundary between whitted and its user
        if args.debug or os.environ.get("WHITTED_DEBUG"):
            import traceback

            traceback.print_exc()
        print(f"internal error: {type(exc).__name__}: {exc} (run with --debug for a traceback)", file=sys.stderr)
        return EXIT_INTERNAL

if __name__ == "__main__":
    sys.exit(main())
