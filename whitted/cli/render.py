"""``whitted render``: a scene to a PNG (sRGB) or EXR (linear) image."""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import (
    EXIT_OK, BadInput, apply_overrides, load_checked_scene, positive_int, refuse, scene_options, tune_this_process, warn,
    writable_folder,
)


def add_parser(sub) -> None:
    p = sub.add_parser("render", help="render a USD scene or an IR file to PNG or EXR")
    p.add_argument("scene", help="USD scene or compiled IR (.npz)")
    p.add_argument("-o", "--output", help="image to write, .png (sRGB) or .exr (linear); default out/SCENE.png")
    scene_options(p)
    p.add_argument("--workers", type=positive_int, default=1, help="worker processes (the image is identical for any number)")
    p.add_argument("--bits", type=int, choices=(8, 16), help="PNG bit depth (default 8; not for EXR)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    tune_this_process()
    output = Path(args.output or Path("out") / (Path(args.scene).stem + ".png"))
    if output.suffix.lower() not in (".png", ".exr"):
        raise BadInput(f"{output}: the output must end in .png or .exr")
    if args.bits is not None and output.suffix.lower() == ".exr":
        refuse("--bits", f"-o {output}", "--bits is the bit depth of a PNG; an EXR holds 32-bit floats")
    scene = load_checked_scene(args)
    warn(scene.warnings)
    scene = apply_overrides(scene, args)
    writable_folder(output.parent)
    if output.is_dir():  # found now, not after the whole render
        raise BadInput(f"{output}: is a directory; give the image a file name")
    from whitted.core.image_io import write_image
    from whitted.tracer import render

    result = render(scene, precision=args.precision, workers=args.workers, progress=not args.quiet)
    warn(result.warnings)
    metadata = {
        "ImageDescription": scene.source,
        "whitted:settings": {**vars(scene.settings), "precision": args.precision},
    }
    write_image(output, result.image, bits=args.bits or 8, metadata=metadata)
    print(f"rendered {result.summary()} -> {output}")
    return EXIT_OK
