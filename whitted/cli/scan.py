"""``whitted scan``: the image built up in scan-line order, as PNG frames and as an animated SVG."""

from __future__ import annotations

import argparse
from pathlib import Path

from .common import (
    EXIT_OK, BadInput, positive_int, scene_options, scene_with_options, tune_this_process, warn, writable_folder, write_text,
)


def add_parser(sub) -> None:
    p = sub.add_parser("scan", help="the image built up in scan-line order: PNG frames and an animated SVG with ray trees")
    p.add_argument("scene", help="USD scene or compiled IR (.npz)")
    p.add_argument("-o", "--output", default="out", help="folder for the files (default: out)")
    p.add_argument("--stride", type=positive_int, help="rows per frame (default: height / 24, rounded up)")
    p.add_argument("--format", default="png,svg", help="png (frames), svg (animated) or both (default)")
    scene_options(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    tune_this_process()
    scene = scene_with_options(args)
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
    directory = writable_folder(Path(args.output))
    name = Path(args.scene).stem
    result = render(scene, precision=args.precision, progress=not args.quiet)
    warn(result.warnings)
    image_path = write_image(directory / f"{name}.scan.png", result.image)  # never the SCENE.png of a render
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
        path = write_text(directory / f"{name}.scan.svg", scan_svg(document, image_path.read_bytes(), stride))
        print(f"wrote {path} ({len(probes)} frames, {stride} rows a frame)")
    return EXIT_OK
