"""Ray trees as JSON snapshots (format in ``docs/trace-format.md``)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from whitted.core.version import __version__
from whitted.core import trace_format
from whitted.core.files import atomic_path
from whitted.core.ir import FRESNEL_MODES, TEXTURE_SLOTS, SceneIR

from .lights import light_kind
from .probe import Probe
from .rays import RAY_KINDS
from .raytree import RayTree
from .shapes import SHAPES


TEXTURED_INPUTS = {"diffuse": "diffuse_color", "ks": "ks", "kr": "kr"}
"""The name a snapshot's ``material.textured`` gives each texture slot of the IR: the material field it replaces."""


def _vec(v) -> list[float]:
    return [float(x) for x in v]


def scene_objects(ir: SceneIR) -> list[dict]:
    """Every primitive as its drawing (``scene.objects``, see ``docs/trace-format.md``), kind by kind."""
    colors = ir.materials.diffuse_color
    return [
        drawable
        for kind, shape in SHAPES.items()
        if getattr(ir, kind) is not None
        for drawable in shape.drawables(getattr(ir, kind), ir.prim_paths, colors)
    ]


def scene_header(ir: SceneIR) -> dict:
    """What a reader needs to draw the probes: image size, camera, lights, objects."""
    s, c = ir.settings, ir.camera
    header = {
        "name": Path(ir.source).stem if ir.source else "",
        "source": ir.source,
        "width": s.width,
        "height": s.height,
        "max_depth": s.max_depth,
        "samples_per_pixel": s.samples_per_pixel,
        **({"adaptive_threshold": float(s.adaptive_threshold)} if s.adaptive_threshold > 0 else {}),
        "min_weight": float(s.min_weight),
        "shadow_rule": s.shadow_rule,
        "background": _vec(s.background),
        "camera": {
            "projection": c.projection,
            "eye": _vec(c.eye),
            "forward": _vec(c.forward),
            "window_origin": _vec(c.window_origin),
            "window_u": _vec(c.window_u),
            "window_v": _vec(c.window_v),
        },
        "lights": [],
    }
    if ir.lights is not None:
        for i in range(len(ir.lights.kind)):
            kind = light_kind(ir.lights.kind[i])
            header["lights"].append(
                {"prim": ir.prim_paths[ir.lights.prim[i]], "kind": kind.name, "color": _vec(ir.lights.color[i]), **kind.describe(ir.lights, i)}
            )
    header["objects"] = scene_objects(ir)
    return header


class _TreeWriter:
    def __init__(self, ir: SceneIR, tree: RayTree):
        self.ir = ir
        self.tree = tree
        prims = []
        for kind in SHAPES:
            table = getattr(ir, kind)
            if table is not None:
                prims.extend(ir.prim_paths[i] for i in table.prim)  # one prim per traced primitive, in id order
        self.primitive_paths = prims
        self.textured: dict[int, list[str]] = {}  # material row -> the inputs textures feed, in TEXTURE_SLOTS order
        bindings = ir.material_textures
        if bindings is not None:
            for material, slot in sorted(zip(bindings.material.tolist(), bindings.slot.tolist()), key=lambda pair: pair[1]):
                name = TEXTURED_INPUTS[TEXTURE_SLOTS[slot]]
                if name not in self.textured.setdefault(material, []):
                    self.textured[material].append(name)

    def material(self, index: int) -> dict:
        m = self.ir.materials
        return {
            "name": m.names[index],
            "diffuse_color": _vec(m.diffuse_color[index]),
            "ka": float(m.ka[index]),
            "kd": float(m.kd[index]),
            "ks": float(m.ks[index]),
            "specular_exponent": float(m.specular_exponent[index]),
            "kr": float(m.kr[index]),
            "kt": float(m.kt[index]),
            "ior": float(m.ior[index]),
            "fresnel": FRESNEL_MODES[m.fresnel[index]],
            "textured": self.textured.get(index, []),
        }

    def shadow(self, row: int) -> dict:
        t = self.tree
        length = float(t.shadow_length[row])
        blocker = int(t.shadow_blocker[row])
        return {
            "light": self.ir.prim_paths[self.ir.lights.prim[t.shadow_light[row]]],
            "origin": _vec(t.shadow_origin[row]),
            "direction": _vec(t.shadow_direction[row]),
            "length": length if np.isfinite(length) else None,
            "transmittance": float(t.shadow_transmittance[row]),
            "blocked_by": None
            if blocker < 0
            else {"prim": self.primitive_paths[blocker], "t": float(t.shadow_blocker_t[row])},
        }

    def ray(self, row: int) -> dict:
        t = self.tree
        node = {
            "kind": RAY_KINDS[t.kind[row]],
            "depth": int(t.depth[row]),
            "origin": _vec(t.origin[row]),
            "direction": _vec(t.direction[row]),
            "weight": float(t.weight[row]),
            "color": _vec(t.color[row]),
            "hit": None,
            "children": [self.ray(child) for child in t.children(row)],
        }
        if t.primitive[row] >= 0:
            node["hit"] = {
                "t": float(t.t[row]),
                "prim": self.primitive_paths[t.primitive[row]],
                "point": _vec(t.point[row]),
                "normal": _vec(t.normal[row]),
                "entering": bool(t.entering[row]),
                "local": _vec(t.local[row]),
                "fresnel": float(t.fresnel[row]),
                "total_internal_reflection": bool(t.total_internal[row]),
                "material": self.material(int(t.material[row])),
                "shadows": [self.shadow(s) for s in t.shadows_of(row)],
            }
            if row in t.hit_records:  # the extra facts a kind records about its hits (CSG spans)
                record = t.hit_records[row]
                node["hit"].update(SHAPES[record["kind"]].describe_record(getattr(self.ir, record["kind"]), self.ir.prim_paths, record))
        return node


def probe_record(ir: SceneIR, probe: Probe) -> dict:
    writer = _TreeWriter(ir, probe.tree)
    record = {
        "label": probe.label,
        "color": _vec(probe.color),
        "samples": [writer.ray(root) for root in probe.tree.roots()],
    }
    if probe.pixel is not None:
        record["pixel"] = list(probe.pixel)
    points = probe.sample_points
    if points is not None:  # adaptive supersampling: which point of the pixel each sample is, and its share
        record["sample_points"] = [
            {"position": [float(x), float(y)], "share": float(w), "level": int(level)}  # share: exact (a dyadic fraction)
            for x, y, w, level in zip(points.x, points.y, points.weight, points.level)
        ]
    return record


def snapshot(ir: SceneIR, probes: list[Probe]) -> dict:
    """The snapshot document for ``probes`` of scene ``ir``."""
    return {
        "format": trace_format.FORMAT,
        "version": trace_format.VERSION,
        "generator": f"whitted {__version__}",
        "scene": scene_header(ir),
        "probes": [probe_record(ir, p) for p in probes],
    }


def write_snapshot(path: str | Path, ir: SceneIR, probes: list[Probe]) -> Path:
    """Write the canonical snapshot of ``probes`` to ``path`` atomically."""
    text = trace_format.dumps(snapshot(ir, probes))
    with atomic_path(path) as tmp:
        tmp.write_text(text)
    return Path(path)
