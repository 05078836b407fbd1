"""The ``whitted`` command line.

Exit codes: 0 success, 2 bad input (scene or arguments), 1 internal error.
USD is imported only when a USD file has to be compiled; rendering an IR
file (``.npz``) never loads ``pxr``.
"""

from __future__ import annotations

import argparse
import os
import sys
import traceback
from pathlib import Path

from whitted import __version__
from whitted.diagnostics import CompileError
from whitted.ir import SHADOW_RULES, IRError, SceneIR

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
        from whitted import ir

        return ir.load(path)
    if suffix not in USD_SUFFIXES:
        raise BadInput(f"{path}: expected a USD scene ({', '.join(USD_SUFFIXES)}) or a compiled IR (.npz)")
    from compiler import compile_file  # imports pxr

    return compile_file(path, variants)


def _warn(messages) -> None:
    for message in messages:
        print(f"warning: {message}", file=sys.stderr)


def cmd_compile(args: argparse.Namespace) -> int:
    scene = load_scene(args.scene, _parse_variants(args.variant))
    from whitted import ir

    output = Path(args.output or Path("out") / (Path(args.scene).stem + ".npz"))
    ir.save(scene, output)
    print(scene.summary())
    print(f"wrote {output}")
    return EXIT_OK


def cmd_render(args: argparse.Namespace) -> int:
    scene = load_scene(args.scene, _parse_variants(args.variant))
    _warn(scene.warnings)
    scene = scene.with_settings(
        width=args.width,
        height=args.height,
        samples_per_pixel=args.spp,
        max_depth=args.depth,
        seed=args.seed,
        shadow_rule=args.shadow_rule,
        background=tuple(args.background) if args.background else None,
        ambient=tuple(args.ambient) if args.ambient else None,
    )
    output = Path(args.output or Path("out") / (Path(args.scene).stem + ".png"))
    if output.suffix.lower() not in (".png", ".exr"):
        raise BadInput(f"{output}: the output must end in .png or .exr")
    from tracer import render, write_image

    result = render(scene, precision=args.precision, workers=args.workers, progress=not args.quiet)
    _warn(result.warnings)
    metadata = {
        "ImageDescription": scene.source,
        "whitted:settings": {
            **{k: v for k, v in vars(scene.settings).items()},
            "precision": args.precision,
        },
    }
    write_image(output, result.image, bits=args.bits, metadata=metadata)
    print(f"rendered {result.summary()} -> {output}")
    return EXIT_OK


def _positive_int(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a whole number, got {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be at least 1, got {value}")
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
        description="Compile USD scenes, render them with a recursive (Whitted) ray tracer, and grade submissions.",
    )
    parser.add_argument("--version", action="version", version=f"whitted {__version__}")
    parser.add_argument("--debug", action="store_true", help="show tracebacks of internal errors")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)

    def variant_option(p: argparse.ArgumentParser) -> None:
        p.add_argument(
            "--variant", action="append", metavar="SET=NAME", help="select variant NAME of variant set SET (repeatable)"
        )

    p = sub.add_parser("compile", help="compile a USD scene into a scene IR file (.npz)")
    p.add_argument("scene", help="USD scene (.usda, .usdc, .usdz)")
    p.add_argument("-o", "--output", help="IR file to write (default: out/SCENE.npz)")
    variant_option(p)
    p.set_defaults(run=cmd_compile)

    p = sub.add_parser("render", help="render a USD scene or an IR file to PNG or EXR")
    p.add_argument("scene", help="USD scene or compiled IR (.npz)")
    p.add_argument("-o", "--output", help="image to write, .png (sRGB) or .exr (linear); default out/SCENE.png")
    p.add_argument("--width", type=_positive_int, help="image width in pixels (alone: keeps the aspect ratio)")
    p.add_argument("--height", type=_positive_int, help="image height in pixels (alone: keeps the aspect ratio)")
    p.add_argument("--spp", type=_positive_int, help="samples per pixel (stratified, jittered)")
    p.add_argument("--depth", type=_positive_int, help="max recursion depth; 1 = no reflection or refraction")
    p.add_argument("--seed", type=int, help="seed of the sample jitter")
    p.add_argument("--shadow-rule", choices=SHADOW_RULES, help="opaque: anything blocks; transmissive: occluders pass kt")
    p.add_argument("--background", type=_non_negative_float, nargs=3, metavar=("R", "G", "B"), help="linear RGB of escaped rays")
    p.add_argument("--ambient", type=_non_negative_float, nargs=3, metavar=("R", "G", "B"), help="ambient light Ia, linear RGB")
    p.add_argument("--precision", choices=("float64", "float32"), default="float64", help="floating-point precision (default float64)")
    p.add_argument("--workers", type=_positive_int, default=1, help="worker processes (the image is identical for any number)")
    p.add_argument("--bits", type=int, choices=(8, 16), default=8, help="PNG bit depth (default 8)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    variant_option(p)
    p.set_defaults(run=cmd_render)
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
    except Exception as exc:  # noqa: BLE001 - the boundary between whitted and its user
        if args.debug or os.environ.get("WHITTED_DEBUG"):
            traceback.print_exc()
        print(f"internal error: {type(exc).__name__}: {exc} (run with --debug for a traceback)", file=sys.stderr)
        return EXIT_INTERNAL

if __name__ == "__main__":
    sys.exit(main())
