"""The HTML report: the class page (a students-by-cases matrix) and one page per student.

``REPORT/index.html`` is the class at a glance: a matrix of every student's
score in every case, each cell coloured by its share of the case's points
(:func:`whitted.grader.report_format.share_colour`) and printing its number;
per-case statistics (mean, median, minimum, how many at full points); how
often each diagnosis code was filed; the similar submissions
(:mod:`whitted.grader.similarity`); and a histogram of the totals. Every
column sorts on a click on its header (a small script in the page: no
network, no library; the page works opened from disk).

``REPORT/<student>/index.html`` starts with what is wrong: the per-case
scores and every diagnosis with its message. Then each case: the golden, the
submitted image and a heat-map of their CIEDE2000 difference; the metrics and
credit per concept; the diagnoses; and per probe pixel the golden and the
submitted ray trees, each drawn at its own size with the rays that differ
marked on it (:mod:`whitted.grader.report_trees`) and explained in a
numbered list. Cases at full points are folded away. A legend explains the
marks.

Every string from a submission is escaped; every file is written atomically.
The golden images are written once, to ``REPORT/golden/<case>.png``. Scores
are shown by :func:`whitted.grader.report_format.score_text` everywhere.
"""

from __future__ import annotations

import html
import io
import re
import statistics
from pathlib import Path
from urllib.parse import quote

import numpy as np

from whitted.core.files import atomic_path

from .outputs import report_folder_name
from .report_format import percent_text, score_text, share_colour

HEATMAP_MAX = 20.0
"""CIEDE2000 at the top of the heat-map's colour scale (a difference of 20 is glaring)."""
MAGMA = ("#000004", "#1d1147", "#51127c", "#832681", "#b73779", "#e75263", "#fc8961", "#fec488", "#fcfdbf")
"""matplotlib's magma at 0, 1/8, ... 1: the heat-map's colour bar on the page."""
IMAGE_WIDTH = 320
"""How wide an image is shown: small images are enlarged (pixelated) up to this width, large ones shrunk to it."""
LISTED_ITEMS = 12
"""Differences listed under a probe's trees (all are numbered in the drawing)."""
SIMILAR_BEGIN, SIMILAR_END = "<!-- similar:begin -->", "<!-- similar:end -->"
"""The student page's block for the similar submissions, filled in once the whole class is graded."""

esc = html.escape
NONE = '<span class="muted">-</span>'
CODE = '<span class="code">{}</span>'


def _png(array: np.ndarray, **options) -> bytes:
    from matplotlib.image import imsave

    stream = io.BytesIO()
    # The fastest zlib level: a report of 300 students writes thousands of these, and they are viewed, not archived.
    imsave(stream, array, format="png", pil_kwargs={"compress_level": 1}, **options)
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
* { box-sizing: border-box; }
body { font-family: DejaVu Sans, Arial, sans-serif; margin: 20px 24px; color: #222; font-size: 14px; line-height: 1.35; }
h1 { font-size: 24px; margin: 4px 0 10px; }
h2 { font-size: 18px; margin: 18px 0 8px; }
h3 { font-size: 15px; margin: 12px 0 6px; }
a { color: #0b57a4; }
table { border-collapse: collapse; margin: 8px 0; }
th, td { border: 1px solid #c8c8c8; padding: 3px 7px; text-align: left; vertical-align: top; }
th { background: #f0f0f0; }
td.num, th.num { text-align: right; font-variant-numeric: tabular-nums; }
.muted { color: #666; }
.code { font-family: DejaVu Sans Mono, monospace; font-size: 12px; background: #f3e8e8; color: #8a1010; border-radius: 3px;
        padding: 0 4px; white-space: nowrap; display: inline-block; margin: 1px 2px 1px 0; }
.wrap { max-width: 100%; overflow-x: auto; }
.crumbs { margin: 0; }
/* the class page */
table.matrix { width: 100%; }
table.matrix th[data-sort] { cursor: pointer; user-select: none; }
table.matrix th[data-sort]:hover, table.matrix th[data-sort]:focus { background: #e2e8f0; outline: none; }
table.matrix th[aria-sort="ascending"]::after { content: " \\25B2"; font-size: 9px; }
table.matrix th[aria-sort="descending"]::after { content: " \\25BC"; font-size: 9px; }
table.matrix th.case { vertical-align: bottom; padding: 4px 2px; }
table.matrix th.case span { writing-mode: vertical-rl; transform: rotate(180deg); white-space: nowrap; display: inline-block; max-height: 150px;
                            overflow: hidden; text-overflow: ellipsis; }
table.matrix td.cell { text-align: right; font-variant-numeric: tabular-nums; min-width: 38px; padding: 3px 4px; }
table.matrix td.student { overflow-wrap: anywhere; min-width: 150px; }
table.matrix td.codes { min-width: 120px; }
table.matrix td.similar { min-width: 110px; overflow-wrap: anywhere; }
table.matrix tfoot td, table.matrix tfoot th { background: #f7f7f7; font-size: 12px; }
.scale { display: flex; align-items: center; gap: 6px; margin: 4px 0 8px; font-size: 12px; }
.scale span.swatch { display: inline-block; width: 34px; text-align: center; border: 1px solid #bbb; padding: 1px 0; }
.flag { color: #7a4a00; }
/* the student page */
.overview table.summary td.score { text-align: right; white-space: nowrap; font-variant-numeric: tabular-nums; }
.overview table.summary tr.total td { font-weight: bold; background: #f7f7f7; }
ul.wrong { margin: 6px 0; padding-left: 20px; }
ul.wrong li { margin: 3px 0; }
ul.wrong .cases { color: #555; font-size: 12px; }
aside.similar { border: 2px solid #c98a00; background: #fff8e6; padding: 6px 12px; margin: 8px 0; }
aside.similar h2 { margin: 2px 0 4px; font-size: 16px; }
aside.legend { border: 1px solid #ccc; background: #fafafa; padding: 4px 12px; margin: 14px 0; font-size: 13px; }
aside.legend ul { margin: 4px 0; padding-left: 0; list-style: none; columns: 2; column-gap: 28px; }
aside.legend li { margin: 2px 0; break-inside: avoid; }
aside.legend svg { vertical-align: middle; margin-right: 4px; }
section.case { border-top: 1px solid #ddd; margin-top: 6px; }
section.case > details > summary { cursor: pointer; padding: 6px 0; font-size: 16px; }
section.case > details > summary .name { font-weight: bold; }
.images { display: flex; gap: 14px; flex-wrap: wrap; align-items: flex-start; margin: 6px 0; }
.images figure { margin: 0; }
.images img { image-rendering: pixelated; border: 1px solid #999; display: block; }
.images figcaption { font-size: 12px; color: #444; }
.colourbar { display: inline-block; width: 90px; height: 9px; vertical-align: middle; border: 1px solid #999;
             background: linear-gradient(to right, MAGMA); }
p.metrics { font-size: 12px; color: #444; margin: 4px 0; }
p.diagnosis { color: #8a1010; margin: 4px 0; }
.probes { display: flex; flex-wrap: wrap; gap: 4px 36px; align-items: flex-start; }
.probe { margin: 8px 0 12px; max-width: 100%; }
.probe ol.differences, .probe p { width: 0; min-width: 100%; }  /* as wide as the trees, never wider */
.probe > summary { cursor: pointer; color: #2d6a2d; }
.trees { display: flex; gap: 14px; flex-wrap: wrap; align-items: flex-start; }
.trees svg { display: block; }
.no-tree { border: 1px dashed #bbb; padding: 24px 18px; color: #777; }
ol.differences { margin: 6px 0; padding-left: 28px; font-size: 13px; }
ol.differences li { margin: 2px 0; }
ol.differences .where { font-weight: bold; }
""".replace("MAGMA", ", ".join(MAGMA))


SORT_SCRIPT = """
(function () {
  // Sort a table's body rows by the column whose header is clicked (again: the other way). A cell's
  // data-value is its key (a number where the header says data-sort="number"), else its text.
  function key(row, index, numeric) {
    var cell = row.cells[index];
    var value = cell ? (cell.getAttribute("data-value") !== null ? cell.getAttribute("data-value") : cell.textContent) : "";
    if (!numeric) return value.trim().toLowerCase();
    var number = parseFloat(value);
    return isNaN(number) ? -Infinity : number;
  }
  function sortBy(table, header) {
    var numeric = header.getAttribute("data-sort") === "number";
    var index = header.cellIndex;
    var ascending = header.getAttribute("aria-sort") !== "ascending";
    if (header.getAttribute("aria-sort") === null && header.hasAttribute("data-descending")) ascending = false;
    var body = table.tBodies[0];
    var rows = Array.prototype.slice.call(body.rows);
    rows.sort(function (a, b) {
      var x = key(a, index, numeric), y = key(b, index, numeric);
      return (x < y ? -1 : x > y ? 1 : 0) * (ascending ? 1 : -1);
    });
    rows.forEach(function (row) { body.appendChild(row); });
    Array.prototype.forEach.call(table.tHead.rows[0].cells, function (cell) { cell.removeAttribute("aria-sort"); });
    header.setAttribute("aria-sort", ascending ? "ascending" : "descending");
  }
  Array.prototype.forEach.call(document.querySelectorAll("table.sortable"), function (table) {
    Array.prototype.forEach.call(table.tHead.rows[0].cells, function (header) {
      if (!header.hasAttribute("data-sort")) return;
      header.tabIndex = 0;
      header.title = "sort by this column (click again: the other way)";
      header.addEventListener("click", function () { sortBy(table, header); });
      header.addEventListener("keydown", function (event) {
        if (event.key === "Enter" || event.key === " ") { event.preventDefault(); sortBy(table, header); }
      });
    });
  });
})();
"""


def _page(title: str, body: str, script: str = "") -> str:
    script = f"\n<script>{script}</script>" if script else ""
    return (
        "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">"
        "<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">"
        f"<title>{esc(title)}</title><style>{STYLE}</style></head>\n<body>\n{body}{script}\n</body></html>\n"
    )


def _student_link(student: str, prefix: str = "") -> str:
    return prefix + quote(report_folder_name(student)) + "/index.html"


def _codes(case: dict) -> list[str]:
    return list(dict.fromkeys(d["code"] for d in case["diagnoses"]))


def _share(score: float, points: float) -> float:
    return score / points if points > 0 else 1.0


def _score_cell(score: float, points: float, extra: str = "", show_points: bool = False, css: str = "cell") -> str:
    background, colour = share_colour(_share(score, points))
    text = score_text(score) + (f" / {score_text(points)}" if show_points else "")
    return (f"<td class=\"{css}\" data-value=\"{score!r}\" style=\"background:{background};color:{colour}\""
            f" title=\"{esc(score_text(score))} of {esc(score_text(points))} points{esc(extra)}\">{esc(text)}</td>")


# ---------------------------------------------------------------- the student's page


LEVELS = {"full": "full credit", "partial": "partial credit", "none": "no credit"}


def _image_word(case: dict) -> str:
    image = case["image"]
    return LEVELS.get(image["level"], image["level"])


def _overview(result: dict) -> str:
    rows = []
    for case in result["cases"]:
        name = case["case"]
        short = [f"{c} {percent_text(v)}" for c, v in case["concepts"].items() if v < 1]
        codes = "".join(f"<a class=\"code\" href=\"#case-{esc(quote(name))}\">{esc(c)}</a>" for c in _codes(case))
        rows.append(
            f"<tr><td><a href=\"#case-{esc(quote(name))}\">{esc(name)}</a></td>"
            + _score_cell(case["score"], case["points"], show_points=True, css="score")
            + f"<td>{esc(_image_word(case))}</td><td>{esc(', '.join(short)) or NONE}</td>"
            f"<td>{codes or NONE}</td></tr>"
        )
    rows.append(f"<tr class=\"total\"><td>total</td>{_score_cell(result['total'], result['max'], show_points=True, css='score')}"
                "<td></td><td></td><td></td></tr>")
    table = ("<table class=\"summary\"><thead><tr><th>case</th><th class=\"num\">score</th><th>image</th>"
             "<th>concepts short of full credit</th><th>diagnoses</th></tr></thead><tbody>" + "".join(rows) + "</tbody></table>")
    by_code: dict[tuple[str, str], dict] = {}  # one entry per code and concept (self-intersection may cost two concepts)
    for case in result["cases"]:
        for d in case["diagnoses"]:
            entry = by_code.setdefault((d["code"], d["concept"]), {"diagnosis": d, "cases": []})
            if case["case"] not in entry["cases"]:
                entry["cases"].append(case["case"])
    if by_code:
        items = []
        for (code, _), entry in by_code.items():
            d = entry["diagnosis"]
            where = ", ".join(f"<a href=\"#case-{esc(quote(c))}\">{esc(c)}</a>" for c in entry["cases"])
            items.append(f"<li><span class=\"code\">{esc(code)}</span> <i>({esc(d['concept'])})</i> {esc(d['message'])} "
                         f"<span class=\"cases\">in {len(entry['cases'])} case{'s' if len(entry['cases']) != 1 else ''}: {where}</span></li>")
        wrong = "<h2>What is wrong</h2><ul class=\"wrong\" id=\"diagnoses\">" + "".join(items) + "</ul>"
    elif result["total"] >= result["max"]:
        wrong = "<h2>What is wrong</h2><p id=\"diagnoses\">Nothing: every case has full credit.</p>"
    else:
        wrong = ("<h2>What is wrong</h2><p id=\"diagnoses\">No diagnosis was filed; the points were lost as each case's "
                 "lines below say (missing or unreadable files).</p>")
    lines = ""
    if result["lines"]:
        lines = "<h3>Files</h3><ul class=\"lines\">" + "".join(f"<li>{esc(line)}</li>" for line in result["lines"]) + "</ul>"
    return f"<section class=\"overview\" id=\"overview\">{table}{wrong}{lines}</section>"


def _legend() -> str:
    from .report_trees import MARK_STROKES

    def box(kind):
        colour, width, dash = MARK_STROKES[kind]
        dashes = f' stroke-dasharray="{dash}"' if dash else ""
        return (f'<svg width="30" height="16" aria-hidden="true"><rect x="2" y="2" width="26" height="12" rx="3" fill="none" '
                f'stroke="{colour}" stroke-width="{width}"{dashes}/></svg>')

    entries = [
        (box("wrong"), "a ray that differs (another prim, another way, or a check it fails there), on both trees"),
        (box("missing"), "a golden ray the submitted tree does not have (its edge dashed)"),
        (box("extra"), "a ray only the submitted tree has (with any below it)"),
        (box("shadow"), "a shadow ray at that hit differs (around the ✓ ✗ verdicts; ▲ where none are drawn)"),
        ('<svg width="30" height="16" aria-hidden="true"><circle cx="15" cy="8" r="6" fill="#2ca02c" opacity="0.3"/></svg>',
         "faded: not compared (below a ray that went wrong; each such fact costs its credit)"),
        ('<svg width="30" height="16" aria-hidden="true"><circle cx="15" cy="8" r="7" fill="#9467bd"/>'
         '<text x="15" y="11.5" font-size="10" text-anchor="middle" fill="#fff" font-weight="bold">3</text></svg>',
         "a number: the list under the trees says what differs there; hover a node for every number"),
        ('<svg width="30" height="16" aria-hidden="true"><circle cx="5" cy="8" r="4.5" fill="#1f77b4"/><circle cx="15" cy="8" r="4.5" '
         'fill="#2ca02c"/><circle cx="25" cy="8" r="4.5" fill="#9467bd"/></svg>', "disc: the ray's kind (primary, reflected, refracted)"),
        ('<svg width="30" height="16" aria-hidden="true"><rect x="1" y="4" width="9" height="8" fill="#6b8e7e" stroke="#444"/>'
         '<circle cx="15" cy="8" r="4" fill="#1f77b4"/><rect x="20" y="4" width="9" height="8" fill="#a0b8ad" stroke="#444"/></svg>',
         "swatches: local colour | returned colour; ×: attenuation; ✓ lit, ✗ in shadow"),
    ]
    items = "".join(f"<li>{mark}{esc(words)}</li>" for mark, words in entries)
    return f"<aside class=\"legend\" id=\"legend\"><b>Reading the ray trees</b><ul>{items}</ul></aside>"


def _image_style(shape) -> str:
    height, width = int(shape[0]), int(shape[1])
    shown = IMAGE_WIDTH if width > IMAGE_WIDTH else width * max(1, IMAGE_WIDTH // max(width, 1))
    return f"width:{shown}px;height:{round(shown * height / max(width, 1))}px"


def _metrics_text(metrics: dict) -> str:
    shown = []
    for key, value in metrics.items():
        if value is None:
            continue
        shown.append(f"{key} {value:.3g}" if isinstance(value, float) else f"{key} {value}")
    return " · ".join(shown)


def _probe_block(name: str, probe, golden_tree, student_tree, grade) -> str:
    from .report_trees import student_probe, tree_marks, tree_panel

    golden_probe = golden_tree["probes"][0]
    theirs = student_probe(golden_probe, student_tree)
    marks = tree_marks(golden_tree, student_tree, grade)
    panels = [tree_panel(golden_probe, "golden", marks.items, "golden", marks.uncompared, "golden")]
    heading = f"probe pixel ({probe[0]}, {probe[1]})"
    if theirs is not None and marks.clean:
        # Every ray matches: the golden tree (drawn once for the class) says what the submitted one holds too.
        return (f"<details class=\"probe clean\" id=\"probe-{esc(name)}-{probe[0]}-{probe[1]}\"><summary>{heading}: "
                f"every ray matches the golden tree</summary><div class=\"trees\">{panels[0]}</div></details>")
    if theirs is None:
        panels.append("<div class=\"no-tree\">no tree handed in for this pixel</div>")
    else:
        panels.append(tree_panel(theirs, "submitted", marks.items, "student", css_class="submitted"))
    trees = "<div class=\"trees\">" + "".join(panels) + "</div>"
    lines = []
    for entry in marks.items[:LISTED_ITEMS]:
        lines.append(f"<li value=\"{entry.number}\"><span class=\"where\">{esc(entry.where)}</span>: {esc('; '.join(entry.lines))}</li>")
    if len(marks.items) > LISTED_ITEMS:
        lines.append(f"<li class=\"muted\" value=\"{LISTED_ITEMS + 1}\">and {len(marks.items) - LISTED_ITEMS} more, numbered in the drawing "
                     "(hover a node for what differs)</li>")
    notes = [esc(n) for n in marks.notes]
    if marks.uncompared or marks.uncompared_checks:
        notes.append(f"{len(marks.uncompared)} golden ray{'s' if len(marks.uncompared) != 1 else ''} below a ray that went wrong "
                     f"{'are' if len(marks.uncompared) != 1 else 'is'} faded: not compared; the {marks.uncompared_checks} "
                     f"check{'s' if marks.uncompared_checks != 1 else ''} there cost their credit")
    listed = (f"<ol class=\"differences\">{''.join(lines)}</ol>" if lines else "")
    listed += "".join(f"<p class=\"muted\">{n}</p>" for n in notes)
    if theirs is None:
        listed += "<p class=\"muted\">Without the submitted tree nothing of this pixel's rays could be compared.</p>"
    count = len(marks.items)
    said = f"{count} place{'s' if count != 1 else ''} differ{'s' if count == 1 else ''}" if count else "differs"
    return (f"<div class=\"probe\" id=\"probe-{esc(name)}-{probe[0]}-{probe[1]}\"><h3>{heading}: {said}</h3>"
            f"{trees}{listed}</div>")


def _case_section(folder: Path, case: dict, drawn: dict) -> str:
    name = case["case"]
    if case.get("status") == "failed":  # its golden failed: nothing to show but why
        lines = "".join(f"<li>{esc(line)}</li>" for line in case["lines"])
        summary = (f"<summary><span class=\"name\">{esc(name)}</span> {esc(score_text(case['score']))} / "
                   f"{esc(score_text(case['points']))} <span class=\"code\">golden failed</span></summary>")
        return f"<section class=\"case lost\" id=\"case-{esc(quote(name))}\"><details open>{summary}<ul class=\"lines\">{lines}</ul></details></section>"
    parts = []
    shape = None if drawn.get("golden") is None else np.asarray(drawn["golden"]).shape
    style = f" style=\"{_image_style(shape)}\"" if shape is not None else ""
    figures = [f"<figure><img alt=\"golden image of {esc(name)}\" src=\"../golden/{quote(name)}.png\"{style}>"
               "<figcaption>golden</figcaption></figure>"]
    submitted = drawn.get("submitted")
    if submitted is not None:
        _write(folder / f"{name}.submitted.png", srgb_png(submitted))
        figures.append(f"<figure><img alt=\"submitted image of {esc(name)}\" src=\"{quote(name)}.submitted.png\" "
                       f"style=\"{_image_style(np.asarray(submitted).shape)}\"><figcaption>submitted</figcaption></figure>")
        if drawn.get("delta") is not None:
            _write(folder / f"{name}.difference.png", heatmap_png(drawn["delta"]))
            figures.append(
                f"<figure><img alt=\"difference of {esc(name)}\" src=\"{quote(name)}.difference.png\" "
                f"style=\"{_image_style(np.asarray(drawn['delta']).shape)}\">"
                f"<figcaption>difference (ΔE2000): 0 <span class=\"colourbar\"></span> {HEATMAP_MAX:g}+</figcaption></figure>"
            )
    else:
        figures.append("<figure><div class=\"no-tree\">no image graded</div><figcaption>submitted</figcaption></figure>")
    parts.append("<div class=\"images\">" + "".join(figures) + "</div>")
    image = case["image"]
    metrics = _metrics_text(image["metrics"])
    parts.append(f"<p class=\"metrics\">image: <b>{esc(_image_word(case))}</b>{'. ' + esc(metrics) if metrics else ''}</p>")
    if image["reasons"]:
        parts.append("<ul>" + "".join(f"<li>{esc(r)}</li>" for r in image["reasons"]) + "</ul>")
    if case["concepts"]:
        credits = " · ".join(f"{esc(c)} {percent_text(v)}" for c, v in case["concepts"].items())
        parts.append(f"<p class=\"metrics\">credit per concept: {credits}</p>")
    for d in case["diagnoses"]:
        parts.append(f"<p class=\"diagnosis\"><span class=\"code\">{esc(d['code'])}</span> <i>({esc(d['concept'])})</i> {esc(d['message'])}</p>")
    if case["lines"]:
        parts.append("<ul class=\"lines\">" + "".join(f"<li>{esc(line)}</li>" for line in case["lines"]) + "</ul>")
    probes = []
    for probe, entry in sorted(drawn.get("trees", {}).items()):
        golden_tree, student_tree = entry[0], entry[1]
        grade = entry[3] if len(entry) > 3 else _StatusOnly(entry[2] if len(entry) > 2 else {})
        probes.append(_probe_block(name, probe, golden_tree, student_tree, grade))
    if probes:  # the probes that differ first, then those whose trees match (each folded into a line)
        probes.sort(key=lambda block: block.startswith("<details"))
        parts.append("<div class=\"probes\">" + "".join(probes) + "</div>")
    lost = case["score"] < case["points"] or case["diagnoses"] or case["lines"]
    codes = "".join(f" <span class=\"code\">{esc(c)}</span>" for c in _codes(case))
    background, colour = share_colour(_share(case["score"], case["points"]))
    summary = (f"<summary><span class=\"name\">{esc(name)}</span> <span style=\"background:{background};color:{colour};padding:0 6px\">"
               f"{esc(score_text(case['score']))} / {esc(score_text(case['points']))}</span> "
               f"<span class=\"muted\">image: {esc(_image_word(case))}</span>{codes}</summary>")
    return (f"<section class=\"case {'lost' if lost else 'full'}\" id=\"case-{esc(quote(name))}\">"
            f"<details{' open' if lost else ''}>{summary}{''.join(parts)}</details></section>")


class _StatusOnly:
    """A tree grade known only by its rays' statuses (what a stand-in of the tree grader gives)."""

    def __init__(self, ray_status: dict):
        self.ray_status = ray_status


def similar_block(result: dict) -> str:
    """The student page's note on similar submissions (empty when there are none), between its markers."""
    from .similarity import evidence_text

    found = result.get("similar") or []
    if not found:
        return f"{SIMILAR_BEGIN}{SIMILAR_END}"
    items = "".join(f"<li><a href=\"{_student_link(f['student'], '../')}\">{esc(f['student'])}</a>: {esc(evidence_text(f))}</li>"
                    for f in found)
    return (f"{SIMILAR_BEGIN}<aside class=\"similar\" id=\"similar\"><h2>Similar submissions</h2>"
            "<p>For the instructor: this submission shares with another what independent work would not. "
            "It is flagged, never penalised: the score is unchanged.</p>"
            f"<ul>{items}</ul></aside>{SIMILAR_END}")


def write_student_page(folder: Path, result: dict, assets: dict) -> Path:
    """``<folder>/index.html`` and its images for one student's ``result`` (``assets`` from the grading)."""
    folder = Path(folder)
    head = (f"<p class=\"crumbs\"><a href=\"../index.html\">the class</a></p>"
            f"<h1>{esc(result['student'])}: {esc(score_text(result['total']))} / {esc(score_text(result['max']))}</h1>")
    sections = [_case_section(folder, case, assets.get(case["case"], {})) for case in result["cases"]]
    body = head + similar_block(result) + _overview(result) + _legend() + "".join(sections)
    path = folder / "index.html"
    _write(path, _page(f"{result['student']}: grades", body))
    return path


def write_similar_note(folder: Path, result: dict) -> bool:
    """Put ``result``'s similar submissions into the student's page (written when they were graded); False without a page."""
    path = Path(folder) / "index.html"
    try:
        text = path.read_text(encoding="utf-8")
    except OSError:
        return False
    pattern = re.compile(re.escape(SIMILAR_BEGIN) + ".*?" + re.escape(SIMILAR_END), re.S)
    if not pattern.search(text):
        return False
    updated = pattern.sub(lambda _: similar_block(result), text, count=1)
    if updated != text:
        _write(path, updated)
    return True


# ---------------------------------------------------------------- the class page


def _median(values: list[float]) -> float:
    return statistics.median(values) if values else float("nan")


def _statistics_rows(rows: list[dict], case_names: list[str], points: dict) -> str:
    """The footer: per case (and for the total) the mean, median, minimum and how many have full points."""
    columns = [[r["total"] for r in rows]] + [[c["score"] for r in rows for c in r["cases"] if c["case"] == name] for name in case_names]
    tops = [max([r["max"] for r in rows] + [0.0])] + [points[name] for name in case_names]
    out = []
    for label, fn in (("mean", statistics.fmean), ("median", _median), ("min", min)):
        cells = "".join(f"<td class=\"num\">{esc(score_text(fn(values)) if values else '-')}</td>" for values in columns)
        out.append(f"<tr><th colspan=\"2\">{label}</th>{cells}<td></td><td></td></tr>")
    cells = "".join(f"<td class=\"num\">{sum(v >= top - 1e-9 for v in values)}</td>" for values, top in zip(columns, tops))
    out.append(f"<tr><th colspan=\"2\">at full points</th>{cells}<td></td><td></td></tr>")
    return "<tfoot>" + "".join(out) + "</tfoot>"


def _code_table(results: list[dict], case_names: list[str]) -> str:
    codes: dict[str, dict] = {}
    for r in results:
        for case in r["cases"]:
            for code in _codes(case):
                entry = codes.setdefault(code, {"concepts": [], "students": set(), "cases": 0, "where": {}})
                entry["students"].add(r["student"])
                entry["cases"] += 1
                entry["where"][case["case"]] = entry["where"].get(case["case"], 0) + 1
                for d in case["diagnoses"]:
                    if d["code"] == code and d["concept"] not in entry["concepts"]:
                        entry["concepts"].append(d["concept"])
    if not codes:
        return "<h2>Diagnoses</h2><p id=\"codes\">None was filed.</p>"
    order = {name: i for i, name in enumerate(case_names)}
    rows = []
    for code, entry in sorted(codes.items(), key=lambda kv: (-len(kv[1]["students"]), kv[0])):
        students = sorted(entry["students"])
        where = ", ".join(f"{esc(c)} ({n})" for c, n in sorted(entry["where"].items(), key=lambda kv: order.get(kv[0], 0)))
        rows.append(
            f"<tr><td><span class=\"code\">{esc(code)}</span></td><td>{esc(', '.join(entry['concepts']))}</td>"
            f"<td class=\"num\" data-value=\"{len(students)}\" title=\"{esc(', '.join(students))}\">{len(students)}</td>"
            f"<td class=\"num\" data-value=\"{entry['cases']}\">{entry['cases']}</td><td>{where}</td></tr>"
        )
    return ("<h2>Diagnoses</h2><p class=\"muted\">How often each code was filed: by how many students, in how many of "
            "their cases (a student's case counts once per code), and in which cases (with the number of students).</p>"
            "<div class=\"wrap\"><table id=\"codes\" class=\"matrix sortable codes\"><thead><tr><th data-sort=\"text\">code</th>"
            "<th data-sort=\"text\">concept</th><th class=\"num\" data-sort=\"number\" data-descending>students</th>"
            "<th class=\"num\" data-sort=\"number\" data-descending>cases</th><th data-sort=\"text\">in cases</th></tr></thead><tbody>"
            + "".join(rows) + "</tbody></table></div>")


def _histogram(results: list[dict]) -> str:
    """An SVG histogram of the totals: ten bins from 0 to the maximum, each bar labelled with its count of students."""
    top = max([r["max"] for r in results] + [1.0])
    counts = [0] * 10
    for r in results:
        counts[min(int(10 * r["total"] / top), 9)] += 1
    tallest = max(counts + [1])
    width, height, bar = 440, 150, 40
    parts = [f"<svg id=\"histogram\" width=\"{width}\" height=\"{height + 34}\" role=\"img\" aria-label=\"histogram of the totals\">"]
    for i, count in enumerate(counts):
        x = 10 + i * (bar + 2)
        h = round((height - 16) * count / tallest)
        parts.append(f"<rect x=\"{x}\" y=\"{height - h}\" width=\"{bar}\" height=\"{h}\" fill=\"#4a7bb7\"><title>{count} "
                     f"student{'s' if count != 1 else ''} from {score_text(top * i / 10)} to {score_text(top * (i + 1) / 10)}</title></rect>")
        if count:
            parts.append(f"<text x=\"{x + bar / 2}\" y=\"{height - h - 3}\" font-size=\"11\" text-anchor=\"middle\">{count}</text>")
        parts.append(f"<text x=\"{x}\" y=\"{height + 14}\" font-size=\"10\" text-anchor=\"middle\">{esc(score_text(top * i / 10))}</text>")
    parts.append(f"<text x=\"{10 + 10 * (bar + 2) - 2}\" y=\"{height + 14}\" font-size=\"10\" text-anchor=\"middle\">{esc(score_text(top))}</text>")
    parts.append(f"<line x1=\"8\" y1=\"{height}\" x2=\"{12 + 10 * (bar + 2)}\" y2=\"{height}\" stroke=\"#333\"/>")
    parts.append(f"<text x=\"{width / 2}\" y=\"{height + 30}\" font-size=\"11\" text-anchor=\"middle\">total score "
                 f"(bars: number of students)</text></svg>")
    return "".join(parts)


def write_class_page(report: Path, results: list[dict]) -> Path:
    """``REPORT/index.html``: the matrix of scores (highest total first), its statistics, the diagnosis codes, the histogram."""
    report = Path(report)
    rows = sorted(results, key=lambda r: (-r["total"], r["student"]))
    case_names: list[str] = []
    points: dict[str, float] = {}
    for r in results:
        for case in r["cases"]:
            if case["case"] not in points:
                case_names.append(case["case"])
                points[case["case"]] = case["points"]
    top = max([r["max"] for r in results] + [0.0])
    headers = ["<th class=\"num\" data-sort=\"number\">#</th>", "<th data-sort=\"text\">student</th>",
               f"<th class=\"num\" data-sort=\"number\" title=\"of {esc(score_text(top))}\">total</th>"]
    headers += [f"<th class=\"case\" data-sort=\"number\" title=\"{esc(n)}: {esc(score_text(points[n]))} points\"><span>{esc(n)}</span></th>"
                for n in case_names]
    headers += ["<th data-sort=\"text\">diagnoses</th>", "<th data-sort=\"text\">similar to</th>"]
    body = []
    for rank, r in enumerate(rows, 1):
        link = _student_link(r["student"])
        cases = {c["case"]: c for c in r["cases"]}
        cells = [f"<td class=\"num\">{rank}</td>", f"<td class=\"student\"><a href=\"{link}\">{esc(r['student'])}</a></td>",
                 _score_cell(r["total"], r["max"], css="cell total")]
        for name in case_names:
            case = cases.get(name)
            if case is None:
                cells.append("<td class=\"cell\" data-value=\"-1\">-</td>")
                continue
            codes = _codes(case)
            cells.append(_score_cell(case["score"], case["points"], f"; {', '.join(codes)}" if codes else ""))
        codes = list(dict.fromkeys(code for case in r["cases"] for code in _codes(case)))
        cells.append(f"<td class=\"codes\">{''.join(CODE.format(esc(c)) for c in codes) or NONE}</td>")
        similar = r.get("similar") or []
        cells.append(_similar_cell(r["student"], similar))
        body.append("<tr class=\"student\">" + "".join(cells) + "</tr>")
    totals = [r["total"] for r in results]
    summary = (f"{len(results)} student{'s' if len(results) != 1 else ''}; total of {esc(score_text(top))} points: mean "
               f"{esc(score_text(statistics.fmean(totals)) if totals else '-')}, median {esc(score_text(_median(totals)) if totals else '-')}; "
               f"{sum(t >= top - 1e-9 for t in totals)} at full points. Click a column's header to sort by it.")
    flagged = sum(bool(r.get("similar")) for r in results)
    if flagged:
        summary += f" {flagged} student{'s are' if flagged != 1 else ' is'} flagged as similar to another (never penalised; see their pages)."
    stops = [(1.0, "full"), (0.9, "90%"), (0.75, "75%"), (0.5, "50%"), (0.25, "25%"), (0.0, "0")]
    scale = "".join(f"<span class=\"swatch\" style=\"background:{share_colour(s)[0]};color:{share_colour(s)[1]}\">{label}</span>"
                    for s, label in stops)
    html_body = (
        "<h1>Grades</h1>"
        f"<p id=\"class-summary\">{summary}</p>"
        f"<div class=\"scale\">a cell's colour: its share of the case's points {scale} (each cell prints its score)</div>"
        "<div class=\"wrap\"><table id=\"class\" class=\"matrix sortable\"><thead><tr>" + "".join(headers) + "</tr></thead><tbody>"
        + "".join(body) + "</tbody>" + _statistics_rows(rows, case_names, points) + "</table></div>"
        + _code_table(results, case_names)
        + "<h2>Totals</h2>" + _histogram(results)
    )
    path = report / "index.html"
    _write(path, _page("Grades", html_body, SORT_SCRIPT))
    return path


def _similar_cell(student: str, similar: list[dict]) -> str:
    """The class page's cell of a student's similar submissions: the first other student (linked to their page) and how many
    more, all named (with the evidence) in the tooltip and on the student's page."""
    if not similar:
        return f"<td class=\"similar\" data-value=\"0000\">{NONE}</td>"
    first = similar[0]
    named = "\n".join(f"{f['student']}: {_evidence(f)}" for f in similar)
    more = f" <a href=\"{_student_link(student)}#similar\">+{len(similar) - 1}</a>" if len(similar) > 1 else ""
    return (f"<td class=\"similar flag\" data-value=\"{len(similar):04d} {esc(first['student'])}\" title=\"{esc(named)}\">"
            f"<a href=\"{_student_link(first['student'])}\">{esc(first['student'])}</a>{more}</td>")


def _evidence(finding: dict) -> str:
    from .similarity import evidence_text

    return evidence_text(finding)
