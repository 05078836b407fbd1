"""The HTML report: the class page (table sorted by score, histogram) and one page per student.

``REPORT/index.html`` lists the class, highest score first, above a histogram
of the scores (matplotlib). ``REPORT/<student>/index.html`` shows per case the
golden, the submitted image and a heat-map of their CIEDE2000 difference side
by side, the metrics, the credit per concept, the diagnoses and the lines,
and per probe pixel the golden and the submitted ray trees drawn by
:func:`whitted.simulation.svg.draw_tree`, with the rays the diff did not
match listed under them. Every string from a submission is escaped; every
file is written atomically. The golden images are written once, to
``REPORT/golden/<case>.png``.
"""

from __future__ import annotations

import html
import io
from pathlib import Path
from urllib.parse import quote

import numpy as np

from whitted.core.files import atomic_path

from .outputs import report_folder_name

HEATMAP_MAX = 20.0
"""CIEDE2000 at the top of the heat-map's colour scale (a difference of 20 is glaring)."""


def _png(array: np.ndarray, **options) -> bytes:
    from matplotlib.image import imsave

    stream = io.BytesIO()
    imsave(stream, array, format="png", **options)
    return stream.getvalue()


def _write(path: Path, data: bytes | str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_bytes(data.encode("utf-8") if isinstance(data, str) else data)


def srgb_png(srgb: np.ndarray) -> bytes:
    """An sRGB-encoded ``(H, W, 3)`` image in [0, 1] as 8-bit PNG bytes (codes as they are)."""
    return _png(np.round(np.clip(srgb, 0, 1) * 255).astype(np.uint8))


def heatmap_png(delta: np.ndarray) -> bytes:
    """A per-pixel CIEDE2000 map ``(H, W)`` as a magma heat-map, 0 black to :data:`HEATMAP_MAX` and over white-yellow."""
    return _png(np.asarray(delta, np.float64), cmap="magma", vmin=0.0, vmax=HEATMAP_MAX)


def write_goldens(report: Path, golden) -> None:
    """``REPORT/golden/<case>.png`` for every case (the student pages link to them)."""
    for case in golden.cases:
        _write(Path(report) / "golden" / f"{case.name}.png", srgb_png(case.reference.srgb))


STYLE = """
body { font-family: DejaVu Sans, Arial, sans-serif; margin: 24px; color: #222; }
table { border-collapse: collapse; margin: 12px 0; }
th, td { border: 1px solid #ccc; padding: 4px 10px; text-align: left; }
th { background: #f0f0f0; }
.images { display: flex; gap: 16px; align-items: flex-start; }
.images figure { margin: 0; }
.images img { width: 320px; image-rendering: pixelated; border: 1px solid #999; }
.diagnosis { color: #a00; }
.trees { display: flex; gap: 16px; flex-wrap: wrap; }
.mismatch { color: #a00; }
"""


def _page(title: str, body: str) -> str:
    return (
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
        f"<title>{html.escape(title)}</title><style>{STYLE}</style></head>\n<body>\n{body}\n</body></html>\n"
    )


def write_student_page(folder: Path, result: dict, assets: dict) -> Path:
    """``<folder>/index.html`` and its images for one student's ``result`` (``assets`` from the grading)."""
    from whitted.simulation.svg import Svg, draw_tree

    esc = html.escape
    parts = [f"<h1>{esc(result['student'])}: {result['total']:g} / {result['max']:g}</h1>", '<p><a href="../index.html">the class</a></p>']
    if result["lines"]:
        parts.append("<ul class=\"lines\">" + "".join(f"<li>{esc(line)}</li>" for line in result["lines"]) + "</ul>")
    for case in result["cases"]:
        name = case["case"]
        drawn = assets.get(name, {})
        parts.append(f"<h2 id=\"case-{esc(name)}\">case {esc(name)}: {case['score']:g} / {case['points']:g}</h2>")
        if case.get("status") == "failed":  # its golden failed: nothing to show but why
            parts.append("<ul class=\"lines\">" + "".join(f"<li>{esc(line)}</li>" for line in case["lines"]) + "</ul>")
            continue
        figures = [f"<figure><img alt=\"golden {esc(name)}\" src=\"../golden/{quote(name)}.png\"><figcaption>golden</figcaption></figure>"]
        submitted = drawn.get("submitted")
        if submitted is not None:
            _write(folder / f"{name}.submitted.png", srgb_png(submitted))
            figures.append(f"<figure><img alt=\"submitted {esc(name)}\" src=\"{quote(name)}.submitted.png\"><figcaption>submitted</figcaption></figure>")
            if drawn.get("delta") is not None:
                _write(folder / f"{name}.difference.png", heatmap_png(drawn["delta"]))
                figures.append(
                    f"<figure><img alt=\"difference {esc(name)}\" src=\"{quote(name)}.difference.png\">"
                    f"<figcaption>difference (dE2000, black 0 to yellow {HEATMAP_MAX:g})</figcaption></figure>"
                )
        else:
            figures.append("<figure><p>(no image graded)</p><figcaption>submitted</figcaption></figure>")
        parts.append("<div class=\"images\">" + "".join(figures) + "</div>")
        image = case["image"]
        metrics = ", ".join(f"{k} {v:.4g}" if isinstance(v, float) else f"{k} {v}" for k, v in image["metrics"].items() if v is not None)
        level = {"full": "full credit", "partial": "partial credit", "none": "no credit"}.get(image["level"], image["level"])
        parts.append(f"<p>image: <b>{esc(level)}</b>. {esc(metrics)}</p>")
        if image["reasons"]:
            parts.append("<ul>" + "".join(f"<li>{esc(r)}</li>" for r in image["reasons"]) + "</ul>")
        rows = "".join(f"<tr><td>{esc(c)}</td><td>{v:.0%}</td></tr>" for c, v in case["concepts"].items())
        parts.append(f"<table class=\"concepts\"><tr><th>concept</th><th>credit</th></tr>{rows}</table>")
        for d in case["diagnoses"]:
            parts.append(f"<p class=\"diagnosis\"><b>[{esc(d['code'])}]</b> ({esc(d['concept'])}) {esc(d['message'])}</p>")
        if case["lines"]:
            parts.append("<ul class=\"lines\">" + "".join(f"<li>{esc(line)}</li>" for line in case["lines"]) + "</ul>")
        for probe, (golden_tree, student_tree, status) in sorted(drawn.get("trees", {}).items()):
            trees = []
            for heading, tree in (("golden", golden_tree), ("submitted", student_tree)):
                if tree is None:
                    trees.append(f"<div><p>{heading}: no tree</p></div>")
                    continue
                svg = Svg(540, 470)
                draw_tree(svg, tree["probes"][0], area=(0, 0, 540, 470), heading=f"{heading} ray tree, pixel {probe[0]}, {probe[1]}")
                trees.append("<div>" + svg.tostring().split("\n", 1)[1] + "</div>")
            parts.append(f"<h3>probe pixel ({probe[0]}, {probe[1]})</h3><div class=\"trees\">" + "".join(trees) + "</div>")
            wrong = {path: s for path, s in status.items() if s != "ok"}
            if wrong:
                parts.append("<ul class=\"mismatch\">" + "".join(f"<li>ray {esc(str(p))}: {esc(str(s))}</li>" for p, s in sorted(wrong.items())) + "</ul>")
    path = folder / "index.html"
    _write(path, _page(f"{result['student']}: grades", "\n".join(parts)))
    return path


def write_class_page(report: Path, results: list[dict]) -> Path:
    """``REPORT/index.html``: the class sorted by score (highest first) and ``histogram.png`` of the scores."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    report = Path(report)
    rows = sorted(results, key=lambda r: (-r["total"], r["student"]))
    top = max([r["max"] for r in results] + [1.0])
    figure, axes = plt.subplots(figsize=(6, 3), dpi=100)
    axes.hist([r["total"] for r in results], bins=10, range=(0, top), color="#1f77b4", edgecolor="#222222")
    axes.set_xlabel("score")
    axes.set_ylabel("students")
    axes.set_title(f"{len(results)} students")
    figure.tight_layout()
    stream = io.BytesIO()
    figure.savefig(stream, format="png")
    plt.close(figure)
    _write(report / "histogram.png", stream.getvalue())
    esc = html.escape
    body = ["<h1>Grades</h1>", '<img id="histogram" alt="histogram of the scores" src="histogram.png">',
            '<table id="class"><tr><th>#</th><th>student</th><th>score</th><th>max</th><th>diagnoses</th></tr>']
    for rank, r in enumerate(rows, 1):
        codes = sorted({d["code"] for case in r["cases"] for d in case["diagnoses"]})
        link = quote(report_folder_name(r["student"])) + "/index.html"
        body.append(
            f"<tr class=\"student\"><td>{rank}</td><td><a href=\"{link}\">{esc(r['student'])}</a></td>"
            f"<td>{r['total']:g}</td><td>{r['max']:g}</td><td>{esc(', '.join(codes) or '-')}</td></tr>"
        )
    body.append("</table>")
    path = report / "index.html"
    _write(path, _page("Grades", "\n".join(body)))
    return path
