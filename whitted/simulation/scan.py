"""The interactive building-up of the image: scan-line order, as frames or as an animated SVG.

The image is revealed ``stride`` rows per frame (default: 24 frames, so
``stride = ceil(height / 24)``). PNG frames show the image so far, the rest
dark, and a red line at the scan line. The animated SVG shows the same, one
frame every ``seconds_per_frame``, looping, beside the ray tree of the current
pixel: the middle pixel of the last row of the frame.
"""

from __future__ import annotations

import base64
import math

import numpy as np

from .drawing import Svg, svg_number
from .tree import draw_tree

FRAMES = 24
UNREVEALED = 0.03  # linear grey of rows not yet traced (#303030 once sRGB-encoded)
SCAN_LINE = np.array([0.9, 0.05, 0.05])


def default_stride(height: int) -> int:
    return max(1, math.ceil(height / FRAMES))


def frame_rows(height: int, stride: int) -> list[int]:
    """Rows done after each frame: ``stride, 2 * stride, ..., height``."""
    return [min(height, k) for k in range(stride, height + stride, stride)]


def current_pixels(width: int, height: int, stride: int) -> list[tuple[int, int]]:
    """The pixel whose ray tree each frame shows."""
    return [(width // 2, rows - 1) for rows in frame_rows(height, stride)]


def frame_images(image: np.ndarray, stride: int):
    """Yield ``(index, frame)``: ``image`` revealed to each frame's scan line (linear RGB)."""
    height = image.shape[0]
    for index, rows in enumerate(frame_rows(height, stride)):
        frame = np.full_like(image, UNREVEALED)
        frame[:rows] = image[:rows]
        if rows < height:
            frame[rows] = SCAN_LINE
        yield index, frame


def scan_svg(snapshot: dict, image_png: bytes, stride: int, seconds_per_frame: float = 0.5) -> str:
    """An animated SVG of the scan; ``snapshot`` holds one probe per frame, in order."""
    scene = snapshot["scene"]
    width, height = scene["width"], scene["height"]
    rows = frame_rows(height, stride)
    n = len(rows)
    if len(snapshot["probes"]) != n:
        raise ValueError(f"the scan has {n} frames but the snapshot {len(snapshot['probes'])} probes")
    scale = min(520 / width, 440 / height)
    ix, iy = 20.0, 50.0
    svg = Svg(1100, 520)
    svg.add(svg.root, "rect", x="0", y="0", width="1100", height="520", fill="#ffffff")
    svg.text(svg.root, 20, 28, f"{scene.get('name', '')}: the image built up in scan-line order, {stride} rows a frame", 16, font_weight="bold")
    href = "data:image/png;base64," + base64.b64encode(image_png).decode("ascii")
    svg.add(svg.root, "image", x=svg_number(ix), y=svg_number(iy), width=svg_number(width * scale), height=svg_number(height * scale), href=href, preserveAspectRatio="none")
    duration = f"{n * seconds_per_frame:.2f}s"
    key_times = ";".join(f"{k / n:.6f}" for k in range(n))
    cover = svg.add(svg.root, "rect", id="unscanned", x=svg_number(ix), y=svg_number(iy + rows[0] * scale), width=svg_number(width * scale),
                    height=svg_number((height - rows[0]) * scale), fill="#303030")
    for attribute, values in (("y", [iy + r * scale for r in rows]), ("height", [(height - r) * scale for r in rows])):
        svg.add(cover, "animate", attributeName=attribute, values=";".join(svg_number(v) for v in values), keyTimes=key_times,
                calcMode="discrete", dur=duration, repeatCount="indefinite")
    marker = svg.add(svg.root, "circle", id="current-pixel", r="5", fill="none", stroke="#e01010", stroke_width="2",
                     cx=svg_number(ix + (snapshot["probes"][0]["pixel"][0] + 0.5) * scale), cy=svg_number(iy + (snapshot["probes"][0]["pixel"][1] + 0.5) * scale))
    svg.add(marker, "animate", attributeName="cy", keyTimes=key_times, calcMode="discrete", dur=duration, repeatCount="indefinite",
            values=";".join(svg_number(iy + (p["pixel"][1] + 0.5) * scale) for p in snapshot["probes"]))
    for k, probe in enumerate(snapshot["probes"]):
        x, y = probe["pixel"]
        group = draw_tree(svg, probe, area=(560.0, 50.0, 520.0, 440.0), heading=f"ray tree of pixel ({x}, {y})",
                          **{"class": "scan-frame", "visibility": "visible" if k == 0 else "hidden"})
        if n > 1:
            times, values = [0.0], ["visible" if k == 0 else "hidden"]
            if k > 0:
                times.append(k / n)
                values.append("visible")
            if k < n - 1:
                times.append((k + 1) / n)
                values.append("hidden")
            svg.add(group, "animate", attributeName="visibility", values=";".join(values),
                    keyTimes=";".join(f"{t:.6f}" for t in times), calcMode="discrete", dur=duration, repeatCount="indefinite")
    return svg.tostring()
