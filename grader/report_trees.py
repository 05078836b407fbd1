"""The ray-tree panels of a student's page: each tree drawn at its own size, with what differs marked on it.

A probe's golden and submitted trees are drawn by the simulation's tree
drawing (:func:`whitted.simulation.tree.draw_tree`), each in a panel sized to
the tree (a one-node tree takes a small box, not a fixed 540 x 470 panel).
The rays the tree diff did not match are then marked on the drawings, from
the tree grade (``ray_status``, ``shadow_status``, ``extra_rays`` and
``failed_checks`` of :class:`whitted.grader.trees.TreeGrade`, and its diff
when there is one):

* ``wrong``: a golden ray the student has but that hits another prim, goes
  another way, or fails a check at that ray: a solid red outline on the
  golden node and on the student's node of the same path;
* ``missing``: a golden ray the student's tree does not have: a dashed red
  outline on the golden node, its edge dashed;
* ``extra``: a student ray the golden tree does not have: a dotted purple
  outline on the student's node;
* ``shadow``: a shadow ray at that hit that is missing, extra, or has another
  verdict: an orange outline around the node's shadow verdicts (or a small
  orange triangle under the node when the drawing shows no verdicts);
* ``not compared``: golden rays below a ray that went wrong: faded.

Each marked node carries a number (in its disc) that the list under the
panels explains, and a tooltip with the same words. Only the first sample of
a probe is drawn (as everywhere in the drawings); marks on other samples are
listed only.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from whitted.simulation.drawing import Svg, svg_number, title
from whitted.simulation.text import printable, text_width
from whitted.simulation.tree import FOOTER_SPACE, HEADING_SPACE, SIDE_MARGIN, draw_tree, ray_indices
from whitted.simulation.tree_layout import layout_tree

from .tree_diff import SHADOW_MARK, ray_at

MIN_WIDTH, MAX_WIDTH = 200.0, 640.0
"""A panel's width: at least the heading's, at most half the page (two panels side by side in 1,400 pixels)."""
ROW_GAP = 22.0
"""The gap between a panel's rows of nodes (where the edges run)."""
FOOTER_KEPT = 6.0
"""Of the drawing's footer (its own legend line, dropped: the page has one legend), this much is kept as margin."""

MARK_STROKES = {
    "wrong": ("#d62728", "2.5", None),
    "missing": ("#d62728", "2", "4 3"),
    "extra": ("#6a3d9a", "2.5", "1.5 2.5"),
    "shadow": ("#e66100", "1.8", "3 2"),
}
"""Mark kind -> (colour, width, dash pattern) of its outline; the dash patterns tell the kinds apart without colour."""

FINE = ("ok", "edge", "negligible")
"""Statuses of a ray that is right (``docs/grading.md``, "The tolerance model")."""


@dataclass
class Item:
    """One marked node: its number, the path of its ray, what is wrong there and where it is drawn."""

    number: int
    path: str
    where: str
    kinds: list = field(default_factory=list)  # wrong, missing, extra, shadow
    lines: list = field(default_factory=list)
    golden_ray: dict | None = None
    student_ray: dict | None = None
    below: list = field(default_factory=list)  # the student's extra rays under an extra ray: outlined, not numbered


@dataclass
class TreeMarks:
    """What differs in one probe's trees: the numbered items, the golden rays not compared, and notes about the probe."""

    items: list = field(default_factory=list)
    uncompared: list = field(default_factory=list)  # golden ray dicts below a ray that went wrong
    uncompared_checks: int = 0  # failed checks of facts that could not be compared (each cost its credit)
    notes: list = field(default_factory=list)

    @property
    def clean(self) -> bool:
        return not self.items and not self.uncompared and not self.notes and not self.uncompared_checks


def differing_paths(grade) -> dict[str, str]:
    """Path -> status of every golden ray and shadow ray that did not match, and of every extra student ray.

    The same as :func:`whitted.grader.trees.mismatched_paths`, read from the grade's fields only (a
    stand-in grade with ``ray_status`` alone gives its rays' statuses)."""
    found = {p: s for p, s in (getattr(grade, "ray_status", None) or {}).items() if s not in FINE}
    found.update({p: s for p, s in (getattr(grade, "shadow_status", None) or {}).items() if s not in ("ok", "edge")})
    found.update({p: "extra" for p in getattr(grade, "extra_rays", None) or []})
    return found


def _route(path: str) -> str:
    """``p0/s1/reflected/refracted`` -> ``sample 2: primary → reflected → refracted`` (sample 1 unsaid)."""
    parts = path.partition(SHADOW_MARK)[0].split("/")
    sample = parts[1].removeprefix("s") if len(parts) > 1 else "0"
    route = " → ".join(["primary", *parts[2:]])
    return route if sample == "0" else f"sample {int(sample) + 1}: {route}"


def _prim(ray: dict | None) -> str:
    if ray is None:
        return ""
    return f"hits {printable(ray['hit']['prim'])}" if ray.get("hit") else "escapes"


def _verdict(shadow: dict | None) -> str:
    if shadow is None:
        return "none"
    blocked = shadow.get("blocked_by")
    return "lit" if blocked is None else f"blocked by {printable(blocked['prim'])}"


def _describe_ray(status: str, match) -> str:
    golden = None if match is None else match.golden
    student = None if match is None else match.student
    if status == "missing":
        return "missing: the golden tree has this ray, the submitted tree does not"
    if status == "extra":
        return "extra: the submitted tree has this ray, the golden tree does not"
    if status == "wrong-hit":
        prim = (match.problems.get("prim") or {}) if match is not None else {}
        theirs = prim.get("student") or (student["hit"]["prim"] if student and student.get("hit") else None)
        ours = prim.get("golden") or (golden["hit"]["prim"] if golden and golden.get("hit") else None)
        return f"hits {printable(theirs or 'nothing')} where the golden ray hits {printable(ours or 'nothing')}"
    if status == "off-course":
        problems = ", ".join(sorted(match.problems)) if match is not None and match.problems else "direction"
        return f"goes another way ({problems}): what lies below it is not compared"
    if status == "mismatch":
        problems = ", ".join(sorted(match.problems)) if match is not None and match.problems else ""
        return f"differs: {problems}" if problems else "differs"
    return status


def _describe_shadow(status: str, shadow_match, light: str) -> str:
    light = printable(light)
    if status == "missing":
        return f"shadow ray to {light}: missing"
    if status == "extra":
        return f"shadow ray to {light}: extra (the golden tree has none here)"
    if shadow_match is not None and shadow_match.golden is not None and shadow_match.student is not None:
        problems = ", ".join(sorted(shadow_match.problems))
        return (f"shadow ray to {light}: golden {_verdict(shadow_match.golden)}, submitted {_verdict(shadow_match.student)}"
                + (f" ({problems})" if problems else ""))
    return f"shadow ray to {light}: {status}"


def student_probe(golden_probe: dict, student_doc: dict | None) -> dict | None:
    """The student's probe of the golden probe's pixel (else their first): the one drawn beside the golden."""
    if not student_doc or not student_doc.get("probes"):
        return None
    probes = student_doc["probes"]
    if "pixel" in golden_probe:
        for probe in probes:
            if list(probe.get("pixel", [])) == list(golden_probe["pixel"]):
                return probe
    return probes[0]


def tree_marks(golden_doc: dict, student_doc: dict | None, grade) -> TreeMarks:
    """The numbered items, faded rays and notes of one probe's trees (``grade`` a tree grade, or None)."""
    marks = TreeMarks()
    if grade is None:
        return marks
    diff = getattr(grade, "diff", None)
    rays = {m.path: m for m in diff.rays} if diff is not None else {}
    shadows = {s.path: s for s in diff.shadows} if diff is not None else {}
    reasons: dict[str, list[str]] = {}
    for check in getattr(grade, "failed_checks", None) or []:
        if check.reason.startswith("not compared"):
            marks.uncompared_checks += 1
        elif check.path.count("/") == 0:
            marks.notes.append(f"{check.concept}: {check.reason}")
        else:
            reasons.setdefault(check.path, []).append(f"{check.concept}: {check.reason}")
    statuses = differing_paths(grade)
    items: dict[str, Item] = {}

    def item(ray_path: str) -> Item:
        if ray_path not in items:
            match = rays.get(ray_path)
            golden = match.golden if match is not None else ray_at(golden_doc, ray_path)
            student = match.student if match is not None else (ray_at(student_doc, ray_path) if student_doc else None)
            items[ray_path] = Item(0, ray_path, "", golden_ray=golden, student_ray=student)
        return items[ray_path]

    for path, status in statuses.items():
        ray_path, _, light = path.partition(SHADOW_MARK)
        if light:
            entry = item(ray_path)
            entry.kinds.append("shadow")
            entry.lines.append(_describe_shadow(status, shadows.get(path), light))
            continue
        if status == "unmatched":
            golden = rays[path].golden if path in rays else ray_at(golden_doc, path)
            if golden is not None:
                marks.uncompared.append(golden)
            continue
        if status == "mismatch" and path not in reasons:
            continue  # a difference no check counts (a tolerance met elsewhere): not the student's loss
        kind = {"missing": "missing", "extra": "extra"}.get(status, "wrong")
        entry = item(path)
        entry.kinds.insert(0, kind)
        entry.lines.insert(0, _describe_ray(status, rays.get(path)))
    for path, found in reasons.items():
        ray_path, _, light = path.partition(SHADOW_MARK)
        entry = item(ray_path)
        if not light and not {"wrong", "missing", "extra"} & set(entry.kinds):
            entry.kinds.insert(0, "wrong")
        status = statuses.get(path, "")
        for concept, _, reason in (r.partition(": ") for r in found):
            said = not reason or reason == status or reason.startswith(f"{status}:") or reason.startswith("extra:") and status == "extra"
            entry.lines.append(f"costs {concept}" if said else f"costs {concept}: {reason}")
    # An extra subtree is one item: the rays below its top are outlined with it, and counted in its line.
    def extra(path: str) -> bool:
        return path in items and items[path].kinds[:1] == ["extra"]

    for path in sorted(items, key=_order, reverse=True):
        ancestors = [a for a in _ancestors(path) if extra(a)]
        if extra(path) and ancestors:
            top = ancestors[-1]  # the highest: ancestors are listed nearest first
            items[top].below.append(items.pop(path).student_ray)
    for entry in items.values():
        if entry.below:
            entry.lines[0] += f", with {len(entry.below)} more below it"
    ordered = sorted(items.values(), key=lambda i: _order(i.path))
    for number, entry in enumerate(ordered, 1):
        entry.number = number
        ray = entry.golden_ray if entry.golden_ray is not None else entry.student_ray
        entry.where = _route(entry.path) + (f" ({_prim(ray)})" if ray is not None else "")
        entry.kinds = list(dict.fromkeys(entry.kinds))
        entry.lines = list(dict.fromkeys(entry.lines))
    marks.items = ordered
    return marks


def _ancestors(path: str) -> list[str]:
    """The ray paths above ``path``, nearest first, down to the sample's root (``p0/s0``)."""
    parts = path.split("/")
    return ["/".join(parts[:n]) for n in range(len(parts) - 1, 1, -1)]


def _order(path: str) -> tuple:
    parts = path.split("/")
    return tuple((0, int(p[1:])) if p[:1] in "ps" and p[1:].isdigit() else (1, p) for p in parts)


# ---------------------------------------------------------------- drawing


def _sample_ids(probe: dict) -> set[int]:
    """The ``id`` of every ray of the probe's first sample (the one the tree drawing shows)."""
    found, stack = set(), [probe["samples"][0]]
    while stack:
        ray = stack.pop()
        found.add(id(ray))
        stack.extend(ray["children"])
    return found


def panel_size(probe: dict) -> tuple[float, float]:
    """``(width, height)`` of a panel that holds the tree of ``probe``'s first sample at the richest detail that fits
    :data:`MAX_WIDTH`, rows :data:`ROW_GAP` apart."""
    root = probe["samples"][0]
    inner = MAX_WIDTH - 2 * SIDE_MARGIN
    layout = layout_tree(root, (0.0, 0.0, inner, 1e6))
    left = min(n.x - n.width / 2 for n in layout.nodes)
    right = max(n.x + n.width / 2 for n in layout.nodes)
    rows = max(n.depth for n in layout.nodes) + 1
    geometry = layout.geometry
    gap = max(ROW_GAP, geometry.detail.gap_y)
    width = min(max(right - left + 2 * SIDE_MARGIN + 2, MIN_WIDTH), MAX_WIDTH)
    height = HEADING_SPACE + rows * (geometry.top + geometry.bottom) + (rows - 1) * gap + FOOTER_SPACE + 1
    return float(round(width)), float(round(height + 0.5))


_UNMARKED: dict[int, tuple[dict, str, str, str]] = {}
"""The golden trees' panels without marks, by probe: a class's clean probes all show the same drawing (drawn once)."""


def tree_panel(probe: dict, heading: str, items: list[Item], side: str, faded: list | None = None, css_class: str = "") -> str:
    """The inline SVG of one tree panel: ``probe``'s first sample drawn at its own size, ``items`` marked on the
    ``side`` (``golden`` or ``student``) rays, ``faded`` golden rays drawn faint."""
    marked = any((e.golden_ray if side == "golden" else e.student_ray) is not None for e in items) or bool(faded)
    if side == "golden" and not marked:
        cached = _UNMARKED.get(id(probe))
        if cached is not None and cached[0] is probe and cached[1:3] == (heading, css_class):
            return cached[3]
        text = _panel(probe, heading, [], side, None, css_class)
        if len(_UNMARKED) > 256:
            _UNMARKED.clear()
        _UNMARKED[id(probe)] = (probe, heading, css_class, text)  # the probe is held: its id is not reused while cached
        return text
    return _panel(probe, heading, items, side, faded, css_class)


def _panel(probe: dict, heading: str, items: list[Item], side: str, faded: list | None, css_class: str) -> str:
    width, height = panel_size(probe)
    svg = Svg(width, height)
    panel = draw_tree(svg, probe, area=(0.0, 0.0, width, height), heading=heading, **{"class": f"tree {css_class}".strip()})
    # The drawing's own one-line legend is cut to the panel's width: the page has a legend instead.
    for legend in [e for e in panel if e.get("class") == "tree-legend"]:
        panel.remove(legend)
    kept = height - FOOTER_SPACE + FOOTER_KEPT
    for element in (svg.root, panel.find("rect")):
        element.set("height", svg_number(kept) if element is not svg.root else str(kept))
    svg.root.set("viewBox", f"0 0 {width:g} {kept:g}")
    index = ray_indices(probe)
    drawn = _sample_ids(probe)
    nodes = {int(g.get("data-ray")): g for g in panel.iter("g") if g.get("data-ray") is not None}
    edges = panel.find("g[@class='tree-edges']")
    for ray in faded or []:
        if id(ray) in drawn and index.get(id(ray)) in nodes:
            node = nodes[index[id(ray)]]
            node.set("opacity", "0.3")
            node.set("class", node.get("class") + " uncompared")
            _edge_style(edges, node, stroke=None, opacity="0.3")
    for entry in items:
        ray = entry.golden_ray if side == "golden" else entry.student_ray
        kinds = [k for k in entry.kinds if (k != "extra" if side == "golden" else k != "missing")]
        if ray is None or id(ray) not in drawn or index.get(id(ray)) not in nodes or not kinds:
            continue
        _mark(svg, nodes[index[id(ray)]], edges, entry, kinds)
        for below in entry.below if side == "student" else []:
            if below is not None and id(below) in drawn and index.get(id(below)) in nodes:
                _mark(svg, nodes[index[id(below)]], edges, entry, ["extra"], numbered=False)
    return svg.tostring().split("\n", 1)[1]


def _node_box(node) -> tuple[float, float, float, float, float, float, float]:
    """``(x0, y0, x1, y1, cx, cy, r)``: the box of a node's disc and swatches, and its disc."""
    circle = node.find("circle")
    cx, cy, r = (float(circle.get(k)) for k in ("cx", "cy", "r"))
    x0, y0, x1, y1 = cx - r, cy - r, cx + r, cy + r
    for rect in node.findall("rect"):
        x, y, w, h = (float(rect.get(k)) for k in ("x", "y", "width", "height"))
        x0, y0, x1, y1 = min(x0, x), min(y0, y), max(x1, x + w), max(y1, y + h)
    return x0, y0, x1, y1, cx, cy, r


def _edge_style(edges, node, stroke, opacity=None, width=None, dash=None) -> None:
    """Restyle the edge that ends at ``node`` (the line whose end is right above the node's disc)."""
    if edges is None:
        return
    circle = node.find("circle")
    cx, cy = float(circle.get("cx")), float(circle.get("cy"))
    above = [line for line in edges if abs(float(line.get("x2")) - cx) < 0.01 and float(line.get("y2")) < cy]
    if not above:
        return
    line = max(above, key=lambda e: float(e.get("y2")))
    if stroke:
        line.set("stroke", stroke)
    if width:
        line.set("stroke-width", width)
    if dash:
        line.set("stroke-dasharray", dash)
    if opacity:
        line.set("opacity", opacity)


def _mark(svg: Svg, node, edges, entry: Item, kinds: list[str], numbered: bool = True) -> None:
    x0, y0, x1, y1, cx, cy, r = _node_box(node)
    words = f"{entry.number}. {entry.where}\n" + "\n".join(entry.lines)
    node.set("class", node.get("class") + " marked " + " ".join(f"mark-{k}" for k in kinds))
    node.set("data-mark", str(entry.number))
    pad = 2.5
    ray_kind = next((k for k in kinds if k != "shadow"), None)
    if ray_kind is not None:
        colour, width, dash = MARK_STROKES[ray_kind]
        box = svg.add(node, "rect", x=svg_number(x0 - pad), y=svg_number(y0 - pad), width=svg_number(x1 - x0 + 2 * pad), height=svg_number(y1 - y0 + 2 * pad),
                      rx="3", fill="none", stroke=colour, stroke_width=width, stroke_dasharray=dash, class_=f"mark mark-{ray_kind}")
        box.append(title(words))
        _edge_style(edges, node, stroke=colour, width="2.5", dash=dash)
    if "shadow" in kinds:
        colour, width, dash = MARK_STROKES["shadow"]
        verdicts = next((t for t in node.findall("text") if t.get("class") == "shadow-marks"), None)
        if verdicts is not None and verdicts.text:
            size = float(verdicts.get("font-size"))
            w = text_width(verdicts.text, size) + 4
            x, y = float(verdicts.get("x")), float(verdicts.get("y"))
            shape = svg.add(node, "rect", x=svg_number(x - w / 2), y=svg_number(y - 0.93 * size - 1), width=svg_number(w), height=svg_number(1.17 * size + 2),
                            rx="2", fill="none", stroke=colour, stroke_width=width, stroke_dasharray=dash, class_="mark mark-shadow")
        else:
            top = y1 + pad + 1
            points = f"{svg_number(cx - 4)},{svg_number(top + 6)} {svg_number(cx + 4)},{svg_number(top + 6)} {svg_number(cx)},{svg_number(top)}"
            shape = svg.add(node, "polygon", points=points, fill=colour, class_="mark mark-shadow")
        shape.append(title(words))
    if r >= 6 and numbered:
        size = min(10.0, r * 1.15) if entry.number < 10 else min(8.0, r * 0.95)
        number = svg.text(node, cx, cy + 0.36 * size, str(entry.number), size, anchor="middle", fill="#ffffff",
                          font_weight="bold", class_="mark-number")
        number.append(title(words))
