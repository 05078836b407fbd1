"""Reading an assignment scene (USD) into plain NumPy arrays.

Written from docs/scene-format.md and docs/ir.md.  Only the standard USD
schemas are assumed to be registered: the course's own schemas
(WhittedMaterialAPI, WhittedRenderSettingsAPI, CsgBoolean) are read as plain
attributes with the fallbacks of the documentation, and every transform is
composed here from the `xformOp`s (a CsgBoolean is not a known Xformable, so
USD's own transform code would skip its ops).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from pxr import Sdf, Usd, UsdGeom, UsdLux, UsdShade

TIME = Usd.TimeCode.EarliestTime()

# docs/scene-format.md, "Materials", WhittedMaterialAPI fallbacks
MATERIAL_FALLBACK = dict(diffuse=(0.8, 0.8, 0.8), ka=0.1, kd=0.9, ks=0.0, n=32.0,
                         kr=0.0, kt=0.0, ior=1.5, fresnel="none")
PROCEDURAL_DEFAULTS = {
    "whitted:checker": dict(colorA=(0.9, 0.9, 0.9), colorB=(0.1, 0.1, 0.1)),
    "whitted:stripes": dict(colorA=(0.9, 0.9, 0.9), colorB=(0.1, 0.1, 0.1), width=0.5,
                            direction="s"),
    "whitted:bricks": dict(brickColor=(0.6, 0.2, 0.1), mortarColor=(0.8, 0.8, 0.8),
                           brickSize=(0.5, 0.25), mortarWidth=0.02, rowOffset=0.5),
    "whitted:noise": dict(colorA=(0.9, 0.9, 0.9), colorB=(0.1, 0.1, 0.1), frequency=4.0,
                          octaves=4, seed=0, space="st"),
}


@dataclass
class Texture:
    name: str
    kind: str                      # image, checker, stripes, bricks, noise
    st_matrix: np.ndarray          # (2, 3): (s, t) = M @ (u, v, 1)
    wrap: tuple = ("repeat", "repeat")
    filter: str = "area"
    params: dict = field(default_factory=dict)
    scale: np.ndarray = field(default_factory=lambda: np.ones(4))
    bias: np.ndarray = field(default_factory=lambda: np.zeros(4))
    texels: np.ndarray | None = None   # (h, w, 4) linear, row 0 at the top
    sat: np.ndarray | None = None      # (h + 1, w + 1, 4) summed-area table


@dataclass
class Material:
    name: str
    diffuse: tuple = MATERIAL_FALLBACK["diffuse"]
    ka: float = 0.1
    kd: float = 0.9
    ks: float = 0.0
    n: float = 32.0
    kr: float = 0.0
    kt: float = 0.0
    ior: float = 1.5
    fresnel: str = "none"
    textures: dict = field(default_factory=dict)   # slot -> (texture index, channel)


@dataclass
class Light:
    prim: str
    kind: str                 # point or distant
    color: np.ndarray
    position: np.ndarray | None = None
    direction: np.ndarray | None = None   # unit, towards the light


@dataclass
class Camera:
    prim: str
    projection: str
    eye: np.ndarray
    forward: np.ndarray
    window_origin: np.ndarray
    window_u: np.ndarray
    window_v: np.ndarray


@dataclass
class CsgSolid:
    prim: str
    tree: tuple                 # ("leaf", i) or (op, [subtrees])
    leaves: list                # indices into Scene.leaf_* arrays


@dataclass
class Settings:
    width: int = 640
    height: int = 480
    max_depth: int = 5
    spp: int = 1
    seed: int = 0
    background: tuple = (0.0, 0.0, 0.0)
    ambient: tuple = (1.0, 1.0, 1.0)
    shadow_rule: str = "opaque"
    texture_filter: str = ""
    precision: str = "float64"
    pixel_aspect: float = 1.0
    conform: str = "expandAperture"


@dataclass
class Scene:
    name: str
    source: str
    settings: Settings
    camera: Camera | None = None
    materials: list = field(default_factory=list)
    textures: list = field(default_factory=list)
    lights: list = field(default_factory=list)
    sphere_o2w: list = field(default_factory=list)     # spheres and ellipsoids
    sphere_mat: list = field(default_factory=list)
    sphere_prim: list = field(default_factory=list)
    plane_center: list = field(default_factory=list)
    plane_hu: list = field(default_factory=list)
    plane_hv: list = field(default_factory=list)
    plane_normal: list = field(default_factory=list)
    plane_mat: list = field(default_factory=list)
    plane_prim: list = field(default_factory=list)
    solids: list = field(default_factory=list)
    leaf_o2w: list = field(default_factory=list)
    leaf_mat: list = field(default_factory=list)
    leaf_prim: list = field(default_factory=list)
    warnings: list = field(default_factory=list)

    @property
    def prim_paths(self):
        """Object index -> prim path: spheres, then planes, then CSG solids."""
        return self.sphere_prim + self.plane_prim + [s.prim for s in self.solids]

    def size(self) -> float:
        """Diagonal of the box around the eye, the window, the objects and the lights."""
        pts = []
        cam = self.camera
        pts += [cam.eye, cam.window_origin, cam.window_origin + cam.window_u + cam.window_v]
        for m in self.sphere_o2w + self.leaf_o2w:
            r = np.abs(m[:3, :3]).sum(axis=1)
            pts += [m[:3, 3] - r, m[:3, 3] + r]
        for c, hu, hv in zip(self.plane_center, self.plane_hu, self.plane_hv):
            pts += [c - hu - hv, c + hu + hv, c + hu - hv, c - hu + hv]
        pts += [l.position for l in self.lights if l.position is not None]
        pts = np.array(pts, dtype=float)
        return float(np.linalg.norm(pts.max(axis=0) - pts.min(axis=0)))


# ---------------------------------------------------------------- transforms

def gf_to_numpy(m) -> np.ndarray:
    """A Gf matrix (row vectors) as a NumPy matrix acting on column vectors."""
    return np.array([[m[i][j] for j in range(4)] for i in range(4)], dtype=float).T


def local_transform(prim) -> tuple[np.ndarray, bool]:
    """The prim's own xformOp stack; also whether it resets the parents' stack."""
    m = np.eye(4)
    reset = False
    attr = prim.GetAttribute("xformOpOrder")
    order = attr.Get() if attr and attr.HasValue() else None
    for name in order or []:
        if name == "!resetXformStack!":
            m, reset = np.eye(4), True
            continue
        inverse = name.startswith("!invert!")
        op_attr = prim.GetAttribute(name[len("!invert!"):] if inverse else name)
        op = UsdGeom.XformOp(op_attr, inverse)
        m = m @ gf_to_numpy(op.GetOpTransform(TIME))
    return m, reset


def world_transform(prim, cache: dict) -> np.ndarray:
    path = prim.GetPath()
    if path in cache:
        return cache[path]
    if prim.IsPseudoRoot():
        m = np.eye(4)
    else:
        local, reset = local_transform(prim)
        m = local if reset else world_transform(prim.GetParent(), cache) @ local
    cache[path] = m
    return m


# ---------------------------------------------------------------- values

def get(prim, name, default=None):
    attr = prim.GetAttribute(name)
    if attr and attr.HasValue():
        value = attr.Get(TIME)
        if value is not None:
            return value
    return default


def vec(value) -> tuple:
    return tuple(float(x) for x in value)


def srgb_to_linear(c: np.ndarray) -> np.ndarray:
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4)


# ---------------------------------------------------------------- textures

def read_st_matrix(shader_prim) -> np.ndarray:
    """(s, t) = scale, then rotation (degrees), then translation of (u, v)."""
    m = np.array([[1.0, 0, 0], [0, 1.0, 0]])
    attr = shader_prim.GetAttribute("inputs:st")
    if not attr:
        return m
    for target in attr.GetConnections():
        src = shader_prim.GetStage().GetPrimAtPath(target.GetPrimPath())
        if get(src, "info:id") != "UsdTransform2d":
            continue      # a primvar reader: the coordinates are the surface's (u, v)
        sx, sy = vec(get(src, "inputs:scale", (1, 1)))
        angle = math.radians(float(get(src, "inputs:rotation", 0.0)))
        tx, ty = vec(get(src, "inputs:translation", (0, 0)))
        c, s = math.cos(angle), math.sin(angle)
        m = np.array([[c * sx, -s * sy, tx], [s * sx, c * sy, ty]])
    return m


FILE_WRAPS = {"periodic": "repeat", "mirror": "mirror", "clamp": "clamp", "black": "black"}


def read_image(path: str, color_space: str):
    """Linear RGBA texels (rows from the top) and the file's own wrap modes."""
    import OpenImageIO as oiio
    buf = oiio.ImageBuf(path)
    spec = buf.spec()
    if buf.has_error or spec.width == 0:
        raise ValueError(f"{path}: cannot read texture: {buf.geterror()}")
    pixels = np.asarray(buf.get_pixels(oiio.FLOAT), dtype=float).reshape(
        spec.height, spec.width, spec.nchannels)
    integer = spec.format.basetype in (oiio.UINT8, oiio.UINT16)
    rgba = np.ones((spec.height, spec.width, 4))
    if spec.nchannels <= 2:
        rgba[..., :3] = pixels[..., :1]
        if spec.nchannels == 2:
            rgba[..., 3] = pixels[..., 1]
    else:
        rgba[..., :3] = pixels[..., :3]
        if spec.nchannels >= 4:
            rgba[..., 3] = pixels[..., 3]
    if color_space == "sRGB" or (color_space == "auto" and integer):
        rgba[..., :3] = srgb_to_linear(rgba[..., :3])
    modes = str(spec.getattribute("wrapmodes") or "black,black").split(",")
    modes = [FILE_WRAPS.get(m, "black") for m in (modes + modes)[:2]]
    return rgba, modes


def read_texture(shader_prim, scene: Scene) -> int:
    name = str(shader_prim.GetPath())
    for i, tex in enumerate(scene.textures):
        if tex.name == name:
            return i
    shader_id = get(shader_prim, "info:id", "")
    st_matrix = read_st_matrix(shader_prim)
    if shader_id == "UsdUVTexture":
        asset = get(shader_prim, "inputs:file")
        path = asset.resolvedPath if asset is not None else ""
        if not path:
            raise ValueError(f"{name}.inputs:file: missing or unresolved texture file")
        texels, file_wraps = read_image(path, str(get(shader_prim, "inputs:sourceColorSpace", "auto")))
        wrap = tuple(str(get(shader_prim, f"inputs:wrap{axis}", "useMetadata")) for axis in "ST")
        # useMetadata: the file's wrap modes, else black (PNG files carry none)
        wrap = tuple(fw if w == "useMetadata" else w for w, fw in zip(wrap, file_wraps))
        sat = np.zeros((texels.shape[0] + 1, texels.shape[1] + 1, 4))
        sat[1:, 1:] = texels.cumsum(axis=0).cumsum(axis=1)
        tex = Texture(name, "image", st_matrix, wrap, str(get(shader_prim, "inputs:filter", "area")),
                      scale=np.array(vec(get(shader_prim, "inputs:scale", (1, 1, 1, 1)))),
                      bias=np.array(vec(get(shader_prim, "inputs:bias", (0, 0, 0, 0)))),
                      texels=texels, sat=sat)
    elif shader_id in PROCEDURAL_DEFAULTS:
        params = {}
        for key, default in PROCEDURAL_DEFAULTS[shader_id].items():
            value = get(shader_prim, f"inputs:{key}", default)
            params[key] = vec(value) if isinstance(default, tuple) else type(default)(value)
        tex = Texture(name, shader_id.split(":")[1], st_matrix, params=params)
    else:
        raise ValueError(f"{name}: unknown texture shader {shader_id!r}")
    scene.textures.append(tex)
    return len(scene.textures) - 1


def connected_texture(attr, scene: Scene):
    """(texture index, channel) when the attribute is connected to a texture output."""
    if not attr:
        return None
    for target in attr.GetConnections():
        shader = attr.GetPrim().GetStage().GetPrimAtPath(target.GetPrimPath())
        channel = target.name.split(":")[-1]          # outputs:rgb -> rgb
        return read_texture(shader, scene), channel
    return None


# ---------------------------------------------------------------- materials

def read_material(mat_prim, scene: Scene, cache: dict, display_color=None) -> int:
    key = str(mat_prim.GetPath()) if mat_prim else f"<default>{display_color}"
    if key in cache:
        return cache[key]
    if not mat_prim:
        m = Material("<default>")
        if display_color is not None:
            m.diffuse = tuple(max(0.0, c) for c in display_color)
    elif has_api(mat_prim, "WhittedMaterialAPI"):
        fb = MATERIAL_FALLBACK
        m = Material(key)
        m.diffuse = vec(get(mat_prim, "whitted:diffuseColor", fb["diffuse"]))
        for attr, field_name in [("ka", "ka"), ("kd", "kd"), ("ks", "ks"), ("specularExponent", "n"),
                                 ("kr", "kr"), ("kt", "kt"), ("ior", "ior")]:
            setattr(m, field_name, float(get(mat_prim, f"whitted:{attr}", fb[field_name])))
        m.fresnel = str(get(mat_prim, "whitted:fresnel", "none"))
        for slot, attr in [("diffuse", "whitted:diffuseColor"), ("ks", "whitted:ks"),
                           ("kr", "whitted:kr")]:
            tex = connected_texture(mat_prim.GetAttribute(attr), scene)
            if tex is not None:
                m.textures[slot] = tex
    else:
        m = preview_surface_material(mat_prim, scene, key)
    scene.materials.append(m)
    cache[key] = len(scene.materials) - 1
    return cache[key]


def preview_surface_material(mat_prim, scene: Scene, key: str) -> Material:
    """UsdPreviewSurface mapped to the nearest Whitted material (scene-format.md table)."""
    m = Material(key)
    source = UsdShade.Material(mat_prim).ComputeSurfaceSource()
    shader = source[0] if source else None
    if not shader or shader.GetIdAttr().Get() != "UsdPreviewSurface":
        scene.warnings.append(f"{key}: material of an unknown kind, fallback used")
        return m
    sp = shader.GetPrim()
    clamp = lambda x: min(1.0, max(0.0, float(x)))
    metallic = clamp(get(sp, "inputs:metallic", 0.0))
    roughness = clamp(get(sp, "inputs:roughness", 0.5))
    opacity = clamp(get(sp, "inputs:opacity", 1.0))
    m.diffuse = vec(get(sp, "inputs:diffuseColor", (0.18, 0.18, 0.18)))
    m.ka = 0.1
    m.kd = (1 - metallic) * opacity
    m.ks = 0.5 * (1 - roughness)
    m.n = 10000.0 if roughness == 0 else min(10000.0, max(1.0, 2 / roughness ** 4 - 2))
    m.kr = metallic * (1 - roughness)
    m.kt = (1 - opacity) * (1 - m.kr)
    m.ior = float(get(sp, "inputs:ior", 1.5))
    m.fresnel = "schlick" if m.kt > 0 else "none"
    tex = connected_texture(sp.GetAttribute("inputs:diffuseColor"), scene)
    if tex is not None:
        m.textures["diffuse"] = tex
    return m


def has_api(prim, name) -> bool:
    """Whether an API schema is applied (also when USD does not know the schema)."""
    return name in prim.GetPrimTypeInfo().GetAppliedAPISchemas()


def bound_material(prim):
    mat, _ = UsdShade.MaterialBindingAPI(prim).ComputeBoundMaterial()
    return mat.GetPrim() if mat else None


def direct_binding(prim):
    rel = prim.GetRelationship("material:binding")
    if rel and rel.GetTargets():
        target = prim.GetStage().GetPrimAtPath(rel.GetTargets()[0])
        if target and target.IsA(UsdShade.Material):
            return target
    return None


def gprim_material(prim, scene, cache) -> int:
    mat = bound_material(prim)
    display = None
    if mat is None:
        dc = get(prim, "primvars:displayColor")
        if dc is not None and len(dc):
            display = vec(dc[0])
    return read_material(mat, scene, cache, display)


# ---------------------------------------------------------------- prims

def is_visible(prim) -> bool:
    p = prim
    while p and not p.IsPseudoRoot():
        if get(p, "visibility", "inherited") == "invisible":
            return False
        p = p.GetParent()
    return get(prim, "purpose", "default") not in ("guide", "proxy")


def sphere_matrix(prim, xcache) -> np.ndarray:
    r = float(get(prim, "radius", 1.0))
    return world_transform(prim, xcache) @ np.diag([r, r, r, 1.0])


def add_plane(prim, scene, xcache, mcache):
    width, length = float(get(prim, "width", 2.0)), float(get(prim, "length", 2.0))
    axis = str(get(prim, "axis", "Z"))
    e = np.eye(3)
    w_axis, l_axis, n_axis = {"Z": (0, 1, 2), "Y": (0, 2, 1), "X": (2, 1, 0)}[axis]
    normal = e[n_axis] * (-1.0 if get(prim, "orientation", "rightHanded") == "leftHanded" else 1.0)
    m = world_transform(prim, xcache)
    lin = m[:3, :3]
    n_world = np.linalg.inv(lin).T @ normal
    scene.plane_center.append(m[:3, 3].copy())
    scene.plane_hu.append(lin @ (e[w_axis] * width / 2))
    scene.plane_hv.append(lin @ (e[l_axis] * length / 2))
    scene.plane_normal.append(n_world / np.linalg.norm(n_world))
    scene.plane_mat.append(gprim_material(prim, scene, mcache))
    scene.plane_prim.append(str(prim.GetPath()))


def add_csg(prim, scene, xcache, mcache):
    leaves = []

    def build(node, override):
        own = direct_binding(node) if node.GetTypeName() == "CsgBoolean" else None
        override = own or override       # the nearest CsgBoolean binding wins
        if node.GetTypeName() == "Sphere":
            scene.leaf_o2w.append(sphere_matrix(node, xcache))
            mat = read_material(override, scene, mcache) if override is not None \
                else gprim_material(node, scene, mcache)
            scene.leaf_mat.append(mat)
            scene.leaf_prim.append(str(node.GetPath()))
            leaves.append(len(scene.leaf_prim) - 1)
            return ("leaf", len(scene.leaf_prim) - 1)
        if node.GetTypeName() != "CsgBoolean":
            raise ValueError(f"{node.GetPath()}: a CSG operand must be a Sphere or a CsgBoolean")
        op = str(get(node, "whitted:operation", "union"))
        kids = [build(c, override) for c in node.GetFilteredChildren(Usd.TraverseInstanceProxies())
                if c.GetTypeName() in ("Sphere", "CsgBoolean") and is_visible(c)]
        if not kids:
            raise ValueError(f"{node.GetPath()}: CsgBoolean without operands")
        return (op, kids)

    tree = build(prim, None)
    scene.solids.append(CsgSolid(str(prim.GetPath()), tree, leaves))


def add_light(prim, scene, xcache):
    m = world_transform(prim, xcache)
    color = np.array(vec(get(prim, "inputs:color", (1, 1, 1))))
    intensity = float(get(prim, "inputs:intensity", 1.0))
    exposure = float(get(prim, "inputs:exposure", 0.0))
    color = color * intensity * 2.0 ** exposure
    if get(prim, "inputs:enableColorTemperature", False):
        rgb = UsdLux.BlackbodyTemperatureAsRgb(float(get(prim, "inputs:colorTemperature", 6500)))
        color = color * np.array(vec(rgb))
    if prim.GetTypeName() == "SphereLight":
        scene.lights.append(Light(str(prim.GetPath()), "point", color, position=m[:3, 3].copy()))
    else:
        d = m[:3, :3] @ np.array([0.0, 0.0, 1.0])     # shines along -Z: +Z is towards it
        scene.lights.append(Light(str(prim.GetPath()), "distant", color,
                                  direction=d / np.linalg.norm(d)))


def read_camera(prim, s: Settings, xcache) -> Camera:
    cam = UsdGeom.Camera(prim)
    m = world_transform(prim, xcache)
    tenth = 0.1                                   # lens and film are in tenths of a unit
    f = float(cam.GetFocalLengthAttr().Get(TIME)) * tenth
    w = float(cam.GetHorizontalApertureAttr().Get(TIME)) * tenth
    h = float(cam.GetVerticalApertureAttr().Get(TIME)) * tenth
    ox = float(cam.GetHorizontalApertureOffsetAttr().Get(TIME)) * tenth
    oy = float(cam.GetVerticalApertureOffsetAttr().Get(TIME)) * tenth
    aspect = s.width * s.pixel_aspect / s.height
    policy = s.conform
    if policy == "expandAperture":
        policy = "adjustApertureWidth" if aspect > w / h else "adjustApertureHeight"
    elif policy == "cropAperture":
        policy = "adjustApertureHeight" if aspect > w / h else "adjustApertureWidth"
    if policy == "adjustApertureWidth":
        w = h * aspect
    else:
        h = w / aspect
    ortho = str(cam.GetProjectionAttr().Get(TIME)) == "orthographic"
    z = 0.0 if ortho else -f

    def point(x, y):
        return (m @ np.array([x, y, z, 1.0]))[:3]

    top_left = point(ox - w / 2, oy + h / 2)
    window_u = point(ox + w / 2, oy + h / 2) - top_left
    window_v = point(ox - w / 2, oy - h / 2) - top_left
    eye = m[:3, 3].copy()
    forward = m[:3, :3] @ np.array([0.0, 0.0, -1.0])
    return Camera(str(prim.GetPath()), "orthographic" if ortho else "perspective", eye,
                  forward / np.linalg.norm(forward), top_left, window_u, window_v)


def default_camera(scene: Scene, s: Settings) -> Camera:
    """No Camera prim: 40 degrees vertical field of view framing the bounding sphere."""
    pts = [c for c in scene.plane_center] + [m[:3, 3] for m in scene.sphere_o2w + scene.leaf_o2w]
    pts = np.array(pts or [np.zeros(3)])
    center = (pts.max(0) + pts.min(0)) / 2
    radius = max(1e-6, float(np.linalg.norm(pts.max(0) - pts.min(0))) / 2 + 1.0)
    dist = radius / math.sin(math.radians(20))
    eye = center + np.array([0, 0, dist])
    h = 2 * math.tan(math.radians(20))
    w = h * s.width / s.height
    top_left = eye + np.array([-w / 2, h / 2, -1.0])
    return Camera("", "perspective", eye, np.array([0, 0, -1.0]), top_left,
                  np.array([w, 0, 0]), np.array([0, -h, 0]))


def read_settings(stage) -> tuple[Settings, object]:
    s = Settings()
    path = stage.GetMetadata("renderSettingsPrimPath")
    rs = stage.GetPrimAtPath(path) if path else None
    if not rs:
        found = [p for p in stage.Traverse() if p.GetTypeName() == "RenderSettings"]
        rs = found[0] if found else None
    camera_prim = None
    if rs:
        res = get(rs, "resolution")
        if res is not None:
            s.width, s.height = int(res[0]), int(res[1])
        s.pixel_aspect = float(get(rs, "pixelAspectRatio", 1.0))
        s.conform = str(get(rs, "aspectRatioConformPolicy", "expandAperture"))
    if rs and has_api(rs, "WhittedRenderSettingsAPI"):
        s.max_depth = int(get(rs, "whitted:maxDepth", 5))
        s.spp = int(get(rs, "whitted:samplesPerPixel", 1))
        s.seed = int(get(rs, "whitted:seed", 0))
        s.background = vec(get(rs, "whitted:backgroundColor", (0, 0, 0)))
        s.ambient = vec(get(rs, "whitted:ambientLight", (1, 1, 1)))
        s.shadow_rule = str(get(rs, "whitted:shadowRule", "opaque"))
    if rs:
        rel = rs.GetRelationship("camera")
        if rel and rel.GetTargets():
            camera_prim = stage.GetPrimAtPath(rel.GetTargets()[0])
    return s, camera_prim


def select_variants(stage, variants: dict):
    stage.SetEditTarget(stage.GetSessionLayer())
    for _ in range(8):                  # a selection may bring in new variant sets
        changed = False
        for prim in stage.Traverse(Usd.TraverseInstanceProxies(Usd.PrimAllPrimsPredicate)):
            sets = prim.GetVariantSets()
            for set_name, choice in variants.items():
                if sets.HasVariantSet(set_name) and sets.GetVariantSet(set_name).GetVariantSelection() != choice:
                    sets.GetVariantSet(set_name).SetVariantSelection(choice)
                    changed = True
        if not changed:
            return


def variant_names(scene_path, set_name: str) -> list[str]:
    stage = Usd.Stage.Open(str(scene_path))
    for prim in stage.Traverse():
        sets = prim.GetVariantSets()
        if sets.HasVariantSet(set_name):
            return list(sets.GetVariantSet(set_name).GetVariantNames())
    raise ValueError(f"{scene_path}: no variant set {set_name!r}")


def load_scene(path, variants: dict | None = None, overrides: dict | None = None) -> Scene:
    """Read a USD scene; `overrides` are the assignment's render settings."""
    stage = Usd.Stage.Open(str(path))
    if variants:
        select_variants(stage, variants)
    settings, camera_prim = read_settings(stage)
    for key, value in (overrides or {}).items():
        key = {"depth": "max_depth"}.get(key, key)
        if value not in (None, "") or key == "texture_filter":
            setattr(settings, key, value)
    scene = Scene(Path(path).stem, str(Path(path).resolve()), settings)
    xcache, mcache = {}, {}
    cameras = []
    it = iter(Usd.PrimRange(stage.GetPseudoRoot(), Usd.TraverseInstanceProxies()))
    for prim in it:
        kind = prim.GetTypeName()
        if kind == "Camera":
            cameras.append(prim)
        elif kind in ("SphereLight", "DistantLight"):
            add_light(prim, scene, xcache)
        elif kind in ("Sphere", "Plane", "CsgBoolean"):
            if not is_visible(prim):
                it.PruneChildren()
                continue
            if kind == "Sphere":
                scene.sphere_o2w.append(sphere_matrix(prim, xcache))
                scene.sphere_mat.append(gprim_material(prim, scene, mcache))
                scene.sphere_prim.append(str(prim.GetPath()))
            elif kind == "Plane":
                add_plane(prim, scene, xcache, mcache)
            else:
                add_csg(prim, scene, xcache, mcache)
                it.PruneChildren()
        elif kind in ("Mesh", "Cube", "Cylinder", "Cone", "Capsule") or kind.endswith("Light"):
            scene.warnings.append(f"{prim.GetPath()}: {kind} is not supported, skipped")
    if camera_prim is None and cameras:
        camera_prim = cameras[0]
    scene.camera = read_camera(camera_prim, settings, xcache) if camera_prim else \
        default_camera(scene, settings)
    return scene
