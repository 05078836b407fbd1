"""The flat scene IR: the contract between the compiler and the tracer.

A :class:`SceneIR` is plain NumPy arrays and standard-library values. It is
written by :mod:`whitted.compiler` from a USD stage and read by :mod:`whitted.tracer`, which
never sees USD. ``save`` and ``load`` move it through a single ``.npz`` file
(no pickles). The format is documented in ``docs/ir.md``; any change to the
arrays or their meaning bumps :data:`IR_VERSION`.

Conventions
-----------
* World space, right-handed, in scene units. Points and directions are rows:
  an ``(N, 3)`` array holds N points. Matrices act on column vectors:
  ``p_world = M @ [x, y, z, 1]``.
* Colours are linear RGB (no transfer function), float64.
* A table is present only when the scene has at least one item of its kind:
  a scene without planes has ``planes is None`` and no ``planes.*`` arrays.
* Every primitive and light carries ``prim``: an index into
  :attr:`SceneIR.prim_paths`, the USD path it came from, for diagnostics and
  traces.
"""

from __future__ import annotations

import dataclasses
import json
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .files import atomic_path

IR_VERSION = 1
"""Version of the array layout. Loading a file of another version fails."""

FRESNEL_MODES = ("none", "schlick")
SHADOW_RULES = ("opaque", "transmissive")
PROJECTIONS = ("perspective", "orthographic")
LIGHT_POINT = 0
LIGHT_DISTANT = 1


class IRError(ValueError):
    """An IR file or object that does not follow the format."""


@dataclass(frozen=True)
class Camera:
    """Eye and view-plane window in world space.

    The window is the rectangle through which primary rays pass. The centre of
    pixel ``(i, j)`` (column ``i`` from the left, row ``j`` from the top) is::

        window_origin + (i + 0.5) / width * window_u + (j + 0.5) / height * window_v

    Perspective rays start at ``eye`` and pass through that point; orthographic
    rays start at that point and travel along ``forward``.
    """

    projection: str
    eye: np.ndarray  # (3,)
    forward: np.ndarray  # (3,) unit, the viewing direction
    up: np.ndarray  # (3,) unit, the camera's up axis
    window_origin: np.ndarray  # (3,) top-left corner of the window
    window_u: np.ndarray  # (3,) full width of the window, left to right
    window_v: np.ndarray  # (3,) full height of the window, top to bottom
    prim: str = ""  # USD path of the camera, "" for the default camera

    def conformed(self, aspect: float) -> "Camera":
        """This camera with its window expanded (about its centre) to width/height ``aspect``.

        The same rule as USD's ``expandAperture``: the window grows in one
        direction until it has the new aspect ratio, so nothing is cropped.
        """
        width = float(np.linalg.norm(self.window_u))
        height = float(np.linalg.norm(self.window_v))
        if abs(width / height - aspect) <= 1e-12 * aspect:
            return self
        u, v = self.window_u, self.window_v
        if aspect > width / height:
            u = u * (height * aspect / width)
        else:
            v = v * (width / aspect / height)
        center = self.window_origin + 0.5 * (self.window_u + self.window_v)
        return dataclasses.replace(self, window_origin=center - 0.5 * (u + v), window_u=u, window_v=v)


def look_at_camera(
    eye, target, up=(0.0, 1.0, 0.0), vertical_fov_deg: float = 40.0, aspect: float = 4 / 3, distance: float = 1.0
) -> Camera:
    """A perspective camera at ``eye`` looking at ``target``, without USD.

    The view plane sits ``distance`` in front of the eye and spans the
    vertical field of view ``vertical_fov_deg`` (degrees) at width/height
    ``aspect``.
    """
    eye = np.asarray(eye, dtype=np.float64)
    forward = np.asarray(target, dtype=np.float64) - eye
    forward /= np.linalg.norm(forward)
    right = np.cross(forward, np.asarray(up, dtype=np.float64))
    right /= np.linalg.norm(right)
    true_up = np.cross(right, forward)
    half_h = distance * np.tan(np.radians(vertical_fov_deg) / 2)
    half_w = half_h * aspect
    center = eye + distance * forward
    return Camera(
        projection="perspective",
        eye=eye,
        forward=forward,
        up=true_up,
        window_origin=center - half_w * right + half_h * true_up,
        window_u=2 * half_w * right,
        window_v=-2 * half_h * true_up,
    )


@dataclass(frozen=True)
class Settings:
    """Render settings, all overridable from the command line."""

    width: int = 640
    height: int = 480
    max_depth: int = 5  # 1 = primary rays only; depth d allows d - 1 bounces
    samples_per_pixel: int = 1
    seed: int = 0
    background: tuple[float, float, float] = (0.0, 0.0, 0.0)  # linear RGB
    ambient: tuple[float, float, float] = (1.0, 1.0, 1.0)  # Ia, linear RGB
    shadow_rule: str = "opaque"
    texture_filter: str = ""  # "" = each texture's own filter; or one of TEXTURE_FILTERS for all

    def replace(self, **changes) -> "Settings":
        """A copy with the given fields changed (``None`` values are ignored)."""
        return dataclasses.replace(self, **{k: v for k, v in changes.items() if v is not None})


@dataclass(frozen=True)
class Materials:
    """The material table; primitives refer to rows by index."""

    names: tuple[str, ...]  # USD path of the material, or "<default>"
    diffuse_color: np.ndarray  # (M, 3) Od
    ka: np.ndarray  # (M,)
    kd: np.ndarray  # (M,)
    ks: np.ndarray  # (M,)
    specular_exponent: np.ndarray  # (M,) Phong n
    kr: np.ndarray  # (M,)
    kt: np.ndarray  # (M,)
    ior: np.ndarray  # (M,)
    fresnel: np.ndarray  # (M,) int8, index into FRESNEL_MODES


@dataclass(frozen=True)
class Lights:
    """Point and distant lights. ``color`` is the intensity Il (linear RGB)."""

    kind: np.ndarray  # (L,) int8, LIGHT_POINT or LIGHT_DISTANT
    position: np.ndarray  # (L, 3) point lights: the centre; distant: unused (0)
    direction: np.ndarray  # (L, 3) distant lights: unit vector towards the light
    color: np.ndarray  # (L, 3)
    radius: np.ndarray  # (L,) sphere-light radius, kept for soft shadows
    prim: np.ndarray  # (L,) int32


@dataclass(frozen=True)
class Spheres:
    """Spheres whose transform is a similarity: a world centre and radius."""

    center: np.ndarray  # (N, 3)
    radius: np.ndarray  # (N,)
    material: np.ndarray  # (N,) int32
    prim: np.ndarray  # (N,) int32


@dataclass(frozen=True)
class Ellipsoids:
    """Spheres under a general affine transform, as the unit sphere's image.

    ``object_to_world`` maps the unit sphere at the origin (the USD radius is
    folded in) to world space; ``world_to_object`` is its inverse.
    """

    object_to_world: np.ndarray  # (N, 4, 4)
    world_to_object: np.ndarray  # (N, 4, 4)
    material: np.ndarray  # (N,) int32
    prim: np.ndarray  # (N,) int32


@dataclass(frozen=True)
class Planes:
    """Bounded planes: parallelograms ``center + a*half_u + b*half_v``, |a|, |b| <= 1.

    ``normal`` is the unit outward normal (USD's +axis, through the inverse
    transpose, flipped for a left-handed orientation); refraction uses it to
    tell entering from exiting.
    """

    center: np.ndarray  # (N, 3)
    half_u: np.ndarray  # (N, 3)
    half_v: np.ndarray  # (N, 3)
    normal: np.ndarray  # (N, 3)
    material: np.ndarray  # (N,) int32
    prim: np.ndarray  # (N,) int32


CSG_LEAF, CSG_UNION, CSG_INTERSECTION, CSG_DIFFERENCE = range(4)
CSG_OPERATIONS = ("leaf", "union", "intersection", "difference")


@dataclass(frozen=True)
class Csg:
    """CSG solids: Boolean trees over unit spheres under affine maps (spheres, ellipsoids).

    Nodes are stored in post-order, all solids in one table: a node is a leaf
    (``node_leaf`` >= 0) or a binary operation on ``node_left`` and
    ``node_right`` (``node_op``: CSG_UNION, CSG_INTERSECTION, CSG_DIFFERENCE,
    left minus right). Solid ``i`` is the tree rooted at ``root[i]``, whose
    nodes are ``first_node[i] .. root[i]``. Leaves carry their own material
    (the operand's, or the CSG prim's when it has a binding) and prim.
    """

    node_op: np.ndarray  # (K,) int8
    node_left: np.ndarray  # (K,) int32, -1 for leaves
    node_right: np.ndarray  # (K,) int32, -1 for leaves
    node_leaf: np.ndarray  # (K,) int32, -1 for operations
    leaf_object_to_world: np.ndarray  # (L, 4, 4) unit sphere -> world
    leaf_world_to_object: np.ndarray  # (L, 4, 4)
    leaf_material: np.ndarray  # (L,) int32
    leaf_prim: np.ndarray  # (L,) int32
    first_node: np.ndarray  # (C,) int32
    root: np.ndarray  # (C,) int32
    prim: np.ndarray  # (C,) int32, the CsgBoolean prim of each solid

    @property
    def material(self) -> np.ndarray:
        """Materials the solids use (for the IR's accounting)."""
        return self.leaf_material


TEXTURE_KINDS = ("image", "checker", "stripes", "bricks", "noise")
WRAP_MODES = ("repeat", "mirror", "clamp", "black")
TEXTURE_FILTERS = ("nearest", "bilinear", "area")
TEXTURE_SPACES = ("st", "object", "world")
TEXTURE_SLOTS = ("diffuse", "ks", "kr")
TEXTURE_CHANNELS = ("r", "g", "b", "a", "rgb")
TEXTURE_PARAMS = 16


@dataclass(frozen=True)
class Textures:
    """Textures, image or procedural, as pure functions of texture coordinates (s, t).

    ``st = st_transform @ [u, v, 1]`` maps the surface's (u, v) to (s, t)
    (UsdTransform2d: scale, then rotation, then translation). Image texels are
    linear RGBA float32 (sRGB sources are decoded once, by the compiler),
    rows from the top of the image; texture ``i`` is
    ``texels[image_offset[i] : image_offset[i] + h * w].reshape(h, w, 4)``
    with ``(h, w) = image_shape[i]`` (0 x 0 for procedurals). ``params``
    holds each kind's parameters, in the layout of ``docs/scene-format.md``.
    ``scale`` and ``bias`` (RGBA) apply to the result: ``value * scale + bias``.
    """

    kind: np.ndarray  # (T,) int8, index into TEXTURE_KINDS
    st_transform: np.ndarray  # (T, 2, 3)
    wrap: np.ndarray  # (T, 2) int8, index into WRAP_MODES (s, t)
    filter: np.ndarray  # (T,) int8, index into TEXTURE_FILTERS
    space: np.ndarray  # (T,) int8, index into TEXTURE_SPACES
    params: np.ndarray  # (T, TEXTURE_PARAMS)
    scale: np.ndarray  # (T, 4)
    bias: np.ndarray  # (T, 4)
    image_offset: np.ndarray  # (T,) int64, in texels
    image_shape: np.ndarray  # (T, 2) int32, (height, width)
    texels: np.ndarray  # (X, 4) float32, all images
    names: tuple[str, ...] = ()  # USD path of each texture shader


@dataclass(frozen=True)
class MaterialTextures:
    """Which texture feeds which material coefficient (slot), and from which channel."""

    material: np.ndarray  # (B,) int32
    slot: np.ndarray  # (B,) int8, index into TEXTURE_SLOTS
    texture: np.ndarray  # (B,) int32
    channel: np.ndarray  # (B,) int8, index into TEXTURE_CHANNELS


PRIMITIVE_KINDS = ("spheres", "ellipsoids", "planes", "csg")


def primitive_count(table) -> int:
    """How many traced primitives a table holds (a CSG solid counts once)."""
    return len(table.root) if isinstance(table, Csg) else len(table.material)
_TABLES = {
    "camera": Camera,
    "materials": Materials,
    "lights": Lights,
    "spheres": Spheres,
    "ellipsoids": Ellipsoids,
    "planes": Planes,
    "csg": Csg,
    "textures": Textures,
    "material_textures": MaterialTextures,
}


@dataclass(frozen=True)
class SceneIR:
    """A whole compiled scene. Build with :func:`make_scene` to get validation."""

    camera: Camera
    settings: Settings
    materials: Materials
    lights: Lights | None = None
    spheres: Spheres | None = None
    ellipsoids: Ellipsoids | None = None
    planes: Planes | None = None
    csg: Csg | None = None
    textures: Textures | None = None
    material_textures: MaterialTextures | None = None
    prim_paths: tuple[str, ...] = ()
    source: str = ""
    warnings: tuple[str, ...] = ()
    version: int = IR_VERSION

    @property
    def features(self) -> tuple[str, ...]:
        """The features the scene uses; the tracer does work only for these."""
        found = [kind for kind in PRIMITIVE_KINDS if getattr(self, kind) is not None]
        used = self.used_materials()
        if self.lights is not None:
            found.append("shadows")
            kinds = set(self.lights.kind.tolist())
            if LIGHT_POINT in kinds:
                found.append("point_lights")
            if LIGHT_DISTANT in kinds:
                found.append("distant_lights")
        if self.settings.max_depth > 1:
            # Transmissive materials reflect too: Fresnel and total internal
            # reflection send part of kt into the reflected ray.
            textured_kr = self.material_textures is not None and np.any(
                np.isin(self.material_textures.material[self.material_textures.slot == TEXTURE_SLOTS.index("kr")], used)
            )
            if np.any(self.materials.kr[used] > 0) or np.any(self.materials.kt[used] > 0) or textured_kr:
                found.append("reflection")
            if np.any(self.materials.kt[used] > 0):
                found.append("refraction")
        if np.any(self.materials.fresnel[used] == FRESNEL_MODES.index("schlick")):
            found.append("fresnel_schlick")
        if self.material_textures is not None and np.any(np.isin(self.material_textures.material, used)):
            found.append("textures")
        return tuple(found)

    def used_materials(self) -> np.ndarray:
        """Indices of the materials that at least one primitive refers to."""
        refs = [getattr(self, kind).material for kind in PRIMITIVE_KINDS if getattr(self, kind) is not None]
        if not refs:
            return np.zeros(0, dtype=np.int32)
        return np.unique(np.concatenate(refs))

    def primitive_count(self) -> int:
        return sum(primitive_count(getattr(self, k)) for k in PRIMITIVE_KINDS if getattr(self, k) is not None)

    def with_settings(self, **changes) -> "SceneIR":
        """A copy with render settings overridden; ``None`` values keep the scene's.

        Giving only ``width`` or only ``height`` keeps the scene's aspect ratio;
        giving both with another aspect ratio expands the view-plane window
        (:meth:`Camera.conformed`), so the image is never stretched.
        """
        s = self.settings
        width, height = changes.get("width"), changes.get("height")
        if width is not None and height is None:
            changes["height"] = max(1, round(width * s.height / s.width))
        elif height is not None and width is None:
            changes["width"] = max(1, round(height * s.width / s.height))
        settings = s.replace(**changes)
        validate_settings(settings)
        camera = self.camera
        if (settings.width, settings.height) != (s.width, s.height):
            # The window already holds the scene's pixel aspect ratio; change it by the
            # ratio of the image aspects only, so non-square pixels stay non-square.
            window_aspect = float(np.linalg.norm(camera.window_u) / np.linalg.norm(camera.window_v))
            camera = camera.conformed(window_aspect * (settings.width / settings.height) / (s.width / s.height))
        return dataclasses.replace(self, settings=settings, camera=camera)

    def summary(self) -> str:
        """A few human-readable lines: counts per kind, materials, lights, features."""
        s = self.settings
        lines = [f"scene: {self.source or '<memory>'} (IR version {self.version})"]
        kinds = ", ".join(
            f"{primitive_count(getattr(self, k))} {'csg solids' if k == 'csg' else k}"
            for k in PRIMITIVE_KINDS
            if getattr(self, k) is not None
        )
        lines.append(f"primitives: {kinds or 'none'}")
        lines.append(f"materials: {len(self.materials.names)} ({', '.join(self.materials.names)})")
        if self.lights is None:
            lines.append("lights: none")
        else:
            n_point = int(np.sum(self.lights.kind == LIGHT_POINT))
            n_dist = int(np.sum(self.lights.kind == LIGHT_DISTANT))
            lines.append(f"lights: {n_point} point, {n_dist} distant")
        if self.textures is not None:
            kinds = sorted({TEXTURE_KINDS[k] for k in self.textures.kind.tolist()})
            lines.append(f"textures: {len(self.textures.kind)} ({', '.join(kinds)})")
        lines.append(f"camera: {self.camera.projection} {self.camera.prim or '<default camera>'}")
        lines.append(
            f"settings: {s.width}x{s.height}, depth {s.max_depth}, {s.samples_per_pixel} spp, "
            f"shadows {s.shadow_rule}, seed {s.seed}"
        )
        lines.append(f"features: {', '.join(self.features) or 'none'}")
        lines.append(f"warnings: {len(self.warnings)}")
        lines.extend(f"  warning: {w}" for w in self.warnings)
        return "\n".join(lines)


# --------------------------------------------------------------------------- validation


def _check_array(name: str, value, shape: tuple, dtype) -> np.ndarray:
    array = np.asarray(value)
    if array.dtype != np.dtype(dtype):
        raise IRError(f"{name}: expected dtype {np.dtype(dtype)}, got {array.dtype}")
    if array.ndim != len(shape) or any(want not in (None, got) for want, got in zip(shape, array.shape)):
        raise IRError(f"{name}: expected shape {shape} (None = any), got {array.shape}")
    if array.dtype.kind == "f" and not np.all(np.isfinite(array)):
        raise IRError(f"{name}: contains NaN or infinite values")
    return array


_FIELD_SPECS: dict[str, dict[str, tuple[tuple, type]]] = {
    "camera": {
        "eye": ((3,), np.float64),
        "forward": ((3,), np.float64),
        "up": ((3,), np.float64),
        "window_origin": ((3,), np.float64),
        "window_u": ((3,), np.float64),
        "window_v": ((3,), np.float64),
    },
    "materials": {
        "diffuse_color": ((None, 3), np.float64),
        **{k: ((None,), np.float64) for k in ("ka", "kd", "ks", "specular_exponent", "kr", "kt", "ior")},
        "fresnel": ((None,), np.int8),
    },
    "lights": {
        "kind": ((None,), np.int8),
        "position": ((None, 3), np.float64),
        "direction": ((None, 3), np.float64),
        "color": ((None, 3), np.float64),
        "radius": ((None,), np.float64),
        "prim": ((None,), np.int32),
    },
    "spheres": {
        "center": ((None, 3), np.float64),
        "radius": ((None,), np.float64),
        "material": ((None,), np.int32),
        "prim": ((None,), np.int32),
    },
    "ellipsoids": {
        "object_to_world": ((None, 4, 4), np.float64),
        "world_to_object": ((None, 4, 4), np.float64),
        "material": ((None,), np.int32),
        "prim": ((None,), np.int32),
    },
    "csg": {
        "node_op": ((None,), np.int8),
        "node_left": ((None,), np.int32),
        "node_right": ((None,), np.int32),
        "node_leaf": ((None,), np.int32),
        "leaf_object_to_world": ((None, 4, 4), np.float64),
        "leaf_world_to_object": ((None, 4, 4), np.float64),
        "leaf_material": ((None,), np.int32),
        "leaf_prim": ((None,), np.int32),
        "first_node": ((None,), np.int32),
        "root": ((None,), np.int32),
        "prim": ((None,), np.int32),
    },
    "textures": {
        "kind": ((None,), np.int8),
        "st_transform": ((None, 2, 3), np.float64),
        "wrap": ((None, 2), np.int8),
        "filter": ((None,), np.int8),
        "space": ((None,), np.int8),
        "params": ((None, TEXTURE_PARAMS), np.float64),
        "scale": ((None, 4), np.float64),
        "bias": ((None, 4), np.float64),
        "image_offset": ((None,), np.int64),
        "image_shape": ((None, 2), np.int32),
        "texels": ((None, 4), np.float32),
    },
    "material_textures": {
        "material": ((None,), np.int32),
        "slot": ((None,), np.int8),
        "texture": ((None,), np.int32),
        "channel": ((None,), np.int8),
    },
    "planes": {
        "center": ((None, 3), np.float64),
        "half_u": ((None, 3), np.float64),
        "half_v": ((None, 3), np.float64),
        "normal": ((None, 3), np.float64),
        "material": ((None,), np.int32),
        "prim": ((None,), np.int32),
    },
}


def validate_settings(s: Settings) -> None:
    """Raise :class:`IRError` naming the first setting that is out of range."""
    if not (isinstance(s.width, int) and isinstance(s.height, int) and s.width > 0 and s.height > 0):
        raise IRError(f"settings: resolution must be positive integers, got {s.width}x{s.height}")
    if s.width * s.height > 16384 * 16384:
        raise IRError(f"settings: resolution {s.width}x{s.height} is larger than 16384x16384")
    if not (isinstance(s.max_depth, int) and 1 <= s.max_depth <= 64):
        raise IRError(f"settings: depth must be an integer from 1 to 64, got {s.max_depth}")
    if not (isinstance(s.samples_per_pixel, int) and 1 <= s.samples_per_pixel <= 4096):
        raise IRError(f"settings: samples per pixel must be an integer from 1 to 4096, got {s.samples_per_pixel}")
    if not (isinstance(s.seed, int) and 0 <= s.seed < 2**63):
        raise IRError(f"settings: seed must be a non-negative integer, got {s.seed}")
    for name in ("background", "ambient"):
        value = getattr(s, name)
        if len(value) != 3 or not all(np.isfinite(v) and v >= 0 for v in value):
            raise IRError(f"settings: {name} must be three finite non-negative numbers, got {value}")
    if s.texture_filter not in ("",) + TEXTURE_FILTERS:
        raise IRError(f"settings: texture filter must be one of {', '.join(TEXTURE_FILTERS)}, got {s.texture_filter!r}")
    if s.shadow_rule not in SHADOW_RULES:
        raise IRError(f"settings: shadow rule must be one of {', '.join(SHADOW_RULES)}, got {s.shadow_rule!r}")


def validate(scene: SceneIR) -> SceneIR:
    """Check shapes, dtypes, finiteness and cross-references; return the scene."""
    if scene.version != IR_VERSION:
        raise IRError(f"IR version {scene.version} is not supported (this whitted reads version {IR_VERSION})")
    if scene.camera.projection not in PROJECTIONS:
        raise IRError(f"camera: projection must be one of {PROJECTIONS}, got {scene.camera.projection!r}")
    validate_settings(scene.settings)
    for table_name, specs in _FIELD_SPECS.items():
        table = getattr(scene, table_name)
        if table is None:
            if table_name in ("camera", "materials"):
                raise IRError(f"{table_name}: required table is missing")
            continue
        groups: dict[str, set] = {}
        for field_name, (shape, dtype) in specs.items():
            array = _check_array(f"{table_name}.{field_name}", getattr(table, field_name), shape, dtype)
            if shape and shape[0] is None:
                # CSG columns come in three groups (node_*, leaf_*, per solid); others in one.
                if table_name == "csg" and field_name.startswith(("node_", "leaf_")):
                    group = field_name.split("_")[0]
                elif table_name == "textures" and field_name == "texels":
                    group = "texels"
                else:
                    group = ""
                groups.setdefault(group, set()).add(array.shape[0])
        for group, lengths in groups.items():
            if len(lengths) > 1:
                raise IRError(f"{table_name}: {group + '_* ' if group else ''}columns have different lengths {sorted(lengths)}")
            if lengths == {0} and group != "texels":
                raise IRError(f"{table_name}: an empty table must be absent (None), not zero-length")
    n_materials = len(scene.materials.names)
    if scene.materials.kd.shape[0] != n_materials:
        raise IRError("materials: names and columns have different lengths")
    m = scene.materials
    if np.any(m.ior <= 0) or np.any(m.kr + m.kt > 1 + 1e-6):
        raise IRError("materials: ior must be > 0 and kr + kt <= 1")
    if np.any((m.fresnel < 0) | (m.fresnel >= len(FRESNEL_MODES))):
        raise IRError("materials: unknown fresnel mode index")
    for kind in PRIMITIVE_KINDS + ("lights",):
        table = getattr(scene, kind)
        if table is None:
            continue
        if kind == "csg":
            _validate_csg(table, len(scene.prim_paths))
        if kind != "lights" and np.any((table.material < 0) | (table.material >= n_materials)):
            raise IRError(f"{kind}.material: index out of range of the {n_materials} materials")
        if np.any((table.prim < 0) | (table.prim >= len(scene.prim_paths))):
            raise IRError(f"{kind}.prim: index out of range of the {len(scene.prim_paths)} prim paths")
    if (scene.textures is None) != (scene.material_textures is None):
        raise IRError("textures and material_textures come together")
    if scene.textures is not None:
        _validate_textures(scene.textures, scene.material_textures, n_materials)
    if scene.spheres is not None and np.any(scene.spheres.radius <= 0):
        raise IRError("spheres.radius: must be > 0")
    if scene.planes is not None:
        area = np.linalg.norm(np.cross(scene.planes.half_u, scene.planes.half_v), axis=1)
        if np.any(area <= 0) or not np.allclose(np.linalg.norm(scene.planes.normal, axis=1), 1):
            raise IRError("planes: half_u and half_v must span a parallelogram, and normals must be unit vectors")
    c = scene.camera
    if np.linalg.norm(np.cross(c.window_u, c.window_v)) <= 0 or np.linalg.norm(c.forward) == 0:
        raise IRError("camera: the view-plane window must have a non-zero width and height")
    return scene


def make_table(name: str, **columns):
    """The IR table ``name`` (``"spheres"``, ``"lights"``, ...) with each column cast to its dtype."""
    specs = _FIELD_SPECS[name]
    arrays = {key: np.asarray(value, dtype=specs[key][1]) if key in specs else value for key, value in columns.items()}
    return _TABLES[name](**arrays)


def make_scene(**fields) -> SceneIR:
    """Build and validate a :class:`SceneIR` (raises :class:`IRError`)."""
    return validate(SceneIR(**fields))


def _validate_textures(t: Textures, bindings: MaterialTextures, n_materials: int) -> None:
    n = len(t.kind)
    checks = [
        (t.kind, TEXTURE_KINDS, "kind"), (t.wrap, WRAP_MODES, "wrap"), (t.filter, TEXTURE_FILTERS, "filter"),
        (t.space, TEXTURE_SPACES, "space"), (bindings.slot, TEXTURE_SLOTS, "slot"), (bindings.channel, TEXTURE_CHANNELS, "channel"),
    ]
    for values, names, label in checks:
        if np.any((values < 0) | (values >= len(names))):
            raise IRError(f"textures: unknown {label} index")
    sizes = t.image_shape.astype(np.int64).prod(axis=1)
    if np.any(t.image_shape < 0) or np.any(t.image_offset < 0) or np.any(t.image_offset + sizes > len(t.texels)):
        raise IRError("textures: image offsets and shapes run past the texels")
    if np.any((t.kind == TEXTURE_KINDS.index("image")) & (sizes == 0)):
        raise IRError("textures: an image texture needs texels")
    if np.any((bindings.texture < 0) | (bindings.texture >= n)) or np.any((bindings.material < 0) | (bindings.material >= n_materials)):
        raise IRError("material_textures: index out of range")


def _validate_csg(csg: Csg, n_prims: int) -> None:
    """Post-order trees: children before parents, indices in range, one tree per solid."""
    k, n_leaves = len(csg.node_op), len(csg.leaf_material)
    index = np.arange(k)
    leaf = csg.node_op == CSG_LEAF
    if np.any((csg.node_op < 0) | (csg.node_op >= len(CSG_OPERATIONS))):
        raise IRError("csg.node_op: unknown operation")
    if np.any(leaf & ((csg.node_leaf < 0) | (csg.node_leaf >= n_leaves))) or np.any(~leaf & (csg.node_leaf != -1)):
        raise IRError("csg.node_leaf: leaves must name a leaf, operations -1")
    for side in (csg.node_left, csg.node_right):
        if np.any(~leaf & ((side < 0) | (side >= index))) or np.any(leaf & (side != -1)):
            raise IRError("csg: operation children must be earlier nodes (post-order); leaves have none")
    if np.any((csg.first_node < 0) | (csg.root < csg.first_node) | (csg.root >= k)):
        raise IRError("csg.root: each solid's nodes must be first_node .. root")
    if np.any((csg.leaf_prim < 0) | (csg.leaf_prim >= n_prims)):
        raise IRError("csg.leaf_prim: index out of range of the prim paths")


# --------------------------------------------------------------------------- files


def save(scene: SceneIR, path: str | os.PathLike) -> Path:
    """Write ``scene`` to ``path`` (``.npz``) atomically; return the path."""
    path = Path(path)
    if path.suffix != ".npz":
        raise IRError(f"{path}: an IR file must end in .npz")
    validate(scene)
    arrays: dict[str, np.ndarray] = {}
    for table_name, specs in _FIELD_SPECS.items():
        table = getattr(scene, table_name)
        if table is None:
            continue
        for field_name in specs:
            arrays[f"{table_name}.{field_name}"] = np.asarray(getattr(table, field_name))
    meta = {
        "format": "whitted-scene-ir",
        "version": scene.version,
        "camera": {"projection": scene.camera.projection, "prim": scene.camera.prim},
        "settings": dataclasses.asdict(scene.settings),
        "material_names": list(scene.materials.names),
        "texture_names": list(scene.textures.names) if scene.textures is not None else [],
        "prim_paths": list(scene.prim_paths),
        "source": scene.source,
        "warnings": list(scene.warnings),
        "features": list(scene.features),
    }
    arrays["meta"] = np.array(json.dumps(meta, sort_keys=True))
    with atomic_path(path) as tmp:
        np.savez_compressed(tmp, **arrays)
    return path


def load(path: str | os.PathLike) -> SceneIR:
    """Read and validate an IR file written by :func:`save`. Never unpickles."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            arrays = {key: data[key] for key in data.files}
    except FileNotFoundError:
        raise IRError(f"{path}: no such file") from None
    except (OSError, ValueError) as exc:
        raise IRError(f"{path}: not a whitted IR file ({exc})") from None
    try:
        meta = json.loads(str(arrays.pop("meta")))
    except (KeyError, json.JSONDecodeError):
        raise IRError(f"{path}: not a whitted IR file (no metadata)") from None
    if not isinstance(meta, dict) or meta.get("format") != "whitted-scene-ir":
        raise IRError(f"{path}: not a whitted IR file")
    if meta.get("version") != IR_VERSION:
        raise IRError(
            f"{path}: IR version {meta.get('version')} is not supported (this whitted reads version {IR_VERSION}); "
            "compile the scene again"
        )
    try:
        return _build_loaded(path, arrays, meta)
    except IRError:
        raise
    except (TypeError, AttributeError, KeyError, ValueError, ZeroDivisionError) as exc:
        raise IRError(f"{path}: not a valid whitted IR file ({type(exc).__name__}: {exc})") from None


def _build_loaded(path: Path, arrays: dict, meta) -> SceneIR:
    if not isinstance(meta, dict):
        raise IRError(f"{path}: not a whitted IR file (metadata is not an object)")
    tables: dict[str, object] = {}
    for table_name, cls in _TABLES.items():
        columns = {key.split(".", 1)[1]: value for key, value in arrays.items() if key.startswith(table_name + ".")}
        if not columns:
            tables[table_name] = None
            continue
        missing = set(_FIELD_SPECS[table_name]) - set(columns)
        if missing:
            raise IRError(f"{path}: table {table_name} lacks {', '.join(sorted(missing))}")
        if table_name == "camera":
            columns.update(meta["camera"])
        if table_name == "materials":
            columns["names"] = tuple(meta["material_names"])
        if table_name == "textures":
            columns["names"] = tuple(meta.get("texture_names", ()))
        tables[table_name] = cls(**columns)
    settings = meta["settings"]
    settings["background"] = tuple(settings["background"])
    settings["ambient"] = tuple(settings["ambient"])
    scene = SceneIR(
        settings=Settings(**settings),
        prim_paths=tuple(meta["prim_paths"]),
        source=meta["source"],
        warnings=tuple(meta["warnings"]),
        version=meta["version"],
        **tables,
    )
    try:
        return validate(scene)
    except IRError as exc:
        raise IRError(f"{path}: {exc}") from None
