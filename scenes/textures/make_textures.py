"""Make the image textures of the scenes (run once; the PNGs are committed).

    python scenes/textures/make_textures.py

* ``bricks.png``: 128 x 128 sRGB bricks in running bond, made to tile with no
  seam: the pattern is periodic over the image, so repeat wrapping is seamless.
* ``globe.png``: 256 x 128 sRGB latitude-longitude map (u = longitude,
  v = latitude): oceans, noise continents, ice caps and a 30-degree graticule,
  so a textured sphere shows where its poles and its seam are.
"""

from pathlib import Path

import numpy as np
import OpenImageIO as oiio

from whitted.core.colours import srgb_encode

HERE = Path(__file__).parent


def save(name: str, rgb: np.ndarray) -> None:
    pixels = np.round(srgb_encode(rgb) * 255).astype(np.uint8)
    spec = oiio.ImageSpec(pixels.shape[1], pixels.shape[0], 3, oiio.UINT8)
    out = oiio.ImageOutput.create(str(HERE / name))
    out.open(str(HERE / name), spec)
    out.write_image(pixels)
    out.close()


def bricks(size: int = 128) -> np.ndarray:
    rng = np.random.default_rng(7)
    y, x = np.mgrid[0:size, 0:size]
    rows, cols = 4, 2  # bricks of 64 x 32 texels, rows shifted by half a brick
    h, w = size // rows, size // cols
    row = y // h
    shifted = (x + (row % 2) * (w // 2)) % size
    brick = shifted // w
    local_x, local_y = shifted % w, y % h
    mortar = (local_x < 3) | (local_y < 3)
    tone = rng.uniform(0.75, 1.15, size=(rows, cols))[row, brick]
    grain = 1 + 0.08 * np.sin(x * 0.9 + y * 1.7) * np.cos(y * 0.6)
    base = np.array([0.45, 0.12, 0.06]) * (tone * grain)[..., None]
    return np.where(mortar[..., None], np.array([0.62, 0.6, 0.55]), base)


def globe(width: int = 256, height: int = 128) -> np.ndarray:
    v, u = (np.mgrid[0:height, 0:width] + 0.5) / np.array([height, width])[:, None, None]
    lon, lat = (u - 0.5) * 2 * np.pi, (0.5 - v) * np.pi  # image row 0 is the north pole
    rng = np.random.default_rng(3)
    land = np.zeros_like(u)
    for k in range(1, 6):  # smooth periodic noise in longitude: no seam at u = 0 and 1
        a, b, c = rng.normal(size=3)
        land += (np.sin(k * lon + a) * np.cos(k * lat * 1.5 + b) + 0.3 * c) / k
    ocean = np.array([0.02, 0.1, 0.35])
    ground = np.array([0.12, 0.32, 0.06])
    rgb = np.where((land > 0.25)[..., None], ground, ocean)
    rgb = np.where((np.abs(lat) > np.radians(70))[..., None], np.array([0.85, 0.88, 0.9]), rgb)
    grid = (np.abs((np.degrees(lon) + 180) % 30) < 1.2) | (np.abs((np.degrees(lat) + 90) % 30) < 1.2)
    return np.where(grid[..., None], np.array([0.9, 0.8, 0.2]), rgb)


if __name__ == "__main__":
    save("bricks.png", bricks())
    save("globe.png", globe())
    print("wrote", HERE / "bricks.png", HERE / "globe.png")
