"""Every ray, hit and shadow ray of a drawing has a tooltip with its numbers; no name can make the SVG ill-formed."""

from __future__ import annotations

import json
import subprocess
import xml.etree.ElementTree as ET

import pytest

from whitted.core import trace_format
from whitted.simulation.svg import simulation_svg
from whitted.simulation.text import printable, xml_safe
from whitted.tracer.probe import probe_pixels
from whitted.tracer.snapshot import snapshot

from conftest import require_tool

SVG = "{http://www.w3.org/2000/svg}"


@pytest.fixture(scope="module")
def probe_drawing(showcase):
    """The probe of the issue, with its drawing: glass, mirror, blocked and lit shadow rays."""
    scene = showcase.with_settings(width=160)
    doc = trace_format.loads(trace_format.dumps(snapshot(scene, probe_pixels(scene, [(100, 57)]))))
    return doc, ET.fromstring(simulation_svg(doc, 0))


def _title(element) -> str:
    found = element.find(f"{SVG}title")
    assert found is not None, ET.tostring(element, encoding="unicode")[:200]
    return found.text


def _vec(v) -> str:
    return "(" + ", ".join(f"{c:.6g}" for c in v) + ")"


def _rgb(c) -> str:
    return "(" + ", ".join(f"{x:.4f}" for x in c) + ")"


def test_every_ray_segment_and_tree_node_carries_its_numbers(probe_drawing):
    doc, root = probe_drawing
    rays = list(trace_format.iter_rays(doc["probes"][0]))
    view = root.find(f".//{SVG}g[@id='rays']")
    tree = root.find(f".//{SVG}g[@id='tree']")
    for index, ray in enumerate(rays):
        (segment,) = [e for e in view.findall(f"{SVG}line[@data-ray='{index}']") if "shadow" not in e.get("class")]
        (node,) = tree.findall(f"{SVG}g[@data-ray='{index}']")
        for title in (_title(segment), _title(node)):
            assert f"{ray['kind']} ray, depth {ray['depth']}, weight {ray['weight']:.4f}" in title
            assert f"origin {_vec(ray['origin'])}" in title and f"direction {_vec(ray['direction'])}" in title
            assert f"returned colour {_rgb(ray['color'])}" in title
            if ray["hit"]:
                assert f"hit {ray['hit']['prim']} at t = {ray['hit']['t']:.6g}" in title
                assert f"local colour {_rgb(ray['hit']['local'])}" in title
            else:
                assert "escaped" in title


def test_every_hit_point_and_shadow_ray_carries_its_numbers(probe_drawing):
    doc, root = probe_drawing
    view = root.find(f".//{SVG}g[@id='rays']")
    verdicts = set()
    for index, ray in enumerate(trace_format.iter_rays(doc["probes"][0])):
        if not ray["hit"]:
            assert view.find(f"{SVG}circle[@data-ray='{index}']") is None
            continue
        (dot,) = view.findall(f"{SVG}circle[@data-ray='{index}']")
        assert f"point {_vec(ray['hit']['point'])}, normal {_vec(ray['hit']['normal'])}" in _title(dot)
        shadows = [e for e in view.findall(f"{SVG}line[@data-ray='{index}']") if "shadow" in e.get("class")]
        assert len(shadows) == len(ray["hit"]["shadows"])
        for line, shadow in zip(shadows, ray["hit"]["shadows"]):
            title = _title(line)
            assert f"shadow ray to {shadow['light']}" in title and f"direction {_vec(shadow['direction'])}" in title
            assert f"transmittance S = {shadow['transmittance']:.4f}" in title
            blocked = shadow["blocked_by"]
            if blocked:
                assert f"by {blocked['prim']} at t = {blocked['t']:.6g}" in title
            else:
                assert "lit (S = " in title
            verdicts.add(blocked is None)
    assert verdicts == {True, False}  # the probe has both lit and blocked shadow rays
    for mark in view.findall(f"{SVG}g[@class='blocked-mark']"):
        assert "blocked by" in _title(mark)


HOSTILE = '/World/Bad\x00\x01\x1b[31m\x7f<&>"\ud800\ufffe\n\tName\x85]]>'


def test_names_with_control_characters_keep_the_svg_well_formed(probe_drawing, tmp_path):
    rsvg = require_tool("rsvg-convert", "librsvg2-bin")
    doc = json.loads(json.dumps(probe_drawing[0]))
    doc["scene"]["name"] = "scene\x02name"
    first = doc["probes"][0]["samples"][0]
    first["hit"]["prim"] = HOSTILE
    first["hit"]["shadows"][0]["light"] = HOSTILE
    doc["scene"]["objects"][0]["prim"] = HOSTILE
    doc["scene"]["lights"][0]["prim"] = HOSTILE
    doc = trace_format.loads(json.dumps(doc))  # the reader takes such names: they are the drawing's problem
    text = simulation_svg(doc, 0)
    root = ET.fromstring(text)  # well-formed
    path = tmp_path / "hostile.svg"
    path.write_bytes(text.encode("utf-8"))  # encodable (no lone surrogate)
    subprocess.run([rsvg, str(path), "-o", str(tmp_path / "hostile.png")], check=True)
    shown = printable(HOSTILE)
    assert shown == '/World/Bad\\x00\\x01\\x1b[31m\\x7f<&>"\\ud800\\ufffe\\x0a\\x09Name\\x85]]>'
    titles = [t.text for t in root.iter(f"{SVG}title")]
    assert any(shown in t for t in titles)
    node = root.find(f".//{SVG}g[@id='tree']/{SVG}g[@data-ray='0']")
    assert f"hit {shown} at t" in _title(node)
    assert any((t.text or "").startswith("scene\\x02name") for t in root.iter(f"{SVG}text"))


def test_xml_safe_keeps_line_breaks_and_escapes_what_xml_forbids():
    assert xml_safe("a\nb\tc") == "a\nb\tc"
    assert xml_safe("a\x00b\x1fc\ud800") == "a\\x00b\\x1fc\\ud800"
    assert printable("a\nb") == "a\\x0ab"
    assert printable("/World/Ünïcode_名前") == "/World/Ünïcode_名前"
