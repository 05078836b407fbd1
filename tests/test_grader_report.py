"""The HTML report in a real browser, its tree marks and score format, and the similar submissions.

A tiny class is graded with the real tree grader (a 24 x 18 scene, two cases):
a correct student, one whose trees stop a generation short (missing rays), one
with a darkened band in both images, a byte copy of that one, a copy with one
image re-saved (other bytes, the same pixels), an honest float32 student and one
whose name is HTML (and whose trees are byte copies of the second student's). Headless Chromium opens the pages at 1400 x 900: a probe
script appended to a copy of the page reports the layout, the images and the
order of the rows after a click on a header.
"""

from __future__ import annotations

import csv
import json
import re
import shutil
import subprocess

import numpy as np
import pytest

from whitted.core.image_io import read_image, write_image
from whitted.grader.class_grading import grade_batch
from whitted.grader.grade import grade_submission
from whitted.grader.golden import load_golden
from whitted.grader.outputs import report_folder_name
from whitted.grader.report_format import percent_text, score_text, share_colour

from conftest import require_tool

PROBES = [(12, 9), (4, 15)]  # the mirror ball (a reflected child), the floor (a tree of one node)
CASES = ("c1", "c2")
POINTS = {"c1": 7.773, "c2": 10}  # 7.773: scores whose third decimal rounds up (6.9957 of 7.773 is 6.99, not 7)
HOSTILE = '<img src=x onerror="document.title=1">mallory'  # a folder name: anything but "/"


@pytest.fixture(scope="module")
def rendered():
    import whitted

    from conftest import make_ir

    scene = make_ir(
        spheres=[((0, 0, 0), 1.0, 1)],
        planes=[((0, -1, 0), (4, 0, 0), (0, 0, 4), (0, 1, 0), 0)],
        lights=[("point", (2, 4, 3), (1, 1, 1))],
        materials=({"kd": 0.8}, {"kd": 0.5, "kr": 0.3, "ks": 0.5}),
        width=24, height=18, max_depth=2,
    )
    return {
        "linear": whitted.render(scene).array,
        "float32": whitted.render(scene, precision="float32").array,
        "trees": {p: whitted.trace(scene, pixel=p).to_json() for p in PROBES},
        "shallow": {p: whitted.trace(scene, pixel=p, depth=1).to_json() for p in PROBES},
    }


def _golden(folder, rendered):
    folder.mkdir()
    cases = []
    for name in CASES:
        write_image(folder / f"{name}.exr", rendered["linear"])
        write_image(folder / f"{name}.png", rendered["linear"])
        trees = {}
        for (x, y), text in rendered["trees"].items():
            (folder / f"{name}.px{x}_{y}.tree.json").write_text(text)
            trees[f"{x},{y}"] = f"{name}.px{x}_{y}.tree.json"
        cases.append({"name": name, "points": POINTS[name], "features": ["spheres", "planes", "shadows", "reflection"],
                      "probes": [list(p) for p in PROBES], "outputs": {"exr": f"{name}.exr", "png": f"{name}.png", "trees": trees},
                      "status": "ok"})
    (folder / "manifest.json").write_text(json.dumps({"format": "whitted-golden", "version": 1, "rubric": {}, "cases": cases}))
    return folder


def _student(root, name, rendered, pixels=None, trees="trees"):
    folder = root / name
    folder.mkdir(parents=True)
    for case in CASES:
        write_image(folder / f"{case}.png", rendered["linear"] if pixels is None else pixels)
        for (x, y), text in rendered[trees].items():
            (folder / f"{case}.px{x}_{y}.tree.json").write_text(text)
    return folder


def _resave_png(path):
    """The same pixels written again by another PNG writer (other bytes)."""
    from matplotlib.image import imsave

    pixels, _ = read_image(path)
    before = path.read_bytes()
    imsave(path, np.asarray(pixels)[..., :3], format="png", metadata={"Software": "another writer"})
    assert path.read_bytes() != before and np.array_equal(read_image(path)[0][..., :3], pixels[..., :3])


@pytest.fixture(scope="module")
def graded(tmp_path_factory, rendered):
    root = tmp_path_factory.mktemp("report")
    golden = _golden(root / "golden", rendered)
    submissions = root / "submissions"
    dark = rendered["linear"].copy()
    dark[3:8] *= 0.4  # a band of wrong pixels: a distinct image
    _student(submissions, "correct", rendered)
    _student(submissions, "shallow", rendered, trees="shallow")
    _student(submissions, "dark", rendered, pixels=dark)
    shutil.copytree(submissions / "dark", submissions / "copy")
    shutil.copytree(submissions / "dark", submissions / "resaved")
    _resave_png(submissions / "resaved" / "c1.png")
    _student(submissions, "honest", rendered, pixels=rendered["float32"])
    _student(submissions, HOSTILE, rendered, trees="shallow")
    report = root / "out"
    batch = grade_batch(golden, submissions, report, workers=0, progress=False)
    assert batch.errors == []
    return {"golden": golden, "submissions": submissions, "report": report, "batch": batch,
            "results": {r["student"]: r for r in batch.results}}


# --------------------------------------------------------------------------- in a real browser

PROBE = """
<script>
window.addEventListener("load", function () {
  var out = {scrollWidth: document.documentElement.scrollWidth, innerWidth: innerWidth, innerHeight: innerHeight};
  out.images = Array.prototype.map.call(document.images, function (i) { return [i.getAttribute("src"), i.naturalWidth]; });
  var bottom = function (id) { var e = document.getElementById(id); return e ? e.getBoundingClientRect().bottom : null; };
  out.bottoms = {};
  ["overview", "diagnoses", "class", "codes"].forEach(function (id) { out.bottoms[id] = bottom(id); });
  var table = document.getElementById("class");
  if (table) {
    var names = function () { return Array.prototype.map.call(table.tBodies[0].rows, function (r) { return r.cells[1].textContent; }); };
    var values = function (i) { return Array.prototype.map.call(table.tBodies[0].rows, function (r) { return parseFloat(r.cells[i].getAttribute("data-value")); }); };
    var header = function (text) { return Array.prototype.filter.call(table.tHead.rows[0].cells, function (c) { return c.textContent.trim() === text; })[0]; };
    out.initial = names();
    header("total").click(); out.total_ascending = values(2); out.total_ascending_names = names();
    header("total").click(); out.total_descending = values(2);
    header("student").click(); out.by_name = names();
    var c2 = header("c2"); c2.click(); out.c2_ascending = values(c2.cellIndex);
    out.sorted_by = c2.getAttribute("aria-sort");
  }
  var pre = document.createElement("pre"); pre.id = "probe-result"; pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
});
</script>
"""


def browse(page, profile) -> tuple[dict, str]:
    """Open a copy of ``page`` (beside it, so links and images resolve) with :data:`PROBE` appended: its report and the DOM."""
    binary = require_tool("chromium", "chromium")
    probe = page.with_name("probe-" + page.name)
    probe.write_text(page.read_text().replace("</body>", PROBE + "</body>"))
    profile.mkdir(exist_ok=True)
    done = subprocess.run(
        [binary, "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", f"--user-data-dir={profile}", "--window-size=1400,900",
         "--virtual-time-budget=10000", "--dump-dom", probe.as_uri()],
        capture_output=True, text=True, timeout=120, check=True,
    )
    probe.unlink()
    found = re.search(r'<pre id="probe-result">(.*?)</pre>', done.stdout, re.S)
    assert found, done.stdout[-2000:]
    import html

    return json.loads(html.unescape(found.group(1))), done.stdout


def test_the_class_page_fits_loads_and_sorts_in_a_browser(graded, tmp_path):
    seen, dom = browse(graded["report"] / "index.html", tmp_path / "profile")
    assert seen["scrollWidth"] <= seen["innerWidth"] == 1400
    assert all(width > 0 for _, width in seen["images"])
    results = graded["results"]
    expected = [r["student"] for r in sorted(results.values(), key=lambda r: (-r["total"], r["student"]))]
    assert seen["initial"] == expected  # highest total first
    totals = sorted(r["total"] for r in results.values())
    assert seen["total_ascending"] == totals and seen["total_descending"] == totals[::-1]
    assert seen["by_name"] == sorted(results, key=str.lower)
    c2 = sorted(next(c["score"] for c in r["cases"] if c["case"] == "c2") for r in results.values())
    assert seen["c2_ascending"] == c2 and seen["sorted_by"] == "ascending"
    # Untrusted names are text, never markup.
    assert "&lt;img src=x onerror=" in dom and "<img src=\"x\"" not in dom and "<img src=x" not in dom


def test_a_student_page_says_what_is_wrong_on_its_first_screen_in_a_browser(graded, tmp_path):
    page = graded["report"] / "shallow" / "index.html"
    seen, dom = browse(page, tmp_path / "profile")
    assert seen["scrollWidth"] <= seen["innerWidth"] == 1400
    assert len(seen["images"]) == 6 and all(width > 0 for _, width in seen["images"]), seen["images"]
    assert seen["bottoms"]["overview"] <= seen["innerHeight"] and seen["bottoms"]["diagnoses"] <= seen["innerHeight"]
    result = graded["results"]["shallow"]
    codes = {d["code"] for c in result["cases"] for d in c["diagnoses"]}
    assert codes and all(code in dom for code in codes)
    for case in result["cases"]:
        assert f"{score_text(case['score'])} / {score_text(case['points'])}" in dom
    # The missing reflected ray is marked on the golden tree, numbered and explained under it.
    assert re.search(r'class="node reflected marked mark-missing"[^>]*data-mark="1"', dom)
    assert "primary → reflected" in dom and "missing: the golden tree has this ray" in dom
    assert 'id="legend"' in dom


def test_a_students_page_with_a_hostile_name_is_escaped(graded):
    page = graded["report"] / report_folder_name(HOSTILE) / "index.html"
    text = page.read_text()
    assert "&lt;img src=x onerror=&quot;document.title=1&quot;&gt;mallory" in text and HOSTILE not in text


# --------------------------------------------------------------------------- the tree panels


def test_a_tree_panel_is_sized_to_its_tree(rendered):
    from whitted.core import trace_format
    from whitted.grader.report_trees import panel_size

    floor = trace_format.loads(rendered["trees"][(4, 15)])["probes"][0]
    ball = trace_format.loads(rendered["trees"][(12, 9)])["probes"][0]
    assert len(floor["samples"][0]["children"]) == 0 and ball["samples"][0]["children"]
    one_width, one_height = panel_size(floor)
    two_width, two_height = panel_size(ball)
    assert one_width <= 200 and one_height <= 130  # a one-node tree: a small box, not a 540 x 470 panel
    assert two_height > one_height + 50


def test_the_marks_are_the_grades_mismatched_paths(graded, rendered):
    from whitted.core import trace_format
    from whitted.grader.report_trees import differing_paths, tree_marks, tree_panel
    from whitted.grader.trees import grade_trees, mismatched_paths

    golden = trace_format.loads(rendered["trees"][(12, 9)])
    shallow = trace_format.loads(rendered["shallow"][(12, 9)])
    grade = grade_trees(golden, shallow, features=("spheres", "planes", "shadows", "reflection"))
    assert differing_paths(grade) == mismatched_paths(grade) == {"p0/s0/reflected": "missing"}
    marks = tree_marks(golden, shallow, grade)
    (item,) = marks.items
    assert item.kinds == ["missing"] and item.golden_ray is golden["probes"][0]["samples"][0]["children"][0] and item.student_ray is None
    svg = tree_panel(golden["probes"][0], "golden", marks.items, "golden")
    assert svg.count("mark-missing") == 2 and 'stroke-dasharray="4 3"' in svg  # the outline and its dashed edge
    assert "mark-missing" not in tree_panel(shallow["probes"][0], "submitted", marks.items, "student")
    # The same trees the other way round: the reflected ray is extra in the submitted tree.
    deep = grade_trees(shallow, golden)
    marks = tree_marks(shallow, golden, deep)
    assert [i.kinds for i in marks.items] == [["extra"]]
    assert "mark-extra" in tree_panel(golden["probes"][0], "submitted", marks.items, "student")


def test_scores_are_shown_one_way_cut_not_rounded():
    assert [score_text(v) for v in (87.7976, 89.996, 90.0, 8.5, 0.0, 4.2857)] == ["87.79", "89.99", "90", "8.5", "0", "4.28"]
    assert percent_text(0.996) == "99%" and percent_text(1.0) == "100%"
    full, _ = share_colour(1.0)
    lightness = [sum(int(share_colour(s)[0][i:i + 2], 16) for i in (1, 3, 5)) for s in (0.999, 0.9, 0.7, 0.5, 0.3, 0.1, 0.0)]
    assert full == "#ffffff" and lightness == sorted(lightness, reverse=True)  # darker as the share falls: no hue needed


def test_the_pages_show_scores_with_the_one_format(graded):
    shallow = graded["results"]["shallow"]
    assert round(shallow["total"], 2) != shallow["total"]  # a score that four decimals would show otherwise
    page = (graded["report"] / "shallow" / "index.html").read_text()
    index = (graded["report"] / "index.html").read_text()
    assert score_text(shallow["total"]) == "15.99" and f"{score_text(shallow['total'])} / 17.77" in page and f">{score_text(shallow['total'])}<" in index
    shown = re.sub(r"<[^>]*>", " ", page + index)  # the text, without the attributes (a cell's sort key is the exact score)
    assert f"{shallow['total']:.4f}" not in shown and f"{shallow['total']:.2f}" not in shown  # cut, not rounded
    with open(graded["report"] / "grades.csv", newline="") as stream:
        row = next(r for r in csv.DictReader(stream) if r["student"] == "shallow")
    assert float(row["total"]) == pytest.approx(shallow["total"], abs=1e-4)  # the CSV keeps four decimals


# --------------------------------------------------------------------------- similar submissions


def test_copies_are_flagged_and_independent_work_is_not(graded):
    results = graded["results"]
    flagged = {name: {f["student"]: f for f in r["similar"]} for name, r in results.items()}
    assert set(flagged["dark"]) == {"copy", "resaved"} and set(flagged["copy"]) == {"dark", "resaved"}
    byte_copy = flagged["dark"]["copy"]
    assert byte_copy["identical_files"] == ["c1.png", "c2.png"] and byte_copy["identical_images"]
    resaved = flagged["dark"]["resaved"]
    assert resaved["identical_files"] == ["c2.png"]  # c1.png has other bytes ...
    assert resaved["identical_images"] and [c["case"] for c in resaved["cases"]] == ["c1", "c2"]  # ... and the same pixels
    off = [c["off_golden"] for c in resaved["cases"]]
    assert off[0] == off[1] and 10 <= off[0] <= 24 * 5  # the darkened band, the same in both cases
    # Trees with the same bytes (not the golden's own) are identical files; the golden's pixels are no evidence.
    (tree_copy,) = flagged["shallow"].values()
    assert tree_copy["student"] == HOSTILE and not tree_copy["identical_images"]
    assert tree_copy["identical_files"] == sorted(f"{c}.px{x}_{y}.tree.json" for c in CASES for x, y in PROBES)
    # Right images are the golden's: two right students are not copies of each other.
    assert flagged["correct"] == {} and flagged["honest"] == {}


def test_a_flag_changes_no_score_and_shows_on_both_pages_the_csv_and_the_class_page(graded):
    results, report = graded["results"], graded["report"]
    golden = load_golden(graded["golden"])
    from whitted.grader.class_grading import rubric_for

    rubric = rubric_for(golden, None)
    for name in ("dark", "copy", "resaved"):
        alone = grade_submission(graded["submissions"] / name, golden, rubric)
        assert results[name]["total"] == alone["total"] and results[name]["cases"] == alone["cases"]
        feedback = json.loads((report / name / "feedback.json").read_text())
        assert [f["student"] for f in feedback["similar"]] == sorted({"dark", "copy", "resaved"} - {name})
        assert "similar" not in json.loads((report / name / "results.json").read_text())  # not in what students see on Gradescope
    page = (report / "resaved" / "index.html").read_text()
    note = page[page.index('id="similar"'):page.index("<!-- similar:end -->")]
    assert ">copy<" in note and ">dark<" in note and "never penalised" in note and "the same pixels" in note
    assert '<!-- similar:begin --><!-- similar:end -->' in (report / "correct" / "index.html").read_text()
    with open(report / "grades.csv", newline="") as stream:
        rows = {r["student"]: r for r in csv.DictReader(stream)}
    assert rows["dark"]["similar"] == "copy; resaved" and rows["correct"]["similar"] == ""
    index = (report / "index.html").read_text()
    row = next(line for line in index.split("<tr class=\"student\">") if "\">dark</a></td>" in line)
    assert "copy" in row and "+1" in row


def test_a_rerun_reuses_the_signatures_and_finds_the_same_pairs(graded, tmp_path):
    report = tmp_path / "again"
    shutil.copytree(graded["report"], report)
    again = grade_batch(graded["golden"], graded["submissions"], report, workers=0, progress=False)
    assert again.graded == [] and len(again.reused) == 7
    assert {r["student"]: r["similar"] for r in again.results} == {n: r["similar"] for n, r in graded["results"].items()}
    # The copy hands in images of its own: it is no longer a copy of anyone (its trees are the golden's own files).
    own = graded["submissions"] / "copy"
    try:
        for case in CASES:
            write_image(own / f"{case}.png", np.zeros((18, 24, 3)))
        changed = grade_batch(graded["golden"], graded["submissions"], report, workers=0, progress=False)
        by = {r["student"]: r for r in changed.results}
        assert changed.graded == ["copy"] and by["copy"]["similar"] == []
        assert [f["student"] for f in by["dark"]["similar"]] == ["resaved"]
        assert json.loads((report / "dark" / "feedback.json").read_text())["similar"] == by["dark"]["similar"]
        assert ">copy<" not in (report / "dark" / "index.html").read_text().split("<!-- similar:end -->")[0]
    finally:
        for case in CASES:
            shutil.copy(graded["submissions"] / "dark" / f"{case}.png", own / f"{case}.png")


def test_the_overview_lists_a_code_once_per_concept_it_costs():
    from whitted.grader.html_report import _overview

    def case(name, *diagnoses):
        return {"case": name, "points": 10, "score": 7.5, "image": {"level": "full", "credit": 1, "metrics": {}, "reasons": []},
                "concepts": {"reflection": 0.5}, "lines": [],
                "diagnoses": [{"case": name, "concept": c, "code": "self-intersection", "message": m, "evidence": {}} for c, m in diagnoses]}

    result = {"student": "s", "total": 15, "max": 20, "lines": [],
              "cases": [case("a", ("reflection", "reflected <rays>"), ("refraction", "refracted rays")), case("b", ("reflection", "again"))]}
    text = _overview(result)
    assert text.count("<li>") == 2 and "reflected &lt;rays&gt;" in text and "refracted rays" in text and "again" not in text
    assert "in 2 cases" in text and "in 1 case:" in text
