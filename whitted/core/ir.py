"""The flat scene IR: the contract between the compiler and the tracer.

A :class:`SceneIR` is plain NumPy arrays and standard-library values. It is
written by :mod:`whitted.compiler` from a USD stage and read by :mod:`whitted.tracer`, which
never sees USD. ``save`` and ``load`` move it through a single ``.npz`` file
(no pickles). The format is documented in ``docs/ir.md``; any change to the
arrays or their meaning bumps :data:`IR_VERSION`.

The schema is declared once, in the table dataclasses below: every array field
is a :func:`column` (shape, dtype, meaning, allowed values, what it indexes)
and every other field a :func:`meta_value` (kept in the file's JSON
metadata). Casting (:func:`make_table`, :func:`cast_table`), validation
(:func:`validate`), the file layout (:func:`save`, :func:`load`) and the
column table of ``docs/ir.md`` (:func:`columns_markdown`) all follow from
those declarations; only rules that span several values (kr + kt <= 1, CSG
post-order, ...) are written as code, in the ``_check_*`` functions.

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
from typing import ClassVar

import numpy as np

from .files import atomic_path

IR_VERSION = 2
"""Version of the array layout. Loading a file of another version fails."""

FRESNEL_MODES = ("none", "schlick", "dielectric")
SHADOW_RULES = ("opaque", "transmissive")
PROJECTIONS = ("perspective", "orthographic")
LIGHT_KINDS = ("point", "distant")
"""Light kinds; a light's ``kind`` code is its index here."""
LIGHT_POINT = LIGHT_KINDS.index("point")
LIGHT_DISTANT = LIGHT_KINDS.index("distant")

CSG_LEAF, CSG_UNION, CSG_INTERSECTION, CSG_DIFFERENCE = range(4)
CSG_OPERATIONS = ("leaf", "union", "intersection", "difference")

TEXTURE_KINDS = ("image", "checker", "stripes", "bricks", "noise")
WRAP_MODES = ("repeat", "mirror", "clamp", "black")
TEXTURE_FILTERS = ("nearest", "bilinear", "area")
TEXTURE_SPACES = ("st", "object", "world")
TEXTURE_SLOTS = ("diffuse", "ks", "kr")
TEXTURE_CHANNELS = ("r", "g", "b", "a", "rgb")
TEXTURE_PARAMS = 16

PRIM_PATHS = "prim_paths"
"""The ``refers_to`` of a column that indexes :attr:`SceneIR.prim_paths`."""


class IRError(ValueError):
    """An IR file or object that does not follow the format."""


# --------------------------------------------------------------------------- declarations


@dataclass(frozen=True)
class Column:
    """The declaration of one IR array: how it is stored, what it means, which values it may hold.

    ``shape`` gives each axis: an int is a fixed length; a str (``"M"``, ``"K"``)
    names a row count, and all columns of a table that share it have the same
    length (a *row group*, described in the table's ``ROWS``).
    """

    shape: tuple[int | str, ...]
    dtype: np.dtype
    doc: str
    enum: tuple[str, ...] | None = None  # the value is an index into this tuple of names
    refers_to: str | None = None  # a table name, "table.ROWS" (e.g. "csg.K") or PRIM_PATHS
    none: int | None = None  # the value that refers to nothing (e.g. -1), allowed besides the rows
    at_least: float | None = None  # every element >= this
    greater_than: float | None = None  # every element > this

    @property
    def rows(self) -> str | None:
        """The name of the row count of the first axis, or ``None`` for a fixed shape."""
        return self.shape[0] if self.shape and isinstance(self.shape[0], str) else None


@dataclass(frozen=True)
class MetaValue:
    """The declaration of a non-array field, kept in the IR file's JSON metadata at ``path``.

    With ``rows`` it is a tuple of strings, one per row of that row group;
    otherwise a string, one of ``enum`` when given.
    """

    path: tuple[str, ...]
    doc: str
    rows: str | None = None
    enum: tuple[str, ...] | None = None
    may_be_empty: bool = False  # a rows-valued field may also be () (names not recorded)


@dataclass(frozen=True)
class Rows:
    """A row group of a table: what one row is, and whether the group may have no rows."""

    doc: str
    may_be_empty: bool = False


def column(shape: tuple, dtype, doc: str, **checks) -> dataclasses.Field:
    """A dataclass field declared as an IR array (see :class:`Column` for ``checks``)."""
    return dataclasses.field(metadata={"ir": Column(tuple(shape), np.dtype(dtype), doc, **checks)})


def meta_value(path: tuple[str, ...], doc: str, **options) -> dataclasses.Field:
    """A dataclass field declared as a metadata value (see :class:`MetaValue`); ``default`` is passed on."""
    default = options.pop("default", dataclasses.MISSING)
    return dataclasses.field(default=default, metadata={"ir": MetaValue(tuple(path), doc, **options)})


def declarations(table_class) -> dict[str, Column | MetaValue]:
    """Every field of an IR table class (or instance) with its declaration, in field order."""
    return {f.name: f.metadata["ir"] for f in dataclasses.fields(table_class)}


def columns_of(table_class) -> dict[str, Column]:
    """The array columns of an IR table class (or instance), in field order: what ``save`` writes."""
    return {name: d for name, d in declarations(table_class).items() if isinstance(d, Column)}


def cast_table(table, float_dtype):
    """A copy of ``table`` with every floating-point column cast to ``float_dtype``, C-contiguous.

    Integer columns and metadata values are kept as they are; a column already
    of that dtype and contiguous is not copied. For the tracer, which renders
    in float64 or float32: ``cast_table(scene.spheres, np.float32).center``.
    """
    float_dtype = np.dtype(float_dtype)
    if float_dtype.kind != "f":
        raise ValueError(f"cast_table needs a floating-point dtype, got {float_dtype}")
    cast = {
        name: np.ascontiguousarray(getattr(table, name), dtype=float_dtype)
        for name, spec in columns_of(table).items()
        if spec.dtype.kind == "f"
    }
    return dataclasses.replace(table, **cast)


_F8, _F4, _I1, _I4, _I8 = np.float64, np.float32, np.int8, np.int32, np.int64


def _material_column(doc: str) -> dataclasses.Field:
    return column(("N",), _I4, doc, refers_to="materials")


def _prim_column(rows: str = "N", doc: str = "the prim it came from") -> dataclasses.Field:
    return column((rows,), _I4, doc, refers_to=PRIM_PATHS)


# --------------------------------------------------------------------------- tables


@dataclass(frozen=True)
class Camera:
    """Eye and view-plane window in world space.

    The window is the rectangle through which primary rays pass. The centre of
    pixel ``(i, j)`` (column ``i`` from the left, row ``j`` from the top) is::

        window_origin + (i + 0.5) / width * window_u + (j + 0.5) / height * window_v

    Perspective rays start at ``eye`` and pass through that point; orthographic
    rays start at that point and travel along ``forward``.
    """

    ROWS: ClassVar[dict[str, Rows]] = {}

    projection: str = meta_value(("camera", "projection"), "how primary rays are made", enum=PROJECTIONS)
    eye: np.ndarray = column((3,), _F8, "eye (perspective) or camera position (orthographic)")
    forward: np.ndarray = column((3,), _F8, "unit viewing direction")
    up: np.ndarray = column((3,), _F8, "unit up axis of the camera")
    window_origin: np.ndarray = column((3,), _F8, "top-left corner of the view-plane window")
    window_u: np.ndarray = column((3,), _F8, "full width of the window, left to right")
    window_v: np.ndarray = column((3,), _F8, "full height of the window, top to bottom")
    prim: str = meta_value(("camera", "prim"), 'USD path of the camera, `""` for the default camera', default="")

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
    min_weight: float = 1e-5  # adaptive depth control: no ray whose weight (every channel) is below this is spawned
    ray_budget: int = 4096  # most rays (shadow rays aside) traced per primary sample; 0 = no limit
    adaptive_threshold: float = 0.0  # adaptive supersampling (Whitted 1980): cut a pixel whose corners differ by more; 0 = off

    def replace(self, **changes) -> "Settings":
        """A copy with the given fields changed (``None`` values are ignored)."""
        return dataclasses.replace(self, **{k: v for k, v in changes.items() if v is not None})


def _coefficient(doc: str) -> dataclasses.Field:
    return column(("M",), _F8, doc, at_least=0.0)


@dataclass(frozen=True)
class Materials:
    """The material table (the coefficients of ``docs/illumination.md``); primitives refer to rows by index."""

    ROWS: ClassVar[dict[str, Rows]] = {"M": Rows("one per material")}

    names: tuple[str, ...] = meta_value(("material_names",), "USD path of the material, or `<default>`", rows="M")
    diffuse_color: np.ndarray = column(("M", 3), _F8, "object colour Od", at_least=0.0)
    ka: np.ndarray = _coefficient("ambient coefficient")
    kd: np.ndarray = _coefficient("diffuse coefficient")
    ks: np.ndarray = _coefficient("specular (highlight) coefficient")
    specular_exponent: np.ndarray = _coefficient("Phong exponent n")
    kr: np.ndarray = _coefficient("reflection coefficient (kr + kt ≤ 1)")
    kt: np.ndarray = _coefficient("transmission coefficient (kr + kt ≤ 1)")
    ior: np.ndarray = column(("M",), _F8, "index of refraction", greater_than=0.0)
    fresnel: np.ndarray = column(("M",), _I1, "how kr and kt vary with the angle", enum=FRESNEL_MODES)


@dataclass(frozen=True)
class Lights:
    """Point and distant lights. ``color`` is the intensity Il (linear RGB)."""

    ROWS: ClassVar[dict[str, Rows]] = {"L": Rows("one per light")}

    kind: np.ndarray = column(("L",), _I1, "the kind of light", enum=LIGHT_KINDS)
    position: np.ndarray = column(("L", 3), _F8, "point lights: the centre; distant lights: 0")
    direction: np.ndarray = column(("L", 3), _F8, "distant lights: unit vector *towards* the light; point lights: 0")
    color: np.ndarray = column(("L", 3), _F8, "intensity Il", at_least=0.0)
    radius: np.ndarray = column(("L",), _F8, "sphere-light radius, kept for soft shadows")
    prim: np.ndarray = _prim_column("L")


@dataclass(frozen=True)
class Spheres:
    """Spheres whose transform is a similarity: a world centre and radius."""

    ROWS: ClassVar[dict[str, Rows]] = {"N": Rows("one per sphere")}

    center: np.ndarray = column(("N", 3), _F8, "world centre")
    radius: np.ndarray = column(("N",), _F8, "world radius", greater_than=0.0)
    material: np.ndarray = _material_column("its material")
    prim: np.ndarray = _prim_column()


@dataclass(frozen=True)
class Ellipsoids:
    """Spheres under a general affine transform, as the unit sphere's image.

    ``object_to_world`` maps the unit sphere at the origin (the USD radius is
    folded in) to world space; ``world_to_object`` is its inverse.
    """

    ROWS: ClassVar[dict[str, Rows]] = {"N": Rows("one per ellipsoid")}

    object_to_world: np.ndarray = column(("N", 4, 4), _F8, "maps the unit sphere at the origin (radius folded in) to world space")
    world_to_object: np.ndarray = column(("N", 4, 4), _F8, "the inverse of object_to_world")
    material: np.ndarray = _material_column("its material")
    prim: np.ndarray = _prim_column()


@dataclass(frozen=True)
class Planes:
    """Bounded planes: parallelograms ``center + a*half_u + b*half_v``, |a|, |b| <= 1.

    ``normal`` is the unit outward normal (USD's +axis, through the inverse
    transpose, flipped for a left-handed orientation); refraction uses it to
    tell entering from exiting.
    """

    ROWS: ClassVar[dict[str, Rows]] = {"N": Rows("one per bounded plane")}

    center: np.ndarray = column(("N", 3), _F8, "centre of the parallelogram center + a·half_u + b·half_v, |a|, |b| ≤ 1")
    half_u: np.ndarray = column(("N", 3), _F8, "half of the first side (USD width)")
    half_v: np.ndarray = column(("N", 3), _F8, "half of the second side (USD length)")
    normal: np.ndarray = column(("N", 3), _F8, "unit outward normal; refraction tells entering from exiting by it")
    material: np.ndarray = _material_column("its material")
    prim: np.ndarray = _prim_column()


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

    ROWS: ClassVar[dict[str, Rows]] = {
        "K": Rows("one per node, all solids' trees in post-order"),
        "L": Rows("one per leaf (operand)"),
        "C": Rows("one per solid"),
    }

    node_op: np.ndarray = column(("K",), _I1, "leaf, or the operation on two earlier nodes (difference: left minus right)", enum=CSG_OPERATIONS)
    node_left: np.ndarray = column(("K",), _I4, "an operation's left operand", refers_to="csg.K", none=-1)
    node_right: np.ndarray = column(("K",), _I4, "an operation's right operand", refers_to="csg.K", none=-1)
    node_leaf: np.ndarray = column(("K",), _I4, "a leaf node's operand", refers_to="csg.L", none=-1)
    leaf_object_to_world: np.ndarray = column(("L", 4, 4), _F8, "the operand as the image of the unit sphere")
    leaf_world_to_object: np.ndarray = column(("L", 4, 4), _F8, "the inverse of leaf_object_to_world")
    leaf_material: np.ndarray = column(("L",), _I4, "the operand's material (or the CSG prim's)", refers_to="materials")
    leaf_prim: np.ndarray = _prim_column("L", "the operand's prim")
    first_node: np.ndarray = column(("C",), _I4, "the first node of the solid's tree", refers_to="csg.K")
    root: np.ndarray = column(("C",), _I4, "the root node of the solid's tree (its nodes are first_node .. root)", refers_to="csg.K")
    prim: np.ndarray = _prim_column("C", "the CsgBoolean prim of the solid")

    @property
    def material(self) -> np.ndarray:
        """Materials the solids use (for the IR's accounting)."""
        return self.leaf_material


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

    ROWS: ClassVar[dict[str, Rows]] = {
        "T": Rows("one per texture"),
        "X": Rows("one per texel of all images together (none if every texture is procedural)", may_be_empty=True),
    }

    kind: np.ndarray = column(("T",), _I1, "image or procedural pattern", enum=TEXTURE_KINDS)
    st_transform: np.ndarray = column(("T", 2, 3), _F8, "(s, t) = M @ (u, v, 1)")
    wrap: np.ndarray = column(("T", 2), _I1, "wrap of s and of t", enum=WRAP_MODES)
    filter: np.ndarray = column(("T",), _I1, "image filter", enum=TEXTURE_FILTERS)
    space: np.ndarray = column(("T",), _I1, "the coordinates a procedural is evaluated in", enum=TEXTURE_SPACES)
    params: np.ndarray = column(
        ("T", TEXTURE_PARAMS), _F8, "procedural parameters: colours at 0 and 3, then the pattern's numbers in the order of docs/scene-format.md"
    )
    scale: np.ndarray = column(("T", 4), _F8, "RGBA factor: value · scale + bias")
    bias: np.ndarray = column(("T", 4), _F8, "RGBA offset: value · scale + bias")
    image_offset: np.ndarray = column(("T",), _I8, "an image's first texel", at_least=0)
    image_shape: np.ndarray = column(("T", 2), _I4, "(height, width) of an image; 0 × 0 for procedurals", at_least=0)
    texels: np.ndarray = column(("X", 4), _F4, "all images' linear RGBA texels, rows from the top; image i is texels[offset : offset + h·w]")
    names: tuple[str, ...] = meta_value(
        ("texture_names",), "USD path of each texture shader", rows="T", may_be_empty=True, default=()
    )


@dataclass(frozen=True)
class MaterialTextures:
    """Which texture feeds which material coefficient (slot), and from which channel."""

    ROWS: ClassVar[dict[str, Rows]] = {"B": Rows("one per binding of a texture to a material coefficient")}

    material: np.ndarray = column(("B",), _I4, "the material", refers_to="materials")
    slot: np.ndarray = column(("B",), _I1, "the coefficient the texture feeds", enum=TEXTURE_SLOTS)
    texture: np.ndarray = column(("B",), _I4, "the texture", refers_to="textures")
    channel: np.ndarray = column(("B",), _I1, "the texture channel read", enum=TEXTURE_CHANNELS)


@dataclass(frozen=True)
class Triangles:
    """Triangles of every mesh of the scene, in one table: world-space corners, optional shading normals and st.

    Corners run counter-clockwise seen from the front: the geometric normal
    ``(p1 - p0) x (p2 - p0)`` points to the outward side (the compiler has
    applied the mesh's ``orientation`` and any mirroring transform). ``normals``
    and ``st`` have a row per triangle when some mesh of the scene has them
    and none otherwise; a triangle of a mesh without them carries its
    geometric normal at each corner (flat) and st ``(0, 0), (1, 0), (0, 1)``
    (its barycentric coordinates).
    """

    ROWS: ClassVar[dict[str, Rows]] = {
        "T": Rows("one per triangle, all meshes together"),
        "S": Rows("one per triangle if any mesh has normals (T), else none", may_be_empty=True),
        "U": Rows("one per triangle if any mesh has st (T), else none", may_be_empty=True),
    }

    vertices: np.ndarray = column(("T", 3, 3), _F8, "world-space corners p0, p1, p2, counter-clockwise seen from the outward side")
    normals: np.ndarray = column(("S", 3, 3), _F8, "unit shading normal at each corner (flat triangles: the geometric normal); the tracer turns interpolated ones outward")
    st: np.ndarray = column(("U", 3, 2), _F8, "texture coordinates (s, t) at each corner")
    material: np.ndarray = column(("T",), _I4, "its material (the mesh's, or its GeomSubset's)", refers_to="materials")
    prim: np.ndarray = column(("T",), _I4, "the mesh prim it came from", refers_to=PRIM_PATHS)


def geometric_normals(vertices: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(unit (K, 3), has_area (T,))``: the unit geometric normals of the triangles ``vertices`` (``(T, 3, 3)``) that have an area.

    The cross product is scaled by its largest component before it is
    normalized, so triangles of any size (1e-150 as 1e150) get a unit normal;
    ``has_area`` is false for the degenerate ones, which have none.
    """
    cross = np.cross(vertices[:, 1] - vertices[:, 0], vertices[:, 2] - vertices[:, 0])
    largest = np.abs(cross).max(axis=1)
    has_area = largest > 0
    unit = cross[has_area] / largest[has_area, None]
    return unit / np.linalg.norm(unit, axis=1, keepdims=True), has_area


def barycentric_st(count: int) -> np.ndarray:
    """``(count, 3, 2)`` st of triangles that have none: ``(0, 0), (1, 0), (0, 1)``, so st are the barycentric (b1, b2)."""
    return np.broadcast_to(np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]), (count, 3, 2)).copy()


PRIMITIVE_KINDS = ("spheres", "ellipsoids", "planes", "csg", "triangles")


def primitive_count(table) -> int:
    """How many traced primitives a table holds (a CSG solid counts once)."""
    return len(table.root) if isinstance(table, Csg) else len(table.material)


TABLES = {
    "camera": Camera,
    "materials": Materials,
    "lights": Lights,
    "spheres": Spheres,
    "ellipsoids": Ellipsoids,
    "planes": Planes,
    "csg": Csg,
    "triangles": Triangles,
    "textures": Textures,
    "material_textures": MaterialTextures,
}
"""Every IR table, by its name in :class:`SceneIR` and in the file (``spheres.center``)."""
REQUIRED_TABLES = ("camera", "materials")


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
    triangles: Triangles | None = None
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
            found.extend(f"{name}_lights" for code, name in enumerate(LIGHT_KINDS) if code in kinds)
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
        for mode in FRESNEL_MODES[1:]:
            if np.any(self.materials.fresnel[used] == FRESNEL_MODES.index(mode)):
                found.append(f"fresnel_{mode}")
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
            counts = (f"{int(np.sum(self.lights.kind == code))} {name}" for code, name in enumerate(LIGHT_KINDS))
            lines.append(f"lights: {', '.join(counts)}")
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
    if isinstance(s.min_weight, bool) or not (isinstance(s.min_weight, (int, float)) and 0 <= s.min_weight < 1):
        raise IRError(f"settings: min weight must be a number from 0 (no cut-off) to below 1, got {s.min_weight!r}")
    if isinstance(s.ray_budget, bool) or not (isinstance(s.ray_budget, int) and s.ray_budget >= 0):
        raise IRError(f"settings: ray budget must be a non-negative integer (0 = no limit), got {s.ray_budget!r}")
    if isinstance(s.adaptive_threshold, bool) or not (
        isinstance(s.adaptive_threshold, (int, float)) and 0 <= s.adaptive_threshold < float("inf")
    ):
        raise IRError(f"settings: adaptive threshold must be a finite number >= 0 (0 = off), got {s.adaptive_threshold!r}")
    if s.adaptive_threshold > 0 and s.samples_per_pixel != 1:
        raise IRError(
            f"settings: adaptive supersampling (threshold {s.adaptive_threshold:g}) chooses its own samples and does not "
            f"combine with {s.samples_per_pixel} samples per pixel; use 1 spp"
        )


def validate(scene: SceneIR) -> SceneIR:
    """Check every table against its declaration, then the rules across values; return the scene.

    Declared: dtypes, shapes, equal lengths within a row group, finiteness,
    enumeration codes, bounds and index references. Then the rules no
    declaration expresses, each in its ``_check_*`` function.
    """
    if scene.version != IR_VERSION:
        raise IRError(f"IR version {scene.version} is not supported (this whitted reads version {IR_VERSION})")
    validate_settings(scene.settings)
    row_counts = {PRIM_PATHS: len(scene.prim_paths)}
    for name, table_class in TABLES.items():
        table = getattr(scene, name)
        if table is None:
            if name in REQUIRED_TABLES:
                raise IRError(f"{name}: required table is missing")
            continue
        if not isinstance(table, table_class):
            raise IRError(f"{name}: expected a {table_class.__name__} table, got {type(table).__name__}")
        counts = _check_table(name, table)
        row_counts.update({f"{name}.{symbol}": n for symbol, n in counts.items()})
        # A column that refers to a table by its bare name indexes the table's first row group.
        row_counts[name] = counts[next(iter(table_class.ROWS))] if table_class.ROWS else 0
    if (scene.textures is None) != (scene.material_textures is None):
        raise IRError("textures and material_textures come together")
    _check_references(scene, row_counts)
    _check_material_energy(scene.materials)
    if scene.csg is not None:
        _check_csg_post_order(scene.csg)
    if scene.planes is not None:
        _check_plane_parallelograms(scene.planes, scene.prim_paths)
    if scene.triangles is not None:
        _check_triangles(scene.triangles, scene.prim_paths)
    if scene.textures is not None:
        _check_texture_images(scene.textures)
    _check_camera_window(scene.camera)
    return scene


def _check_table(name: str, table) -> dict[str, int]:
    """Check one table's fields against their declarations; return its row count per row group."""
    lengths: dict[str, dict[str, int]] = {}
    for field_name, spec in declarations(table).items():
        label = f"{name}.{field_name}"
        value = getattr(table, field_name)
        if isinstance(spec, Column):
            array = _check_array(label, value, spec)
            _check_values(label, array, spec)
            if spec.rows is not None:
                lengths.setdefault(spec.rows, {})[field_name] = array.shape[0]
        else:
            count = _check_meta_value(label, value, spec)
            if count is not None:
                lengths.setdefault(spec.rows, {})[field_name] = count
    counts: dict[str, int] = {}
    for symbol, by_field in lengths.items():
        if len(set(by_field.values())) > 1:
            listed = ", ".join(f"{field} {n}" for field, n in by_field.items())
            raise IRError(f"{name}: the fields with {symbol} rows have different lengths ({listed})")
        counts[symbol] = next(iter(by_field.values()))
        if counts[symbol] == 0 and not type(table).ROWS[symbol].may_be_empty:
            raise IRError(f"{name}: an empty table must be absent (None), not zero-length")
    return counts


def _check_array(label: str, value, spec: Column) -> np.ndarray:
    array = np.asarray(value)
    if array.dtype != spec.dtype:
        raise IRError(f"{label}: expected dtype {spec.dtype}, got {array.dtype}")
    fixed = tuple(None if isinstance(n, str) else n for n in spec.shape)
    if array.ndim != len(fixed) or any(want not in (None, got) for want, got in zip(fixed, array.shape)):
        raise IRError(f"{label}: expected shape {_shape_text(spec.shape)}, got {array.shape}")
    if array.dtype.kind == "f" and not np.all(np.isfinite(array)):
        raise IRError(f"{label}: contains NaN or infinite values")
    return array


def _check_values(label: str, array: np.ndarray, spec: Column) -> None:
    """The value rules a column declares (enumeration codes, bounds), naming the first offender."""
    if spec.enum is not None:
        bad = (array < 0) | (array >= len(spec.enum))
        if np.any(bad):
            raise IRError(f"{label}: unknown code {array[bad].flat[0]} (allowed: {_enum_text(spec.enum)})")
    if spec.at_least is not None and np.any(array < spec.at_least):
        raise IRError(f"{label}: must be >= {spec.at_least:g}, got {array[array < spec.at_least].flat[0]:g}")
    if spec.greater_than is not None and np.any(array <= spec.greater_than):
        raise IRError(f"{label}: must be > {spec.greater_than:g}, got {array[array <= spec.greater_than].flat[0]:g}")


def _check_meta_value(label: str, value, spec: MetaValue) -> int | None:
    """Check a metadata value; return its row count (``None`` for a single value or no names)."""
    if spec.rows is None:
        if not isinstance(value, str):
            raise IRError(f"{label}: expected a string, got {type(value).__name__}")
        if spec.enum is not None and value not in spec.enum:
            raise IRError(f"{label}: must be one of {', '.join(spec.enum)}, got {value!r}")
        return None
    if not isinstance(value, (tuple, list)) or not all(isinstance(v, str) for v in value):
        raise IRError(f"{label}: expected a tuple of strings")
    if not value and spec.may_be_empty:
        return None
    return len(value)


def _check_references(scene: SceneIR, row_counts: dict[str, int]) -> None:
    """Every index column points at an existing row (or holds its declared ``none`` value)."""
    for name in TABLES:
        table = getattr(scene, name)
        if table is None:
            continue
        for field_name, spec in columns_of(table).items():
            if spec.refers_to is None:
                continue
            array = getattr(table, field_name)
            n = row_counts.get(spec.refers_to, 0)
            bad = (array < 0) | (array >= n)
            if spec.none is not None:
                bad &= array != spec.none
            if np.any(bad):
                raise IRError(
                    f"{name}.{field_name}: index {array[bad].flat[0]} out of range of the {n} {_target_text(spec.refers_to)}"
                )


def _check_material_energy(m: Materials) -> None:
    """A surface sends on at most what arrives: kr + kt <= 1 (up to float rounding)."""
    over = m.kr + m.kt > 1 + 1e-6
    if np.any(over):
        i = int(np.argmax(over))
        raise IRError(f"materials: kr + kt must be <= 1 ({m.names[i]}: kr = {m.kr[i]:g}, kt = {m.kt[i]:g})")


def _check_csg_post_order(csg: Csg) -> None:
    """Post-order trees: leaves name a leaf and have no children; operations have earlier children."""
    leaf = csg.node_op == CSG_LEAF
    index = np.arange(len(csg.node_op))
    if np.any(leaf & (csg.node_leaf < 0)) or np.any(~leaf & (csg.node_leaf != -1)):
        raise IRError("csg.node_leaf: leaves must name a leaf, operations -1")
    for side in (csg.node_left, csg.node_right):
        if np.any(~leaf & ((side < 0) | (side >= index))) or np.any(leaf & (side != -1)):
            raise IRError("csg: operation children must be earlier nodes (post-order); leaves have none")
    if np.any(csg.root < csg.first_node):
        raise IRError("csg.root: each solid's nodes must be first_node .. root")


def _scale_free_unit(v: np.ndarray) -> np.ndarray:
    """Rows of ``v`` ``(N, 3)`` scaled to unit length without squaring tiny or huge numbers (zero rows stay zero)."""
    largest = np.abs(v).max(axis=1, keepdims=True)
    scaled = v / np.where(largest == 0, 1, largest)
    length = np.linalg.norm(scaled, axis=1, keepdims=True)
    return scaled / np.where(length == 0, 1, length)


def _check_plane_parallelograms(planes: Planes, prim_paths: tuple[str, ...] = ()) -> None:
    # Directions only, so that the test does not underflow for planes at any scale (1e-300 as 1e300).
    spanned = np.linalg.norm(np.cross(_scale_free_unit(planes.half_u), _scale_free_unit(planes.half_v)), axis=1)
    bad = np.flatnonzero((spanned <= 1e-12) | ~np.isclose(np.linalg.norm(planes.normal, axis=1), 1))
    if bad.size:
        row = int(bad[0])
        prim = int(planes.prim[row])
        name = prim_paths[prim] if 0 <= prim < len(prim_paths) else f"row {row}"
        raise IRError(
            f"planes: {name}: half_u {planes.half_u[row].tolist()} and half_v {planes.half_v[row].tolist()} must span "
            f"a parallelogram, and the normal {planes.normal[row].tolist()} must be a unit vector"
        )


def _check_triangles(triangles: Triangles, prim_paths: tuple[str, ...] = ()) -> None:
    """Optional columns have a row per triangle or none; every triangle spans an area; shading normals are unit."""
    count = len(triangles.material)
    for name in ("normals", "st"):
        rows = len(getattr(triangles, name))
        if rows not in (0, count):
            raise IRError(f"triangles.{name}: {rows} rows; must be one per triangle ({count}) or none")
    edges = triangles.vertices[:, 1:] - triangles.vertices[:, :1]
    # Directions only, as for planes, so the test does not underflow for triangles at any scale.
    spanned = np.linalg.norm(np.cross(_scale_free_unit(edges[:, 0]), _scale_free_unit(edges[:, 1])), axis=1)
    bad = spanned <= 1e-12
    if len(triangles.normals):
        bad |= ~np.all(np.isclose(np.linalg.norm(triangles.normals, axis=2), 1), axis=1)
    if np.any(bad):
        row = int(np.argmax(bad))
        prim = int(triangles.prim[row])
        name = prim_paths[prim] if 0 <= prim < len(prim_paths) else "a mesh"
        raise IRError(
            f"triangles: {name}: triangle {row} must span an area (corners {triangles.vertices[row].tolist()})"
            + (" and have unit corner normals" if len(triangles.normals) else "")
        )


def _check_texture_images(t: Textures) -> None:
    """Each image lies inside the texels; an image texture has some."""
    sizes = t.image_shape.astype(np.int64).prod(axis=1)
    if np.any(t.image_offset + sizes > len(t.texels)):
        raise IRError("textures: image offsets and shapes run past the texels")
    if np.any((t.kind == TEXTURE_KINDS.index("image")) & (sizes == 0)):
        raise IRError("textures: an image texture needs texels")


def _check_camera_window(c: Camera) -> None:
    spanned = np.linalg.norm(np.cross(*_scale_free_unit(np.stack([c.window_u, c.window_v]))))  # any scale
    if spanned <= 1e-12 or np.linalg.norm(c.forward) == 0:
        raise IRError("camera: the view-plane window must have a non-zero width and height")


def make_table(name: str, **columns):
    """The IR table ``name`` (``"spheres"``, ``"lights"``, ...) with each column cast to its declared dtype."""
    specs = columns_of(TABLES[name])
    cast = {key: np.asarray(value, dtype=specs[key].dtype) if key in specs else value for key, value in columns.items()}
    return TABLES[name](**cast)


def make_scene(**fields) -> SceneIR:
    """Build and validate a :class:`SceneIR` (raises :class:`IRError`)."""
    return validate(SceneIR(**fields))


# --------------------------------------------------------------------------- files

def save(scene: SceneIR, path: str | os.PathLike) -> Path:
    """Write ``scene`` to ``path`` (``.npz``) atomically; return the path.

    Each present table's columns become arrays named ``table.column``; its
    metadata values go into the JSON array ``meta`` at their declared paths.
    """
    path = Path(path)
    if path.suffix != ".npz":
        raise IRError(f"{path}: an IR file must end in .npz")
    validate(scene)
    meta = {
        "format": "whitted-scene-ir",
        "version": scene.version,
        "settings": dataclasses.asdict(scene.settings),
        "prim_paths": list(scene.prim_paths),
        "source": scene.source,
        "warnings": list(scene.warnings),
        "features": list(scene.features),
    }
    arrays: dict[str, np.ndarray] = {}
    for name in TABLES:
        table = getattr(scene, name)
        if table is None:
            continue
        for field_name, spec in declarations(table).items():
            value = getattr(table, field_name)
            if isinstance(spec, Column):
                arrays[f"{name}.{field_name}"] = np.asarray(value)
            else:
                *parents, key = spec.path
                node = meta
                for parent in parents:
                    node = node.setdefault(parent, {})
                node[key] = list(value) if spec.rows is not None else value
    arrays["meta"] = np.array(json.dumps(meta, sort_keys=True))
    with atomic_path(path) as tmp:
        np.savez_compressed(tmp, **arrays)
    return path


MAX_IR_FILE_BYTES = 2 * 1024**3
"""The largest IR file ``load`` opens (bytes on disk)."""
MAX_IR_ARRAY_BYTES = 1024**3
"""The most bytes all of an IR file's arrays may declare together (four 4096-square textures fit)."""
MAX_IR_META_CHARS = 16 * 1024**2
"""The longest ``meta`` JSON text ``load`` parses (characters)."""
MAX_IR_META_DEPTH = 64
"""The deepest nesting of ``meta``'s JSON arrays and objects (whitted writes 3 levels)."""
MAX_IR_MEMBERS = 256
"""The most arrays an IR file may hold."""


def load(path: str | os.PathLike) -> SceneIR:
    """Read and validate an IR file written by :func:`save`. Never unpickles.

    Nothing is inflated before it is checked: the file must be a regular file
    (a FIFO or a device is refused, never opened) of at most
    :data:`MAX_IR_FILE_BYTES`; every member's ``.npy`` header is read first,
    and its dtype and shape must be the declared column's, the columns of a
    row group must agree on their row count, and all arrays together must
    declare at most :data:`MAX_IR_ARRAY_BYTES`. The ``meta`` JSON is bounded
    in length and nesting. A damaged file (empty, truncated, a flipped byte)
    is an :class:`IRError`, never another exception.
    """
    import zipfile
    import zlib

    from .files import not_a_file

    path = Path(path)
    problem = not_a_file(path)
    if problem == "no such file":
        raise IRError(f"{path}: no such file")
    if problem is not None:
        raise IRError(f"{path}: {problem}")
    size = path.stat().st_size
    if size > MAX_IR_FILE_BYTES:
        raise IRError(f"{path}: {size} bytes is more than an IR file may have ({MAX_IR_FILE_BYTES})")
    try:
        with zipfile.ZipFile(path) as archive:
            headers = _member_headers(path, archive)
            _check_declared_sizes(path, headers)
            arrays = {key: _read_member(archive, member) for key, (member, _, _) in headers.items()}
    except IRError:
        raise
    except (OSError, ValueError, EOFError, zipfile.BadZipFile, zlib.error, NotImplementedError, RuntimeError) as exc:
        # (zipfile raises RuntimeError for a member whose flags say "encrypted", as one flipped bit can)
        raise IRError(f"{path}: not a whitted IR file, or a damaged one ({type(exc).__name__}: {exc})") from None
    meta = _parse_meta(path, arrays.pop("meta", None))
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
    except (TypeError, AttributeError, KeyError, ValueError, ZeroDivisionError, RecursionError) as exc:
        raise IRError(f"{path}: not a valid whitted IR file ({type(exc).__name__}: {exc})") from None


def _member_headers(path: Path, archive) -> dict[str, tuple[str, tuple, np.dtype]]:
    """Each array's name -> (zip member, declared shape, dtype), from the ``.npy`` headers alone."""
    names = archive.namelist()
    if len(names) > MAX_IR_MEMBERS:
        raise IRError(f"{path}: {len(names)} arrays is more than an IR file may hold ({MAX_IR_MEMBERS})")
    headers = {}
    for member in names:
        if not member.endswith(".npy"):
            raise IRError(f"{path}: not a whitted IR file (member {member!r} is not an array)")
        with archive.open(member) as stream:
            version = np.lib.format.read_magic(stream)
            if version == (1, 0):
                shape, fortran, dtype = np.lib.format.read_array_header_1_0(stream)
            elif version in ((2, 0), (3, 0)):
                shape, fortran, dtype = np.lib.format.read_array_header_2_0(stream)
            else:
                raise IRError(f"{path}: array {member!r} has .npy format version {version}, which is not read")
        if dtype.hasobject:
            raise IRError(f"{path}: array {member!r} holds Python objects; IR arrays never do")
        headers[member[: -len(".npy")]] = (member, tuple(shape), dtype)
    return headers


def _check_declared_sizes(path: Path, headers: dict[str, tuple[str, tuple, np.dtype]]) -> None:
    """Refuse declared shapes that are not the columns', disagree within a row group, or exceed the limit."""
    total = 0
    rows: dict[tuple[str, str], dict[str, int]] = {}
    for key, (_, shape, dtype) in headers.items():
        count = int(np.prod(shape, dtype=object)) if shape else 1
        total += count * dtype.itemsize
        if total > MAX_IR_ARRAY_BYTES:
            raise IRError(f"{path}: the arrays declare more than {MAX_IR_ARRAY_BYTES} bytes (the limit of an IR file)")
        if key == "meta":
            if shape != () or dtype.kind != "U" or dtype.itemsize // 4 > MAX_IR_META_CHARS:
                raise IRError(f"{path}: the metadata must be one text of at most {MAX_IR_META_CHARS} characters")
            continue
        table, _, field_name = key.partition(".")
        spec = declarations(TABLES[table]).get(field_name) if table in TABLES else None
        if not isinstance(spec, Column):
            continue  # reported with the table's other columns, by _build_loaded
        if dtype != spec.dtype:
            raise IRError(f"{path}: {key}: expected dtype {spec.dtype}, got {dtype}")
        fixed = tuple(None if isinstance(n, str) else n for n in spec.shape)
        if len(shape) != len(fixed) or any(want not in (None, got) for want, got in zip(fixed, shape)):
            raise IRError(f"{path}: {key}: expected shape {_shape_text(spec.shape)}, got {shape}")
        if spec.rows is not None:
            rows.setdefault((table, spec.rows), {})[field_name] = shape[0]
    for (table, symbol), by_field in rows.items():
        if len(set(by_field.values())) > 1:
            listed = ", ".join(f"{field} {n}" for field, n in by_field.items())
            raise IRError(f"{path}: {table}: the fields with {symbol} rows have different lengths ({listed})")


def _read_member(archive, member: str) -> np.ndarray:
    """One array whose header has been checked; reads no more than it declares, plus one byte.

    That byte must be the member's end: then the zip's CRC is checked (a
    flipped byte anywhere in the data is caught), and a member holding more
    than its header declares is refused rather than inflated.
    """
    with archive.open(member) as stream:
        array = np.lib.format.read_array(stream, allow_pickle=False)
        if stream.read(1):
            raise IRError(f"array {member!r} holds more data than its header declares")
    return array


def _parse_meta(path: Path, text_array) -> object:
    """The ``meta`` JSON, refused before parsing if it nests deeper than :data:`MAX_IR_META_DEPTH`."""
    if text_array is None:
        raise IRError(f"{path}: not a whitted IR file (no metadata)")
    text = str(text_array)
    if _json_depth(text) > MAX_IR_META_DEPTH:
        raise IRError(f"{path}: the metadata nests deeper than {MAX_IR_META_DEPTH} levels")
    try:
        return json.loads(text)
    except (json.JSONDecodeError, RecursionError):
        raise IRError(f"{path}: not a whitted IR file (the metadata is not JSON)") from None


def _json_depth(text: str) -> int:
    """The deepest bracket nesting of JSON ``text``, brackets inside strings not counted (linear time)."""
    import re

    # Strings (with their escapes) drop out first; what is left are the structural brackets.
    structure = re.sub(r'"(?:[^"\\]|\\.)*"', '""', text)
    steps = np.frombuffer(structure.encode("ascii", "replace"), dtype=np.uint8)
    change = (np.isin(steps, (ord("["), ord("{")))).astype(np.int64) - np.isin(steps, (ord("]"), ord("}")))
    return int(np.cumsum(change).max(initial=0))


def _build_loaded(path: Path, arrays: dict, meta: dict) -> SceneIR:
    tables: dict[str, object] = {}
    for name, table_class in TABLES.items():
        prefix = name + "."
        stored = {key[len(prefix):]: value for key, value in arrays.items() if key.startswith(prefix)}
        if not stored:
            tables[name] = None
            continue
        columns = columns_of(table_class)
        missing, unknown = set(columns) - set(stored), set(stored) - set(columns)
        if missing:
            raise IRError(f"{path}: table {name} lacks {', '.join(sorted(missing))}")
        if unknown:
            raise IRError(f"{path}: table {name} has unknown columns {', '.join(sorted(unknown))}")
        values: dict[str, object] = dict(stored)
        for field in dataclasses.fields(table_class):
            spec = field.metadata["ir"]
            if isinstance(spec, MetaValue):
                values[field.name] = _read_meta_value(path, meta, spec, field.default)
        tables[name] = table_class(**values)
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


def _read_meta_value(path: Path, meta: dict, spec: MetaValue, default):
    node = meta
    for key in spec.path:
        if not isinstance(node, dict) or key not in node:
            if default is dataclasses.MISSING:
                raise IRError(f"{path}: the metadata lacks {'.'.join(spec.path)}")
            return default
        node = node[key]
    if spec.rows is not None:
        if not isinstance(node, list):
            raise IRError(f"{path}: metadata {'.'.join(spec.path)} must be a list")
        return tuple(node)
    return node


# --------------------------------------------------------------------------- documentation

COLUMNS_DOC_BEGIN = "<!-- columns: generated from whitted/core/ir.py by `python tools/ir_doc.py`; do not edit by hand -->"
COLUMNS_DOC_END = "<!-- end of generated columns -->"


def columns_markdown() -> str:
    """The row groups and a Markdown table of every IR column, from the declarations (for ``docs/ir.md``)."""
    lines = ["Row counts (the letters in the shapes):", ""]
    for name, table_class in TABLES.items():
        groups = "; ".join(f"{symbol}, {rows.doc}" for symbol, rows in table_class.ROWS.items())
        lines.append(f"* `{name}`: {groups or 'fixed shapes'}")
    lines += ["", "| key | shape | dtype | meaning |", "|---|---|---|---|"]
    for name, table_class in TABLES.items():
        for field_name, spec in declarations(table_class).items():
            if isinstance(spec, Column):
                shape, dtype = _shape_text(spec.shape), spec.dtype.str[1:]
            else:
                shape, dtype = (f"({spec.rows},)" if spec.rows else "()"), "str"
            cells = (f"`{name}.{field_name}`", shape, dtype, _meaning_text(spec))
            lines.append("| " + " | ".join(cell.replace("|", "\\|") for cell in cells) + " |")
    return "\n".join(lines) + "\n"


def splice_columns_doc(text: str) -> str:
    """``text`` (the Markdown of ``docs/ir.md``) with its generated column block replaced by :func:`columns_markdown`."""
    begin, end = text.find(COLUMNS_DOC_BEGIN), text.find(COLUMNS_DOC_END)
    if begin < 0 or end < begin:
        raise ValueError(f"the text lacks the markers {COLUMNS_DOC_BEGIN!r} ... {COLUMNS_DOC_END!r}")
    head = text[: begin + len(COLUMNS_DOC_BEGIN)]
    return head + "\n" + columns_markdown() + text[end:]


def _meaning_text(spec: Column | MetaValue) -> str:
    parts = [spec.doc]
    if spec.enum is not None:
        if isinstance(spec, Column):
            parts.append(f"code: {_enum_text(spec.enum, quoted=True)}")
        else:
            parts.append("one of " + ", ".join(f"`{name}`" for name in spec.enum))
    if isinstance(spec, Column):
        if spec.at_least is not None:
            parts.append(f"≥ {spec.at_least:g}")
        if spec.greater_than is not None:
            parts.append(f"> {spec.greater_than:g}")
        if spec.refers_to is not None:
            parts.append(_target_text(spec.refers_to, quoted=True) + (f", or {spec.none} for none" if spec.none is not None else ""))
    else:
        stored = f"stored in `meta` at `{'.'.join(spec.path)}`"
        parts.append(stored + (", may be empty" if spec.may_be_empty else ""))
    return "; ".join(parts)


def _shape_text(shape: tuple) -> str:
    return "(" + ", ".join(map(str, shape)) + ("," if len(shape) == 1 else "") + ")"


def _enum_text(names: tuple[str, ...], quoted: bool = False) -> str:
    return ", ".join(f"{code} `{name}`" if quoted else f"{code} {name}" for code, name in enumerate(names))


def _target_text(refers_to: str, quoted: bool = False) -> str:
    """What an index column points at: for messages ``rows of materials``, for the doc ``row of `materials```."""
    table, _, symbol = refers_to.partition(".")
    if quoted:
        return "index into `prim_paths`" if refers_to == PRIM_PATHS else f"{symbol + ' ' if symbol else ''}row of `{table}`"
    return "prim paths" if refers_to == PRIM_PATHS else f"{symbol + ' ' if symbol else ''}rows of {table}"
