"""The explorer: one static HTML page to click any pixel of the image and see its process simulation.

The page holds everything (no server, no network, no framework; plain
JavaScript, with the per-pixel data gzip-compressed): the rendered image, the view of the scene drawn once (objects, frustum, window,
lights: :func:`~whitted.simulation.svg.draw_view` with one viewpoint framing
every probe) and, for each probe of a snapshot taken on a grid of pixels, the
parts of the simulation that change, drawn by the same code as
``whitted trace``'s SVG: the heading, the probed pixel, the rays
(:func:`~whitted.simulation.svg.draw_rays`) and the ray tree
(:func:`~whitted.simulation.tree.draw_tree`). A click on the image shows the
nearest grid pixel, saying which; the pointer on a tree node highlights that
ray, its hit and its shadow rays in the view. The address fragment
``#px=X,Y`` (and ``&ray=I``, a ray's ``data-ray`` index) selects a pixel (and
a ray), so a page can be linked to one ray of one pixel.
"""

from __future__ import annotations

import base64
import gzip
import json
import math
import xml.etree.ElementTree as ET

from .drawing import HEIGHT, IMAGE_PANEL, TREE_PANEL, WIDTH, Svg
from .viewpoint import DEFAULT_AZIMUTH, DEFAULT_ELEVATION
from .svg import draw_heading, draw_probed_pixel, draw_rays, draw_view, view_frame
from .text import printable
from .tree import draw_tree

MAX_PAGE_BYTES = 20_000_000
"""The page stays under this size (about 20 MB): ``whitted explore`` coarsens its default grid until it does."""
DEFAULT_PROBES = 4096
"""The default grid traces about this many pixels (then coarsens if the page would be too big)."""
TREE_AREA = (TREE_PANEL[0], TREE_PANEL[1], TREE_PANEL[2], IMAGE_PANEL[1] + IMAGE_PANEL[3] - TREE_PANEL[1])
"""The explorer's tree takes the simulation's tree and image panels: the image is beside the drawing."""


def default_grid(width: int, height: int) -> int:
    """The stride of a grid of about :data:`DEFAULT_PROBES` pixels over a ``width`` x ``height`` image."""
    return max(1, math.ceil(math.sqrt(width * height / DEFAULT_PROBES)))


def grid_pixels(width: int, height: int, grid: int) -> list[tuple[int, int]]:
    """Every ``grid``-th pixel in both directions from ``(0, 0)``, row by row."""
    return [(x, y) for y in range(0, height, grid) for x in range(0, width, grid)]


def _markup(elements) -> str:
    return "".join(ET.tostring(element, encoding="unicode") for element in elements)


def probe_parts(snapshot: dict, probe: dict, view) -> list[str]:
    """``[heading, probed pixel, rays, tree]``: the SVG markup of what changes from one probe to the next."""
    scratch = Svg(WIDTH, HEIGHT)
    heading, probed, rays = (scratch.add(scratch.root, "g") for _ in range(3))
    draw_heading(scratch, heading, snapshot, probe)
    draw_probed_pixel(scratch, probed, snapshot, probe, view.viewpoint)
    draw_rays(scratch, rays, probe, view)
    x, y = probe["pixel"]
    tree = draw_tree(scratch, probe, parent=scratch.root, area=TREE_AREA, heading=f"ray tree of pixel ({x}, {y})")
    return [_markup(heading), _markup(probed), _markup(rays), _markup([tree])]


def _drawing(snapshot: dict, view) -> str:
    """The page's SVG: the heading, the view of the scene and an empty tree, with slots the script fills."""
    svg = Svg(WIDTH, HEIGHT)
    svg.root.attrib.pop("xmlns")  # inline in HTML: the namespace is implied
    svg.root.set("id", "drawing")
    svg.root.attrib.pop("width")
    svg.root.attrib.pop("height")
    svg.add(svg.root, "rect", x="0", y="0", width=str(WIDTH), height=str(HEIGHT), fill="#ffffff")
    svg.add(svg.root, "g", id="heading")
    draw_view(svg, snapshot, None, view)
    slot = svg.add(svg.root, "g", id="tree-slot")
    x0, y0, w, h = TREE_AREA
    svg.add(slot, "rect", x=x0, y=y0, width=w, height=h, fill="#ffffff", stroke="#cccccc")
    ET.indent(svg.root)
    return ET.tostring(svg.root, encoding="unicode")


def packed(value) -> str:
    """``value`` as JSON, gzip-compressed and base64-encoded: the page's data, which its script unpacks.

    The markup of thousands of trees repeats itself, and compresses about
    twentyfold; base64 holds no character that could end the ``<script>``.
    """
    text = json.dumps(value, ensure_ascii=False, separators=(",", ":"))
    return base64.b64encode(gzip.compress(text.encode("utf-8"), compresslevel=9, mtime=0)).decode("ascii")


def unpacked(text: str):
    """The value :func:`packed` packed (for tests and for anyone reading a page's data)."""
    return json.loads(gzip.decompress(base64.b64decode(text)).decode("utf-8"))


def explorer_page(snapshot: dict, image_png: bytes, grid: int, *, azimuth: float = DEFAULT_AZIMUTH,
                  elevation: float = DEFAULT_ELEVATION) -> str:
    """The explorer's ``index.html`` for ``snapshot`` (canonical, with a scene header) whose probes are the
    pixels of a ``grid`` (:func:`grid_pixels`); ``image_png`` is the rendered image.

    Raises ``ValueError`` if a grid pixel has no probe.
    """
    scene = snapshot["scene"]
    width, height = scene["width"], scene["height"]
    by_pixel = {tuple(p["pixel"]): p for p in snapshot["probes"] if "pixel" in p}
    missing = [pixel for pixel in grid_pixels(width, height, grid) if pixel not in by_pixel]
    if missing:
        raise ValueError(f"the snapshot has no probe of grid pixel {missing[0]} (and {len(missing) - 1} more)")
    probes = [by_pixel[pixel] for pixel in grid_pixels(width, height, grid)]
    view = view_frame(snapshot, probes, azimuth, elevation)
    data = {"width": width, "height": height, "grid": grid,
            "probes": {f"{p['pixel'][0]},{p['pixel'][1]}": probe_parts(snapshot, p, view) for p in probes}}
    name = printable(scene.get("name", "scene"))
    image = "data:image/png;base64," + base64.b64encode(image_png).decode("ascii")
    return PAGE.format(
        name=_html(name), image=image, width=width, height=height, grid=grid, count=len(probes),
        drawing=_drawing(snapshot, view), data=packed(data), style=STYLE, script=SCRIPT,
    )


def _html(text: str) -> str:
    return text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;").replace('"', "&quot;")


STYLE = """
body { font-family: "DejaVu Sans", Arial, sans-serif; margin: 12px; color: #222; background: #fafafa; }
h1 { font-size: 18px; margin: 0 0 8px 0; }
main { display: grid; grid-template-columns: minmax(280px, 32fr) 68fr; gap: 14px; align-items: start; }
#frame { position: relative; line-height: 0; cursor: crosshair; }
#image { width: 100%; height: auto; image-rendering: pixelated; border: 1px solid #bbb; }
#marker { position: absolute; width: 14px; height: 14px; margin: -8px 0 0 -8px; border: 2px solid #d62728;
          border-radius: 50%; pointer-events: none; box-shadow: 0 0 0 1px #fff; }
#status { font-size: 14px; margin: 8px 0; min-height: 2.6em; }
.help { font-size: 12px; color: #555; }
#drawing { width: 100%; height: auto; background: #fff; border: 1px solid #ccc; }
#drawing [data-ray] { cursor: pointer; }
#rays.dimmed > * { opacity: 0.12; }
#rays.dimmed > .hl { opacity: 1; stroke-width: 4.5; }
#rays.dimmed > circle.hl { r: 6px; }
#tree-slot .node.hl circle { stroke: #d62728; stroke-width: 3; }
"""

SCRIPT = r"""
async function unpack(text) {
  // The trees are gzip-compressed JSON in base64 (see explorer.packed); browsers decompress gzip natively.
  const bytes = Uint8Array.from(atob(text.trim()), function (c) { return c.charCodeAt(0); });
  const stream = new Blob([bytes]).stream().pipeThrough(new DecompressionStream("gzip"));
  return JSON.parse(await new Response(stream).text());
}

(async function () {
  "use strict";
  document.getElementById("status").textContent = "unpacking the ray trees…";
  const data = await unpack(document.getElementById("probes").textContent);
  const image = document.getElementById("image"), marker = document.getElementById("marker");
  const status = document.getElementById("status"), drawing = document.getElementById("drawing");
  const slots = ["heading", "probed", "rays", "tree-slot"].map(function (id) { return document.getElementById(id); });
  const rays = slots[2], tree = slots[3];
  const lastX = Math.floor((data.width - 1) / data.grid) * data.grid;
  const lastY = Math.floor((data.height - 1) / data.grid) * data.grid;
  let pinned = null;

  function clamp(v, low, high) { return Math.min(Math.max(v, low), high); }

  function highlight(index) {
    rays.classList.toggle("dimmed", index !== null);
    drawing.querySelectorAll(".hl").forEach(function (el) { el.classList.remove("hl"); });
    if (index === null) return;
    drawing.querySelectorAll('[data-ray="' + index + '"]').forEach(function (el) { el.classList.add("hl"); });
  }

  function show(x, y, ray) {
    x = clamp(x, 0, data.width - 1); y = clamp(y, 0, data.height - 1);
    const gx = clamp(Math.round(x / data.grid) * data.grid, 0, lastX);
    const gy = clamp(Math.round(y / data.grid) * data.grid, 0, lastY);
    const parts = data.probes[gx + "," + gy];
    slots.forEach(function (slot, i) { slot.innerHTML = parts[i]; });
    document.body.dataset.shown = gx + "," + gy;
    status.textContent = (gx === x && gy === y)
      ? "pixel (" + x + ", " + y + "): its ray tree is traced"
      : "pixel (" + x + ", " + y + ") clicked: showing the nearest traced pixel (" + gx + ", " + gy +
        "); trees are traced every " + data.grid + " pixels";
    marker.style.left = ((gx + 0.5) / data.width * 100) + "%";
    marker.style.top = ((gy + 0.5) / data.height * 100) + "%";
    pinned = ray;
    highlight(pinned);
  }

  function fromHash() {
    const px = /px=(\d+),(\d+)/.exec(location.hash), ray = /ray=(\d+)/.exec(location.hash);
    if (px) show(+px[1], +px[2], ray ? ray[1] : null);
    else show(Math.floor(data.width / 2), Math.floor(data.height / 2), null);
  }

  image.addEventListener("click", function (event) {
    const box = image.getBoundingClientRect();
    const x = Math.floor((event.clientX - box.left) / box.width * data.width);
    const y = Math.floor((event.clientY - box.top) / box.height * data.height);
    location.hash = "px=" + clamp(x, 0, data.width - 1) + "," + clamp(y, 0, data.height - 1);
  });
  tree.addEventListener("mouseover", function (event) {
    const node = event.target.closest("[data-ray]");
    if (node) highlight(node.dataset.ray);
  });
  tree.addEventListener("mouseleave", function () { highlight(pinned); });
  tree.addEventListener("click", function (event) {
    const node = event.target.closest("[data-ray]");
    const px = /px=(\d+),(\d+)/.exec(location.hash);
    const at = px ? px[1] + "," + px[2] : document.body.dataset.shown;
    location.hash = "px=" + at + (node ? "&ray=" + node.dataset.ray : "");
  });
  window.addEventListener("hashchange", fromHash);
  fromHash();
  document.body.dataset.ready = "true";
})();
"""

PAGE = """<!DOCTYPE html>
<html lang="en">
<head>
<meta charset="utf-8">
<title>{name}: ray trees of its pixels</title>
<style>{style}</style>
</head>
<body>
<h1>{name}: click a pixel to see its ray tree</h1>
<main>
<section>
<div id="frame"><img id="image" src="{image}" width="{width}" height="{height}" alt="the rendered image, {width} x {height} pixels"><div id="marker"></div></div>
<p id="status"></p>
<p class="help">Ray trees are traced for the {count} pixels whose x and y are multiples of {grid}; a click shows the nearest of them.
Point at a node of the tree to highlight its ray, hit and shadow rays in the view; click it to keep it highlighted.
Every ray, hit and node has a tooltip with its numbers. The address (<code>#px=X,Y&amp;ray=I</code>) links to what is shown.</p>
</section>
<section>
{drawing}
</section>
</main>
<script type="application/octet-stream" id="probes" data-encoding="gzip, base64">{data}</script>
<script>{script}</script>
</body>
</html>
"""
