"""The scan: the image built up in scan-line order, as PNG frames and as an animated SVG."""

import subprocess
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from whitted.core.image_io import read_image
from whitted.core.image_io import encode_srgb
from whitted.cli import main
from whitted.simulation.scan import FRAMES, UNREVEALED, default_stride, frame_images, frame_rows

from conftest import SCENES, require_tool

NS = {"svg": "http://www.w3.org/2000/svg"}


def test_frame_rows_cover_the_image_once():
    assert default_stride(480) == 20 and len(frame_rows(480, 20)) == FRAMES
    assert frame_rows(10, 4) == [4, 8, 10]


def test_frames_reveal_rows_in_order():
    image = np.random.default_rng(0).random((10, 6, 3))
    frames = list(frame_images(image, 4))
    assert [i for i, _ in frames] == [0, 1, 2]
    _, second = frames[1]
    np.testing.assert_array_equal(second[:8], image[:8])
    np.testing.assert_array_equal(second[8], np.tile((0.9, 0.05, 0.05), (6, 1)))  # the scan line
    assert np.all(second[9] == UNREVEALED)
    np.testing.assert_array_equal(frames[-1][1], image)


def test_scan_cli_writes_frames_and_an_animated_svg(tmp_path, capsys):
    assert main(["scan", str(SCENES / "shadows.usda"), "--width", "48", "--stride", "9", "-o", str(tmp_path), "--quiet"]) == 0
    frames = sorted((tmp_path / "shadows.scan").glob("frame_*.png"))
    assert len(frames) == 4  # 36 rows, 9 a frame
    final, _ = read_image(tmp_path / "shadows.scan.png")
    first, _ = read_image(frames[0])
    np.testing.assert_array_equal(first[:9], final[:9])
    assert np.allclose(first[20:], encode_srgb(np.full(3, UNREVEALED)) / 255)
    root = ET.parse(tmp_path / "shadows.scan.svg").getroot()
    groups = root.findall(".//svg:g[@class='scan-frame']", NS)
    assert len(groups) == 4
    assert [g.get("visibility") for g in groups] == ["visible", "hidden", "hidden", "hidden"]
    starts = [float(g.find("svg:animate", NS).get("keyTimes").split(";")[1]) for g in groups]
    assert starts == pytest.approx([0.25, 0.25, 0.5, 0.75])  # frame 0 hides at 1/4, frame k shows at k/4
    cover = root.find(".//svg:rect[@id='unscanned']", NS)
    assert cover.find("svg:animate", NS).get("calcMode") == "discrete"
    rsvg = require_tool("rsvg-convert", "librsvg2-bin")
    subprocess.run([rsvg, str(tmp_path / "shadows.scan.svg"), "-o", str(tmp_path / "scan.png")], check=True)
    pixels, _ = read_image(tmp_path / "scan.png")
    image = root.find("svg:image", NS)
    x, y, h = (float(image.get(k)) for k in ("x", "y", "height"))
    np.testing.assert_allclose(pixels[int(y + h - 3), int(x + 5), :3], 0x30 / 255, atol=0.02)  # not scanned yet
