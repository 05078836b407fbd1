"""What is handed in: ray-tree snapshots (docs/trace-format.md) and sRGB PNG images."""
from __future__ import annotations

import json
import math

import numpy as np

GENERATOR = "a3-student-tracer 1.0"
# docs/trace-format.md, "Canonical form": numbers of a fixed scale, rounded to 6 decimals
FIXED_SCALE = {"color", "local", "background", "diffuse_color", "weight", "transmittance",
               "fresnel", "ka", "kd", "ks", "kr", "kt"}
OPTIONAL_HIT = ("fresnel", "total_internal_reflection", "material", "csg")


def floats(v):
    return [float(x) for x in v]


class Recorder:
    """Writes down, ray by ray, what `Tracer.trace` did: the nodes of the ray trees."""

    def __init__(self):
        self.nodes = []

    def _node(self, kind, depth, o, d, w):
        self.nodes.append({"kind": kind, "depth": int(depth), "origin": floats(o),
                           "direction": floats(d), "weight": float(w), "color": None,
                           "hit": None, "children": []})
        return len(self.nodes) - 1

    def root(self, o, d):
        return self._node("primary", 1, o, d, 1.0)

    def child(self, parent, kind, depth, o, d, w):
        i = self._node(kind, depth, o, d, w)
        self.nodes[parent]["children"].append(self.nodes[i])
        return i

    def record_hits(self, tr, ids, h, p, n_out, entering, mat, local, total, F, tir, glass,
                    shadow_rec, o, d):
        scene = tr.scene
        shaded, per_light = shadow_rec if shadow_rec else (np.array([], int), [])
        where_shaded = {int(j): s for s, j in enumerate(shaded)}
        for j, nid in enumerate(ids):
            node = self.nodes[nid]
            node["color"] = floats(total[j])
            obj = int(h.obj[j])
            m = scene.materials[int(mat[j])]
            hit = {"t": float(h.t[j]), "prim": tr.prims[obj], "point": floats(p[j]),
                   "normal": floats(n_out[j]), "entering": bool(entering[j]),
                   "local": floats(local[j]), "shadows": [],
                   "fresnel": float(F[j]), "total_internal_reflection": bool(tir[j])}
            material = {"name": m.name, "diffuse_color": list(m.diffuse), "ka": m.ka, "kd": m.kd,
                        "ks": m.ks, "specular_exponent": m.n, "kr": m.kr, "kt": m.kt, "ior": m.ior}
            if m.fresnel in ("none", "schlick"):      # the schema knows no other token
                material["fresnel"] = m.fresnel
            hit["material"] = material
            s = where_shaded.get(j)
            if s is not None:
                for light, lit, origin, L, length, trans, blocker, block_t in per_light:
                    if not lit[s]:
                        continue
                    k = int(lit[:s].sum())
                    b = int(blocker[k])
                    hit["shadows"].append({
                        "light": light.prim, "origin": floats(origin[k]), "direction": floats(L[k]),
                        "length": float(length[k]) if math.isfinite(length[k]) else None,
                        "transmittance": float(trans[k]),
                        "blocked_by": None if b < 0 else {"prim": tr.prims[b], "t": float(block_t[k])}})
            if obj >= tr.n_s + tr.n_p:
                hit["csg"] = self.csg_record(tr, obj - tr.n_s - tr.n_p, int(h.leaf[j]), o[j], d[j])
                if tr.opts.csg_operand_prim:
                    hit["prim"] = hit["csg"]["operand"]
            node["hit"] = hit

    @staticmethod
    def csg_record(tr, c, leaf, o, d):
        solid = tr.scene.solids[c]
        t0, t1 = tr.geo.leaf_spans(o[None, :], d[None, :])
        spans = tr.geo.solid_spans(solid, t0, t1)
        operands = []
        for i in solid.leaves:
            ok = np.isfinite(t0[0, i]) and t0[0, i] < t1[0, i]
            operands.append({"prim": tr.scene.leaf_prim[i],
                             "span": [float(t0[0, i]), float(t1[0, i])] if ok else None})
        return {"solid": solid.prim, "operand": tr.scene.leaf_prim[leaf], "operands": operands,
                "spans": [[float(a), float(b)] for a, b, v in
                          zip(spans.a[0], spans.b[0], spans.valid[0]) if v]}


def scene_header(scene, source_name, spp, max_depth):
    s, cam = scene.settings, scene.camera
    objects = []
    mats = scene.materials
    o2w_rows = lambda m: [floats(r) for r in m[:3]] + [[0.0, 0.0, 0.0, 1.0]]
    for m, mi, prim in zip(scene.sphere_o2w, scene.sphere_mat, scene.sphere_prim):
        objects.append({"prim": prim, "shape": "quadric", "object_to_world": o2w_rows(m),
                        "color": list(mats[mi].diffuse), "role": "solid"})
    for c, hu, hv, mi, prim in zip(scene.plane_center, scene.plane_hu, scene.plane_hv,
                                   scene.plane_mat, scene.plane_prim):
        corners = [c - hu - hv, c + hu - hv, c + hu + hv, c - hu + hv]
        objects.append({"prim": prim, "shape": "polygon", "points": [floats(x) for x in corners],
                        "color": list(mats[mi].diffuse), "role": "solid"})
    for m, mi, prim in zip(scene.leaf_o2w, scene.leaf_mat, scene.leaf_prim):
        objects.append({"prim": prim, "shape": "quadric", "object_to_world": o2w_rows(m),
                        "color": list(mats[mi].diffuse), "role": "operand"})
    lights = []
    for light in scene.lights:
        entry = {"prim": light.prim, "kind": light.kind, "color": floats(light.color)}
        if light.position is not None:
            entry["position"] = floats(light.position)
        if light.direction is not None:
            entry["direction"] = floats(light.direction)
        lights.append(entry)
    return {"name": scene.name, "source": source_name, "width": s.width, "height": s.height,
            "max_depth": max_depth, "samples_per_pixel": spp, "shadow_rule": s.shadow_rule,
            "background": list(s.background),
            "camera": {"projection": cam.projection, "eye": floats(cam.eye),
                       "forward": floats(cam.forward), "window_origin": floats(cam.window_origin),
                       "window_u": floats(cam.window_u), "window_v": floats(cam.window_v)},
            "lights": lights, "objects": objects}


def strip_optional(ray):
    out = {k: v for k, v in ray.items() if k != "children"}
    if ray["hit"] is not None:
        hit = {k: v for k, v in ray["hit"].items() if k not in OPTIONAL_HIT}
        hit["shadows"] = [{k: v for k, v in s.items() if k != "origin"} for s in hit["shadows"]]
        out["hit"] = hit
    out["children"] = [strip_optional(c) for c in ray["children"]]
    return out


def canonical(value, key=None, round_all=False):
    """Numbers as docs/trace-format.md asks: fixed-scale ones to 6 decimals, others exact."""
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, dict):
        return {k: canonical(v, k, round_all) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [canonical(v, key, round_all) for v in value]
    if isinstance(value, (bool, str)) or value is None:
        return value
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        return int(value)
    x = float(value)
    if not math.isfinite(x):
        raise ValueError(f"non-finite number under {key!r}")
    if key in FIXED_SCALE or round_all:
        x = round(x, 6)
    return x + 0.0          # -0.0 -> 0.0


def snapshot(probes, header=None, minimal=False, rounded=False):
    """The snapshot document: probes are (pixel, colour, sample trees)."""
    doc = {"format": "whitted-ray-tree", "version": 1}
    if not minimal:
        doc["generator"] = GENERATOR
        if header is not None:
            doc["scene"] = header
    doc["probes"] = []
    for (x, y), color, samples in probes:
        probe = {"label": f"px{x}_{y}", "color": floats(color),
                 "samples": [strip_optional(s) for s in samples] if minimal else samples}
        if not minimal:
            probe["pixel"] = [int(x), int(y)]
        doc["probes"].append(probe)
    return canonical(doc, round_all=rounded)


def write_json(path, doc):
    path.write_text(json.dumps(doc, indent=2, sort_keys=True) + "\n")


def srgb_encode(c):
    c = np.clip(c, 0.0, 1.0)
    return np.where(c <= 0.0031308, 12.92 * c, 1.055 * np.power(c, 1 / 2.4) - 0.055)


def write_png(path, linear, srgb_twice=False):
    """An 8-bit sRGB PNG of a linear (H, W, 3) image."""
    import OpenImageIO as oiio
    encoded = srgb_encode(linear)
    if srgb_twice:
        encoded = srgb_encode(encoded)
    codes = np.round(encoded * 255).astype(np.uint8)
    h, w = codes.shape[:2]
    out = oiio.ImageOutput.create(str(path))
    if out is None:
        raise OSError(f"cannot write {path}: {oiio.geterror()}")
    out.open(str(path), oiio.ImageSpec(w, h, 3, oiio.UINT8))
    out.write_image(codes)
    out.close()
