"""A minimal Whitted ray tracer on the kit: spheres, bounded planes, point and distant lights, shadows, mirrors.

    python example.py SCENE.json OUTDIR [X Y ...]

reads a handout's JSON scene and writes ``OUTDIR/<case>.png`` (8-bit sRGB)
and, for each probe pixel X Y, ``OUTDIR/<case>.px<X>_<Y>.tree.json``, the
files a submission holds. The standard library and whitted_kit only. It
follows docs/illumination.md for what it handles (the opaque shadow rule,
reflection with constant kr) and refuses the rest: glass (kt > 0), Fresnel,
ellipsoids, CSG, meshes and textures are yours to add.
"""

import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import whitted_kit as kit  # noqa: E402

SHADOW_END = 1 - 2.0**-26  # a shadow ray to a point light ends just short of it


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def sub(a, b):
    return [a[0] - b[0], a[1] - b[1], a[2] - b[2]]


def cross(a, b):
    return [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]


def along(o, t, d):
    return [o[0] + t * d[0], o[1] + t * d[1], o[2] + t * d[2]]


def unit(v):
    length = math.sqrt(dot(v, v))
    return [c / length for c in v]


class Scene:
    def __init__(self, path):
        self.json = kit.load_scene(path)
        s = self.json
        problems = [f"{len(s[k])} {k}" for k in ("ellipsoids", "csg", "meshes", "textures") if s[k]]
        problems += [f"material {m['name']} (kt > 0 or Fresnel)" for m in s["materials"] if m["kt"] > 0 or m["fresnel"] != "none"]
        if problems:
            sys.exit(f"example.py: this minimal tracer does not handle {', '.join(problems)}")
        # One list of primitives, spheres before planes: the order that breaks ties between equal t.
        self.prims = [("sphere", p) for p in s["spheres"]]
        for p in s["planes"]:
            n = p["normal"]
            du, dv = cross(p["half_v"], n), cross(n, p["half_u"])  # the dual basis: (x - centre) . du = a
            du = [c / dot(du, p["half_u"]) for c in du]
            dv = [c / dot(dv, p["half_v"]) for c in dv]
            self.prims.append(("plane", dict(p, du=du, dv=dv)))

    def roots(self, index, o, d):
        """The t of ray (o, d) on primitive ``index``, nearest first (inf where it misses)."""
        kind, p = self.prims[index]
        if kind == "sphere":
            oc = sub(o, p["center"])
            b = dot(oc, d)
            f = [oc[k] - b * d[k] for k in range(3)]
            disc = p["radius"] ** 2 - dot(f, f)
            if disc < 0:
                return math.inf, math.inf
            q = -(b + math.copysign(math.sqrt(disc), b))
            c = dot(oc, oc) - p["radius"] ** 2
            t0, t1 = q, (c / q if q != 0 else q)
            return min(t0, t1), max(t0, t1)
        denominator = dot(d, p["normal"])
        if denominator == 0:
            return math.inf, math.inf
        t = dot(sub(p["center"], o), p["normal"]) / denominator
        x = sub(along(o, t, d), p["center"])
        inside = abs(dot(x, p["du"])) <= 1 and abs(dot(x, p["dv"])) <= 1
        return (t, math.inf) if inside else (math.inf, math.inf)

    def nearest(self, o, d, skip, t_max=math.inf):
        """``(t, index)`` of the first hit with 0 < t < t_max, not on primitive ``skip`` (the one the ray leaves)."""
        best = (math.inf, -1)
        for index in range(len(self.prims)):
            if index == skip:
                continue  # a ray leaving a sphere outwards, or a plane, cannot meet it again
            for t in self.roots(index, o, d):
                if 0 < t < min(best[0], t_max):
                    best = (t, index)
                    break
        return best


def trace(scene, o, d, depth, kind, weight, path_weight, probe, parent, skip):
    s = scene.json["settings"]
    r = probe.ray(kind, o, d, weight, parent) if probe else None
    t, index = scene.nearest(o, d, skip)
    if index < 0:
        if probe:
            probe.color(r, s["background"])
        return list(s["background"])
    shape, p = scene.prims[index]
    point = along(o, t, d)
    if shape == "sphere":
        outward = unit(sub(point, p["center"]))
        point = along(p["center"], p["radius"], outward)  # back onto the surface
    else:
        outward = p["normal"]
    entering = dot(d, outward) <= 0
    n = outward if entering else [-c for c in outward]  # the facing normal
    if probe:
        probe.hit(r, t, p["prim"], point, outward, entering)
    m = scene.json["materials"][p["material"]]
    od = m["diffuse_color"]
    local = [m["ka"] * a * c for a, c in zip(s["ambient"], od)]
    v = [-c for c in d]
    for light in scene.json["lights"]:
        if light["kind"] == "point":
            to_light = sub(light["position"], point)
            distance = math.sqrt(dot(to_light, to_light))
            l, t_max, length = [c / distance for c in to_light], distance * SHADOW_END, distance
        else:
            l, t_max, length = light["direction"], math.inf, None
        n_dot_l = dot(n, l)
        if n_dot_l <= 0:
            continue  # the light is behind the surface: no shadow ray
        blocker_t, blocker = scene.nearest(point, l, index, t_max)
        lit = 1.0 if blocker < 0 else 0.0
        if probe:
            probe.shadow(r, light["prim"], l, lit, length=length, origin=point,
                         blocked_by=None if blocker < 0 else scene.prims[blocker][1]["prim"], blocked_t=blocker_t)
        reflected_l = [2 * n_dot_l * n[k] - l[k] for k in range(3)]
        highlight = m["ks"] * max(0.0, dot(reflected_l, v)) ** m["specular_exponent"]
        for k in range(3):
            local[k] += lit * light["color"][k] * (m["kd"] * od[k] * n_dot_l + highlight)
    if probe:
        probe.local(r, local)
    color = list(local)
    if depth < s["max_depth"] and m["kr"] > 0 and path_weight * m["kr"] >= s["min_weight"]:
        mirror = unit([d[k] - 2 * dot(d, n) * n[k] for k in range(3)])
        child = trace(scene, point, mirror, depth + 1, "reflected", m["kr"], path_weight * m["kr"], probe, r, index)
        color = [color[k] + m["kr"] * child[k] for k in range(3)]
    if probe:
        probe.color(r, color)
    return color


def main(argv):
    if len(argv) < 2 or len(argv) % 2:
        sys.exit("usage: python example.py SCENE.json OUTDIR [X Y ...]")
    scene = Scene(argv[0])
    folder, case = argv[1], scene.json["case"]
    s = scene.json["settings"]
    if s["samples_per_pixel"] > 1:
        print(f"example.py: traces 1 sample per pixel (the scene asks for {s['samples_per_pixel']})", file=sys.stderr)
    os.makedirs(folder, exist_ok=True)
    pixels = []
    for y in range(s["height"]):
        for x in range(s["width"]):
            o, d = kit.pixel_ray(scene.json, x, y)
            pixels.extend(trace(scene, o, d, 1, "primary", 1.0, 1.0, None, None, -1))
    kit.write_png(os.path.join(folder, f"{case}.png"), s["width"], s["height"], pixels)
    for x, y in zip(map(int, argv[2::2]), map(int, argv[3::2])):
        snap = kit.Snapshot(generator="whitted kit example.py")
        probe = snap.probe(x, y)
        o, d = kit.pixel_ray(scene.json, x, y)
        trace(scene, o, d, 1, "primary", 1.0, 1.0, probe, None, -1)
        snap.write(os.path.join(folder, f"{case}.px{x}_{y}.tree.json"))


if __name__ == "__main__":
    main(sys.argv[1:])
