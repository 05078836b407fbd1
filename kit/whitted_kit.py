"""whitted_kit: the student kit for Python (one file, the standard library only).

Read a handout's JSON scene, record the ray tree of a probe pixel as your
recursion visits it, and write a snapshot that ``whitted validate-trace``
accepts. The C++ header ``whitted_kit.hpp`` has the same API.

    import whitted_kit as kit

    scene = kit.load_scene("scenes/one-level.json")
    snap = kit.Snapshot(generator="my-tracer 1.0")
    probe = snap.probe(100, 40)                  # pixel (100, 40): column 100, row 40 from the top
    origin, direction = kit.pixel_ray(scene, 100, 40)
    r = probe.ray("primary", origin, direction)  # an id; children pass it as parent=r
    probe.hit(r, t, prim, point, normal, entering)
    probe.shadow(r, light, direction, transmittance, length=distance, blocked_by=None)
    probe.local(r, local_rgb)
    probe.color(r, returned_rgb)
    snap.write("one-level.px100_40.tree.json")

Numbers are written so that they read back as the same doubles (Python's
``repr``), names are JSON-escaped, and NaN or infinity is refused when it is
recorded, with the ray and the field that holds it. Also here: the camera's
primary rays (:func:`pixel_ray`), PFM and PPM readers for the handout's
textures and a PNG writer (:func:`write_png`, sRGB-encoded 8-bit).
"""

from __future__ import annotations

import json
import math
import os
import re
import struct
import zlib

SCENE_FORMAT, SCENE_VERSION = "whitted-scene", 1
TREE_FORMAT, TREE_VERSION = "whitted-ray-tree", 1
RAY_KINDS = ("primary", "reflected", "refracted")
UNIT_TOLERANCE = 1e-3  # how far from 1 the length of a direction or normal may be (whitted validate-trace's)
_NUMBER_LIST = re.compile(r"\[\s*((?:-?[\d.eE+-]+,?\s*)+)\]")  # a list of numbers only, as json.dumps spreads it


class KitError(ValueError):
    """Something the kit refuses, said in words: the probe, the ray and the field."""


# --------------------------------------------------------------------------- the JSON scene


def load_scene(path):
    """The JSON scene of a handout (format ``whitted-scene``, version 1) as plain dicts and lists.

    Keys: ``settings``, ``camera``, ``materials``, ``lights``, ``spheres``,
    ``ellipsoids``, ``planes``, ``csg``, ``meshes``, ``textures`` (see the
    handout's README). Each texture's ``files`` are made paths you can open;
    ``folder`` is the folder of the scene file.
    """
    with open(path, encoding="utf-8") as stream:
        scene = json.load(stream)
    if not isinstance(scene, dict) or scene.get("format") != SCENE_FORMAT:
        raise KitError(f"{path}: not a whitted JSON scene (format {SCENE_FORMAT!r})")
    if scene.get("version") != SCENE_VERSION:
        raise KitError(f"{path}: JSON scene version {scene.get('version')!r}; this kit reads version {SCENE_VERSION}")
    folder = os.path.dirname(os.path.abspath(path))
    scene["folder"] = folder
    for texture in scene["textures"]:
        if texture["kind"] == "image":
            texture["files"] = {k: os.path.join(folder, v) for k, v in texture["files"].items()}
            if texture["alpha"]:
                texture["alpha"] = os.path.join(folder, texture["alpha"])
    return scene


def pixel_ray(scene, x, y, sx=0.5, sy=0.5):
    """``(origin, direction)`` of the primary ray through point ``(sx, sy)`` of pixel ``(x, y)`` (0.5, 0.5: its centre).

    The point is ``window_origin + (x + sx)/width * window_u + (y + sy)/height * window_v``;
    a perspective ray starts at the eye and passes through it, an orthographic one
    starts there and goes along ``forward``.
    """
    camera, settings = scene["camera"], scene["settings"]
    fx, fy = (x + sx) / settings["width"], (y + sy) / settings["height"]
    point = [o + fx * u + fy * v for o, u, v in zip(camera["window_origin"], camera["window_u"], camera["window_v"])]
    if camera["projection"] == "orthographic":
        return point, list(camera["forward"])
    eye = camera["eye"]
    d = [p - e for p, e in zip(point, eye)]
    length = math.sqrt(sum(c * c for c in d))
    return list(eye), [c / length for c in d]


class Image:
    """Pixels as floats, ``channels`` per pixel, rows from the top: ``texel(x, y)`` is column x, row y."""

    def __init__(self, width, height, channels, data):
        self.width, self.height, self.channels, self.data = width, height, channels, data

    def texel(self, x, y):
        start = (y * self.width + x) * self.channels
        return tuple(self.data[start : start + self.channels])


def _header(stream, count):
    """The first ``count`` whitespace-separated tokens of a PNM/PFM header (comments skipped)."""
    tokens, token = [], b""
    while len(tokens) < count:
        ch = stream.read(1)
        if not ch:
            raise KitError("truncated image header")
        if ch == b"#":
            while ch not in (b"\n", b""):
                ch = stream.read(1)
            continue
        if ch.isspace():
            if token:
                tokens.append(token.decode("ascii"))
                token = b""
        else:
            token += ch
    return tokens


def read_pfm(path):
    """A PFM file (``PF`` colour or ``Pf`` grey, float32) as an :class:`Image`, rows from the top: the exact linear texels."""
    with open(path, "rb") as stream:
        tag, width, height, scale = _header(stream, 4)
        if tag not in ("PF", "Pf"):
            raise KitError(f"{path}: not a PFM file")
        width, height, channels = int(width), int(height), 3 if tag == "PF" else 1
        order = "<" if float(scale) < 0 else ">"
        row_values = width * channels
        raw = stream.read(4 * row_values * height)
    if len(raw) != 4 * row_values * height:
        raise KitError(f"{path}: truncated PFM pixels")
    values = struct.unpack(f"{order}{row_values * height}f", raw)
    rows = [values[r * row_values : (r + 1) * row_values] for r in range(height)]
    return Image(width, height, channels, [v for row in reversed(rows) for v in row])  # PFM stores the bottom row first


def read_ppm(path):
    """A binary PPM (``P6``, 8-bit) as an :class:`Image` of codes 0-255 (the handout's are sRGB-encoded: decode them with :func:`srgb_decode`)."""
    with open(path, "rb") as stream:
        tag, width, height, top = _header(stream, 4)
        if tag != "P6" or int(top) > 255:
            raise KitError(f"{path}: not an 8-bit binary PPM (P6)")
        width, height = int(width), int(height)
        raw = stream.read(3 * width * height)
    if len(raw) != 3 * width * height:
        raise KitError(f"{path}: truncated PPM pixels")
    return Image(width, height, 3, list(raw))


def srgb_encode(linear):
    """A linear value (clipped to [0, 1]) sRGB-encoded, in [0, 1]."""
    v = min(max(linear, 0.0), 1.0)
    return v * 12.92 if v <= 0.0031308 else 1.055 * v ** (1 / 2.4) - 0.055


def srgb_decode(encoded):
    """An sRGB-encoded value in [0, 1] (an 8-bit code / 255) to linear."""
    return encoded / 12.92 if encoded <= 0.04045 else ((encoded + 0.055) / 1.055) ** 2.4


def write_png(path, width, height, linear_rgb):
    """Write ``linear_rgb`` (``width * height * 3`` floats, rows from the top) as an 8-bit sRGB-encoded PNG."""
    if len(linear_rgb) != width * height * 3:
        raise KitError(f"{path}: {len(linear_rgb)} values for a {width} x {height} RGB image ({width * height * 3} expected)")
    codes = bytearray()
    for y in range(height):
        codes.append(0)  # filter type 0 (none) for each row
        for i in range(y * width * 3, (y + 1) * width * 3):
            value = linear_rgb[i]
            if not math.isfinite(value):
                raise KitError(f"{path}: pixel ({i // 3 % width}, {y}) holds {value}; refusing to write it")
            codes.append(int(round(srgb_encode(value) * 255)))

    def chunk(kind, data):
        return struct.pack(">I", len(data)) + kind + data + struct.pack(">I", zlib.crc32(kind + data) & 0xFFFFFFFF)

    header = struct.pack(">IIBBBBB", width, height, 8, 2, 0, 0, 0)  # 8-bit RGB
    data = b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", header) + chunk(b"IDAT", zlib.compress(bytes(codes), 6)) + chunk(b"IEND", b"")
    with open(path, "wb") as stream:
        stream.write(data)


# --------------------------------------------------------------------------- snapshots


def _number(value, what):
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise KitError(f"{what} must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value):
        raise KitError(f"{what} is {value}; JSON has no NaN or infinity: find where it comes from (a division by zero, "
                       "a square root of a negative number, a ray that hit nothing)")
    return value


def _vector(value, what, unit=False, non_negative=False):
    try:
        values = [_number(v, f"{what}[{i}]") for i, v in enumerate(value)]
    except TypeError:
        raise KitError(f"{what} must be 3 numbers, got {value!r}") from None
    if len(values) != 3:
        raise KitError(f"{what} must be 3 numbers, got {len(values)}")
    if non_negative and min(values) < 0:
        raise KitError(f"{what} must be >= 0 (a linear RGB colour), got {values}")
    if unit:
        length = math.sqrt(sum(v * v for v in values))
        if abs(length - 1) > UNIT_TOLERANCE:
            raise KitError(f"{what} must be a unit vector, got length {length:.6g}: normalize it")
    return values


def _in_range(value, what, low, high=None):
    value = _number(value, what)
    if value < low or (high is not None and value > high):
        raise KitError(f"{what} must be in [{low}, {high}], got {value}" if high is not None else f"{what} must be >= {low}, got {value}")
    return value


def _name(value, what):
    if not isinstance(value, str) or not value:
        raise KitError(f"{what} must be a non-empty string (a prim path such as /World/Ball), got {value!r}")
    return value


class Probe:
    """The ray tree of one probe (a pixel, or any ray): rays by id, as :meth:`ray` returns them."""

    def __init__(self, label, pixel=None):
        self.label = label
        self.pixel = pixel
        self._rays = []  # each a dict in the snapshot's layout, with "_parent" and "_children" ids
        self._pixel_color = None

    def _path(self, ray):
        """The ray's place in the tree (``px3_4 s0/reflected``) for messages."""
        parts = []
        while self._rays[ray]["_parent"] is not None:
            parts.append(self._rays[ray]["kind"])
            ray = self._rays[ray]["_parent"]
        sample = [i for i, r in enumerate(self._rays) if r["_parent"] is None].index(ray)
        return f"probe {self.label}, ray s{sample}" + "".join("/" + p for p in reversed(parts))

    def _get(self, ray, what):
        if not isinstance(ray, int) or not 0 <= ray < len(self._rays):
            raise KitError(f"probe {self.label}: {what}: {ray!r} is not a ray id of this probe (use what ray() returned)")
        return self._rays[ray]

    def ray(self, kind, origin, direction, weight=1.0, parent=None):
        """Record a ray; returns its id. A ``primary`` ray has no parent (each is one sample of the pixel);
        a ``reflected`` or ``refracted`` one names the ray at whose hit it starts, and ``weight`` is its
        attenuation w_r or w_t. Its depth follows from its parent."""
        if kind not in RAY_KINDS:
            raise KitError(f"probe {self.label}: a ray's kind is one of {', '.join(RAY_KINDS)}, got {kind!r}")
        if (kind == "primary") != (parent is None):
            raise KitError(f"probe {self.label}: a primary ray has no parent and every other ray has one (kind {kind!r}, parent {parent!r})")
        depth = 1
        if parent is not None:
            above = self._get(parent, f"the parent of a {kind} ray")
            where = self._path(parent)
            if above["hit"] is None:
                raise KitError(f"{where}: a {kind} ray starts at a hit; record the parent's hit first")
            if any(self._rays[c]["kind"] == kind for c in above["_children"]):
                raise KitError(f"{where}: already has a {kind} ray (at most one reflected and one refracted ray per hit)")
            depth = above["depth"] + 1
        what = f"probe {self.label}, a {kind} ray"
        record = {
            "kind": kind, "depth": depth, "origin": _vector(origin, f"{what}: origin"),
            "direction": _vector(direction, f"{what}: direction", unit=True),
            "weight": _in_range(weight, f"{what}: weight", 0.0), "color": None, "hit": None, "children": [],
            "_parent": parent, "_children": [],
        }
        self._rays.append(record)
        ray = len(self._rays) - 1
        if parent is not None:
            self._rays[parent]["_children"].append(ray)
        return ray

    def hit(self, ray, t, prim, point, normal, entering):
        """The ray hit ``prim`` (its USD path; for a CSG solid, the solid's) at ``point = origin + t direction``;
        ``normal`` is the unit outward normal there (not flipped towards the ray), ``entering`` is true when
        the ray meets it from outside."""
        record = self._get(ray, "hit")
        where = self._path(ray)
        if record["hit"] is not None:
            raise KitError(f"{where}: has a hit already")
        record["hit"] = {
            "t": _in_range(t, f"{where}: hit.t", 0.0), "prim": _name(prim, f"{where}: hit.prim"),
            "point": _vector(point, f"{where}: hit.point"), "normal": _vector(normal, f"{where}: hit.normal", unit=True),
            "entering": bool(entering), "local": None, "shadows": [],
        }

    def _hit(self, ray, what):
        record = self._get(ray, what)
        if record["hit"] is None:
            raise KitError(f"{self._path(ray)}: {what} belongs to a hit; record the hit first")
        return record["hit"]

    def shadow(self, ray, light, direction, transmittance, length=None, blocked_by=None, blocked_t=None, origin=None):
        """A shadow ray from the ray's hit towards ``light`` (its prim path), one per light with N.L > 0, in light order.
        ``length``: the distance to a point light (None for a distant one); ``transmittance``: the shadow factor S
        (1 lit, 0 blocked); ``blocked_by`` and ``blocked_t``: the first primitive on the shadow ray and its t
        (None when nothing is in the way), whatever it lets through."""
        hit = self._hit(ray, "a shadow ray")
        where = f"{self._path(ray)}: shadow ray to {light!r}"
        record = {"light": _name(light, f"{where}: light")}
        if origin is not None:
            record["origin"] = _vector(origin, f"{where}: origin")
        record.update(direction=_vector(direction, f"{where}: direction", unit=True),
                      length=None if length is None else _in_range(length, f"{where}: length", 0.0),
                      transmittance=_in_range(transmittance, f"{where}: transmittance", 0.0, 1.0), blocked_by=None)
        if blocked_by is not None:
            record["blocked_by"] = {"prim": _name(blocked_by, f"{where}: blocked_by"),
                                    "t": _in_range(blocked_t, f"{where}: blocked_t", 0.0)}
        hit["shadows"].append(record)

    def local(self, ray, rgb):
        """The hit's local illumination (ambient, diffuse and specular, shadows included), linear RGB."""
        self._hit(ray, "the local colour")["local"] = _vector(rgb, f"{self._path(ray)}: hit.local", non_negative=True)

    def fresnel(self, ray, reflectance, total_internal_reflection=False):
        """Optional: the Fresnel reflectance F used at the hit (0 without Fresnel) and whether the ray was totally reflected."""
        hit = self._hit(ray, "fresnel")
        hit["fresnel"] = _in_range(reflectance, f"{self._path(ray)}: hit.fresnel", 0.0, 1.0)
        hit["total_internal_reflection"] = bool(total_internal_reflection)

    def material(self, ray, material):
        """Optional: the material at the hit (a dict of the snapshot's ``material`` keys, as the JSON scene gives them)."""
        keys = ("name", "diffuse_color", "ka", "kd", "ks", "specular_exponent", "kr", "kt", "ior", "fresnel")
        record = {key: material[key] for key in keys if key in material}
        record["textured"] = [t["input"] for t in material.get("textures", [])] if "textured" not in material else list(material["textured"])
        self._hit(ray, "the material")["material"] = record

    def csg(self, ray, solid, operand, operands, spans):
        """Optional, at a hit on a CSG solid: ``operands`` is ``[(prim, (t0, t1) or None), ...]``, ``spans`` ``[(t0, t1), ...]``."""
        hit = self._hit(ray, "csg")
        where = f"{self._path(ray)}: hit.csg"
        hit["csg"] = {
            "solid": _name(solid, f"{where}.solid"), "operand": _name(operand, f"{where}.operand"),
            "operands": [{"prim": _name(p, f"{where}.operands"), "span": None if s is None else
                          [_number(s[0], f"{where}.operands span"), _number(s[1], f"{where}.operands span")]} for p, s in operands],
            "spans": [[_number(a, f"{where}.spans"), _number(b, f"{where}.spans")] for a, b in spans],
        }

    def color(self, ray, rgb):
        """The colour the ray returns: local + the children's weighted colours, or the background if it escaped."""
        self._get(ray, "color")["color"] = _vector(rgb, f"{self._path(ray)}: color", non_negative=True)

    def pixel_color(self, rgb):
        """Optional: the probe's colour (the pixel's value). By default the mean of its samples' colours."""
        self._pixel_color = _vector(rgb, f"probe {self.label}: color", non_negative=True)

    def _tree(self, ray):
        record = self._rays[ray]
        where = self._path(ray)
        if record["color"] is None:
            raise KitError(f"{where}: has no colour; call color() for every ray")
        if record["hit"] is not None and record["hit"]["local"] is None:
            raise KitError(f"{where}: its hit has no local colour; call local()")
        if record["hit"] is None and record["_children"]:
            raise KitError(f"{where}: escaped (no hit) but has children")
        children = sorted(record["_children"], key=lambda c: RAY_KINDS.index(self._rays[c]["kind"]))
        out = {k: v for k, v in record.items() if not k.startswith("_")}
        out["children"] = [self._tree(c) for c in children]
        return out

    def to_json(self):
        roots = [i for i, r in enumerate(self._rays) if r["_parent"] is None]
        if not roots:
            raise KitError(f"probe {self.label}: no rays recorded")
        samples = [self._tree(i) for i in roots]
        color = self._pixel_color or [sum(s["color"][c] for s in samples) / len(samples) for c in range(3)]
        out = {"label": self.label}
        if self.pixel is not None:
            out["pixel"] = list(self.pixel)
        out.update(color=color, samples=samples)
        return out


class Snapshot:
    """A ray-tree snapshot (format ``whitted-ray-tree``, version 1): probes, written as one JSON file."""

    def __init__(self, generator=""):
        self.generator = generator
        self.probes = []

    def probe(self, x, y):
        """A new probe of pixel ``(x, y)`` (column x from the left, row y from the top), labelled ``px<x>_<y>``."""
        for value in (x, y):
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise KitError(f"a probe pixel is two whole numbers >= 0, got ({x!r}, {y!r})")
        probe = Probe(f"px{x}_{y}", (x, y))
        self.probes.append(probe)
        return probe

    def ray_probe(self, label):
        """A new probe of rays of your choosing (no pixel), named ``label``."""
        probe = Probe(_name(label, "a probe's label"))
        self.probes.append(probe)
        return probe

    def to_json(self):
        document = {"format": TREE_FORMAT, "version": TREE_VERSION}
        if self.generator:
            document["generator"] = str(self.generator)
        document["probes"] = [p.to_json() for p in self.probes]
        return document

    def dumps(self):
        """The snapshot as JSON text (exact numbers; NaN and infinity were refused when recorded), vectors on one line."""
        text = json.dumps(self.to_json(), indent=1, allow_nan=False, ensure_ascii=False)
        return _NUMBER_LIST.sub(lambda m: "[" + ", ".join(m.group(1).replace(",", " ").split()) + "]", text) + "\n"

    def write(self, path):
        text = self.dumps()
        with open(path, "w", encoding="utf-8") as stream:
            stream.write(text)
