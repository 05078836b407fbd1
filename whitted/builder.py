"""Scenes made in code: :class:`SceneBuilder` produces the IR the compiler would.

For each thing a USD scene can say about spheres, bounded planes, point and
distant lights, a look-at camera, materials and render settings, the builder
takes the same values and writes the same rows, in the same order, by the
compiler's rules (``docs/scene-format.md``); the rules that need no USD (the
sphere-or-ellipsoid choice, a mesh's winding and normals, light rows by
column name) are :mod:`whitted.core.scene_rules`, which the compiler calls too:

* primitives and lights take prim paths in the order they are added (the
  compiler's traversal order);
* the material table holds the materials that primitives use, in order of
  first use; a primitive without a material gets the ``<default>`` material
  (the ``WhittedMaterialAPI`` fallbacks);
* a sphere under a similarity transform (rotation, translation, uniform
  scale) becomes a world-space sphere; under any other affine transform it is
  an ellipsoid, the unit sphere's image;
* a light's intensity Il is ``color * intensity`` (USD's, without exposure);
* settings start from the schema's fallbacks and a 640x480 image.

Units are scene units; points and directions are world-space 3-vectors;
matrices act on column vectors (``p_world = M @ [x, y, z, 1]``); colours are
linear RGB.
"""

from __future__ import annotations

import dataclasses
import math
import numbers

import numpy as np

from whitted.core import ir, scene_rules
from whitted.core.affine import PLANE_AXES, affine_problem
from whitted.options import settings_changes

DEFAULT_MATERIAL_NAME = "<default>"
DEFAULT_MATERIAL = dict(
    diffuse_color=(0.8, 0.8, 0.8), ka=0.1, kd=0.9, ks=0.0, specular_exponent=32.0, kr=0.0, kt=0.0, ior=1.5, fresnel="none"
)
"""The ``WhittedMaterialAPI`` fallbacks (``compiler/schemas``): what a material leaves unsaid."""

_PERPENDICULAR_TOLERANCE = 1e-9  # |cos| between a plane's normal and its half-axes


class SceneBuilder:
    """Build a :class:`whitted.core.ir.SceneIR` without USD.

    Every method but :meth:`build` returns the builder, so calls chain::

        scene = (SceneBuilder("two_balls")
                 .material("red", diffuse_color=(0.8, 0.1, 0.1))
                 .sphere((0, 1, 0), 1.0, material="red")
                 .point_light((4, 6, 4))
                 .camera(eye=(0, 2, 8), target=(0, 1, 0))
                 .build())

    Bad values raise ``ValueError`` (``TypeError`` for a value of the wrong
    kind) at the call that gave them, naming the argument.
    """

    def __init__(self, name: str = ""):
        """``name`` becomes the scene's ``source`` (shown in summaries and snapshots)."""
        if not isinstance(name, str):
            raise TypeError(f"the scene name must be a string, got {name!r}")
        self._source = name
        self._declared: dict[str, dict] = {}
        self._material_rows: dict[str, int] = {}  # name -> row, in order of first use
        self._prim_paths: list[str] = []
        self._counts = {"sphere": 0, "plane": 0, "mesh": 0, "light": 0}
        self._rows: dict[str, list[dict]] = {"spheres": [], "ellipsoids": [], "planes": []}  # table -> rows by column name
        self._mesh_blocks: list[tuple[dict, dict]] = []  # per mesh: its triangles' columns and fallbacks (scene_rules.joined_blocks)
        self._lights: list[dict] = []  # scene_rules.light_row rows
        self._settings = ir.Settings()
        self._camera: dict | None = None

    # ----------------------------------------------------------------- materials

    def material(
        self,
        name: str,
        *,
        diffuse_color=DEFAULT_MATERIAL["diffuse_color"],
        ka: float = DEFAULT_MATERIAL["ka"],
        kd: float = DEFAULT_MATERIAL["kd"],
        ks: float = DEFAULT_MATERIAL["ks"],
        specular_exponent: float = DEFAULT_MATERIAL["specular_exponent"],
        kr: float = DEFAULT_MATERIAL["kr"],
        kt: float = DEFAULT_MATERIAL["kt"],
        ior: float = DEFAULT_MATERIAL["ior"],
        fresnel: str = DEFAULT_MATERIAL["fresnel"],
    ) -> "SceneBuilder":
        """Declare material ``name`` with the textbook's coefficients.

        ``diffuse_color`` is Od (linear RGB); ``ka``, ``kd``, ``ks`` weigh the
        ambient, diffuse and Phong specular terms, ``specular_exponent`` is
        Phong's n; ``kr`` and ``kt`` (``kr + kt <= 1``) weigh the reflected and
        transmitted rays; ``ior`` is the index of refraction (outside is
        vacuum); ``fresnel`` is ``"none"``, ``"schlick"`` or ``"dielectric"``. Defaults are
        :data:`DEFAULT_MATERIAL`. Primitives refer to it by ``name``.
        """
        if not isinstance(name, str) or not name:
            raise TypeError(f"a material name must be a non-empty string, got {name!r}")
        if name == DEFAULT_MATERIAL_NAME:
            raise ValueError(f"the material name {name!r} is reserved for primitives without a material")
        if name in self._declared:
            raise ValueError(f"material {name!r} is already defined")
        row = {"diffuse_color": tuple(_vector(diffuse_color, f"material {name!r}: diffuse_color"))}
        if min(row["diffuse_color"]) < 0:
            raise ValueError(f"material {name!r}: diffuse_color must be >= 0, got {diffuse_color}")
        for key, value in (("ka", ka), ("kd", kd), ("ks", ks), ("specular_exponent", specular_exponent), ("kr", kr), ("kt", kt)):
            row[key] = _number(value, f"material {name!r}: {key}", minimum=0.0)
        row["ior"] = _number(ior, f"material {name!r}: ior", minimum=0.0, inclusive=False)
        if row["kr"] + row["kt"] > 1 + 1e-6:
            raise ValueError(f"material {name!r}: kr + kt must be <= 1 (kr = {kr:g}, kt = {kt:g})")
        if fresnel not in ir.FRESNEL_MODES:
            raise ValueError(f"material {name!r}: fresnel must be one of {', '.join(ir.FRESNEL_MODES)}, got {fresnel!r}")
        row["fresnel"] = fresnel
        self._declared[name] = row
        return self

    def _register(self, kind: str, name: str | None, material: str | None = None) -> tuple[int, int]:
        """``(material row, prim index)`` of a new primitive, checked before anything is recorded.

        ``material`` ``None`` is the default material; rows are added on first use.
        """
        if material is None:
            material = DEFAULT_MATERIAL_NAME
        elif material not in self._declared:
            known = ", ".join(repr(n) for n in self._declared) or "none yet"
            raise ValueError(f"unknown material {material!r} (defined: {known}); declare it with material() first")
        prim = self._add_prim(kind, name)
        return self._material_rows.setdefault(material, len(self._material_rows)), prim

    def _add_prim(self, kind: str, name: str | None) -> int:
        """Index of a new prim path: ``name``, or ``/KIND<n>`` counted per kind."""
        if name is None:
            name = f"/{kind}{self._counts[kind]}"
        elif not isinstance(name, str) or not name:
            raise TypeError(f"a prim name must be a non-empty string, got {name!r}")
        if name in self._prim_paths:
            raise ValueError(f"prim name {name!r} is already used")
        self._counts[kind] += 1
        self._prim_paths.append(name)
        return len(self._prim_paths) - 1

    # ----------------------------------------------------------------- primitives

    def sphere(
        self,
        center=(0.0, 0.0, 0.0),
        radius: float = 1.0,
        *,
        material: str | None = None,
        transform=None,
        keep_transform: bool = False,
        name: str | None = None,
    ) -> "SceneBuilder":
        """Add a sphere of ``radius`` about ``center``, then mapped by ``transform``.

        ``transform`` is an affine 4x4 object-to-world matrix (column
        vectors). Under a similarity the result is a world-space sphere;
        under any other transform (or with ``keep_transform``, which the
        compiler applies to textured spheres so that their (u, v) turn with
        them) it is an ellipsoid: the unit sphere mapped by
        ``transform @ translate(center) @ scale(radius)``.
        """
        center = _vector(center, "sphere center")
        radius = _number(radius, "sphere radius", minimum=0.0, inclusive=False)
        matrix = np.eye(4)
        matrix[:3, 3] = center
        if transform is not None:
            matrix = _affine(transform, "sphere transform") @ matrix
        table, columns = scene_rules.sphere_row(matrix, radius, keep_transform)
        material_row, prim = self._register("sphere", name, material)
        self._rows[table].append(dict(columns, material=material_row, prim=prim))
        return self

    def plane(
        self,
        center=(0.0, 0.0, 0.0),
        *,
        half_u=None,
        half_v=None,
        width: float | None = None,
        length: float | None = None,
        normal=None,
        material: str | None = None,
        name: str | None = None,
    ) -> "SceneBuilder":
        """Add a bounded plane: the parallelogram ``center + a*half_u + b*half_v``, |a|, |b| <= 1.

        Give either the two half-axes ``half_u`` and ``half_v`` (``normal``,
        the outward side, defaults to their right-handed cross product), or a
        ``width`` by ``length`` rectangle and its ``normal``. The rectangle
        is laid out as USD lays out a Plane whose axis is nearest to
        ``normal``: for normal +Y (axis ``"Y"``) ``width`` runs along X and
        ``length`` along Z; a tilted normal tilts both by the smallest
        rotation from that axis.
        """
        center = _vector(center, "plane center")
        by_axes = half_u is not None or half_v is not None
        by_size = width is not None or length is not None
        if by_axes == by_size:
            raise TypeError("plane(): give either half_u and half_v, or width, length and normal")
        if by_axes:
            if half_u is None or half_v is None:
                raise TypeError("plane(): give both half_u and half_v")
            u, v = _vector(half_u, "plane half_u"), _vector(half_v, "plane half_v")
            spanned = np.cross(u, v)
            if np.linalg.norm(spanned) <= 1e-12 * np.linalg.norm(u) * np.linalg.norm(v):
                raise ValueError(f"plane: half_u {tuple(u)} and half_v {tuple(v)} must span a parallelogram (not be parallel)")
            n = _unit(spanned if normal is None else normal, "plane normal")
            for axis, label in ((u, "half_u"), (v, "half_v")):
                if abs(np.dot(n, axis)) > _PERPENDICULAR_TOLERANCE * np.linalg.norm(axis):
                    raise ValueError(f"plane: the normal {tuple(n)} must be perpendicular to {label} {tuple(axis)}")
        else:
            if width is None or length is None or normal is None:
                raise TypeError("plane(): give width, length and normal together")
            width = _number(width, "plane width", minimum=0.0, inclusive=False)
            length = _number(length, "plane length", minimum=0.0, inclusive=False)
            n = _unit(normal, "plane normal")
            u, v = _rectangle_axes(n, width, length)
        material_row, prim = self._register("plane", name, material)
        self._rows["planes"].append(dict(center=center, half_u=u, half_v=v, normal=n, material=material_row, prim=prim))
        return self

    def mesh(
        self,
        points,
        triangles,
        *,
        normals=None,
        st=None,
        material: str | None = None,
        transform=None,
        name: str | None = None,
    ) -> "SceneBuilder":
        """Add a triangle mesh: ``points`` ``(V, 3)`` and ``triangles`` ``(T, 3)`` indices into them.

        Each triangle's corners run counter-clockwise seen from its outward
        side, as in a USD mesh of ``orientation = rightHanded``. ``normals``
        ``(V, 3)`` are smooth shading normals at the points (interpolated
        across each triangle; without them the mesh is flat-shaded) and ``st``
        ``(V, 2)`` texture coordinates at the points. ``transform`` maps the
        mesh to the world (a mirroring one keeps the outward side, as the
        compiler does). A triangle without area is an error here; the
        compiler drops it with a warning.
        """
        p = _array(points, "mesh points", (None, 3))
        if len(p) < 3:
            raise ValueError(f"mesh points: a mesh needs at least 3 points, got {len(p)}")
        corners = _indices(triangles, len(p))
        matrix = np.eye(4) if transform is None else _affine(transform, "mesh transform")
        if scene_rules.winding_flips(False, matrix[:3, :3]):  # counter-clockwise seen from the outward side
            corners = scene_rules.outward_corners(corners)
        vertices = scene_rules.world_points(p, matrix)[corners]
        unit, has_area = ir.geometric_normals(vertices)
        if not np.all(has_area):
            raise ValueError(f"mesh triangles: triangle {int(np.flatnonzero(~has_area)[0])} has no area (its corners are collinear)")
        columns = {"vertices": vertices}
        if normals is not None:
            shading = scene_rules.world_normals(_array(normals, "mesh normals", (len(p), 3)), matrix)
            if shading is None:
                raise ValueError("mesh normals must be non-zero vectors")
            columns["normals"] = shading[corners]
        if st is not None:
            columns["st"] = _array(st, "mesh st", (len(p), 2))[corners]
        material_row, prim = self._register("mesh", name, material)
        count = len(vertices)
        columns.update(material=np.full(count, material_row, np.int32), prim=np.full(count, prim, np.int32))
        self._mesh_blocks.append((columns, scene_rules.flat_fallbacks(unit)))
        return self

    # ----------------------------------------------------------------- lights

    def point_light(self, position, *, color=(1.0, 1.0, 1.0), intensity: float = 1.0, radius: float = 0.0,
                    name: str | None = None) -> "SceneBuilder":
        """Add a point light (USD's SphereLight) at ``position``; Il = ``color * intensity``.

        ``radius`` is kept in the IR (for soft shadows) but does not change
        Whitted's hard shadows.
        """
        position = _vector(position, "point_light position")
        il = _intensity(color, intensity, "point_light")
        radius = _number(radius, "point_light radius", minimum=0.0)
        self._lights.append(scene_rules.light_row("point", position=position, color=il, radius=radius, prim=self._add_prim("light", name)))
        return self

    def distant_light(self, towards_light, *, color=(1.0, 1.0, 1.0), intensity: float = 1.0,
                      name: str | None = None) -> "SceneBuilder":
        """Add a distant light shining from direction ``towards_light`` (towards the light, any length)."""
        direction = _unit(towards_light, "distant_light towards_light")
        il = _intensity(color, intensity, "distant_light")
        self._lights.append(scene_rules.light_row("distant", direction=direction, color=il, prim=self._add_prim("light", name)))
        return self

    # ----------------------------------------------------------------- camera and settings

    def camera(self, eye, target, *, up=(0.0, 1.0, 0.0), vertical_fov: float = 40.0,
               view_plane_distance: float = 1.0, name: str = "/Camera") -> "SceneBuilder":
        """A perspective camera at ``eye`` looking at ``target``.

        ``vertical_fov`` is the full vertical angle in degrees; the horizontal
        angle follows the image's aspect ratio (known at :meth:`build`). The
        view plane, drawn in the process simulation, sits
        ``view_plane_distance`` in front of the eye (a USD camera puts it at
        the focal length, in tenths of a scene unit).
        """
        eye, target, up = _vector(eye, "camera eye"), _vector(target, "camera target"), _vector(up, "camera up")
        forward = target - eye
        if not forward.any():
            raise ValueError("camera: eye and target must differ")
        if np.linalg.norm(np.cross(forward, up)) <= 1e-12 * np.linalg.norm(forward) * np.linalg.norm(up):
            raise ValueError(f"camera: up {tuple(up)} must not be parallel to the viewing direction {tuple(forward)}")
        fov = _number(vertical_fov, "camera vertical_fov", minimum=0.0, inclusive=False)
        if fov >= 180:
            raise ValueError(f"camera vertical_fov must be below 180 degrees, got {vertical_fov}")
        distance = _number(view_plane_distance, "camera view_plane_distance", minimum=0.0, inclusive=False)
        if not isinstance(name, str):
            raise TypeError(f"camera name must be a string, got {name!r}")
        self._camera = dict(eye=eye, target=target, up=up, vertical_fov_deg=fov, distance=distance, prim=name)
        return self

    def settings(self, **options) -> "SceneBuilder":
        """Set render settings by the command line's names (see :mod:`whitted.options`).

        ``width``, ``height``, ``spp``, ``depth``, ``seed``, ``shadow_rule``,
        ``background``, ``ambient``, ``texture_filter``; give ``width`` and
        ``height`` together.
        """
        changes = settings_changes(**options)
        if (changes.get("width") is None) != (changes.get("height") is None):
            raise ValueError("settings(): give width and height together (a built scene has no aspect ratio to keep)")
        settings = self._settings.replace(**changes)
        ir.validate_settings(settings)
        self._settings = settings
        return self

    # ----------------------------------------------------------------- build

    def build(self) -> ir.SceneIR:
        """The validated scene (raises ``ValueError`` without a camera)."""
        if self._camera is None:
            raise ValueError("the scene has no camera: call camera(eye, target) before build()")
        s = self._settings
        c = dict(self._camera)
        prim = c.pop("prim")
        camera = dataclasses.replace(ir.look_at_camera(aspect=s.width / s.height, **c), prim=prim)
        tables = {table: _table(table, rows) for table, rows in self._rows.items()}
        tables["triangles"] = ir.make_table("triangles", **scene_rules.joined_blocks("triangles", self._mesh_blocks)) if self._mesh_blocks else None
        tables["lights"] = scene_rules.lights_table(self._lights)
        return ir.make_scene(
            camera=camera,
            settings=s,
            materials=self._material_table(),
            prim_paths=tuple(self._prim_paths),
            source=self._source,
            **tables,
        )

    def _material_table(self) -> ir.Materials:
        names = list(self._material_rows) or [DEFAULT_MATERIAL_NAME]  # the compiler's table is never empty
        rows = [self._declared.get(n, DEFAULT_MATERIAL) for n in names]
        columns = {key: [row[key] for row in rows] for key in DEFAULT_MATERIAL if key != "fresnel"}
        columns["fresnel"] = [ir.FRESNEL_MODES.index(row["fresnel"]) for row in rows]
        return ir.make_table("materials", names=tuple(names), **columns)


# --------------------------------------------------------------------------- checks and geometry


def _table(name: str, rows: list[dict]):
    """IR table ``name`` of ``rows`` (column name -> value), or ``None`` without rows."""
    return ir.make_table(name, **{column: [row[column] for row in rows] for column in ir.columns_of(ir.TABLES[name])}) if rows else None


def _array(value, what: str, shape: tuple) -> np.ndarray:
    """A finite float64 array of ``shape`` (``None`` for any length)."""
    try:
        a = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError(f"{what} must be an array of numbers") from None
    if a.ndim != len(shape) or any(want is not None and got != want for got, want in zip(a.shape, shape)):
        expected = " x ".join("N" if want is None else str(want) for want in shape)
        raise ValueError(f"{what} must have shape {expected}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{what} must be finite numbers")
    return a


def _indices(value, point_count: int) -> np.ndarray:
    """``(T, 3)`` int64 point indices of triangles, each in ``0 .. point_count - 1``."""
    a = np.asarray(value)
    if a.ndim != 2 or a.shape[1] != 3 or len(a) == 0 or not np.issubdtype(a.dtype, np.integer):
        raise ValueError(f"mesh triangles must be a T x 3 array of integer point indices (T >= 1), got shape {a.shape} of {a.dtype}")
    if a.min() < 0 or a.max() >= point_count:
        raise ValueError(f"mesh triangles: indices must lie in 0 .. {point_count - 1}, got {a.min()} .. {a.max()}")
    return a.astype(np.int64)


def _vector(value, what: str) -> np.ndarray:
    """``value`` as a finite float64 3-vector."""
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError(f"{what} must be three numbers, got {value!r}") from None
    if array.shape != (3,):
        raise TypeError(f"{what} must be three numbers, got {value!r}")
    if not np.all(np.isfinite(array)):
        raise ValueError(f"{what} must be finite, got {value!r}")
    return array


def _unit(value, what: str) -> np.ndarray:
    vector = _vector(value, what)
    length = np.linalg.norm(vector)
    if length == 0:
        raise ValueError(f"{what} must be a non-zero vector")
    return vector / length


def _number(value, what: str, *, minimum: float, inclusive: bool = True) -> float:
    """``value`` as a finite float, at least (or above) ``minimum``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise TypeError(f"{what} must be a number, got {value!r}")
    value = float(value)
    if not math.isfinite(value) or value < minimum or (not inclusive and value == minimum):
        raise ValueError(f"{what} must be a finite number {'>=' if inclusive else '>'} {minimum:g}, got {value!r}")
    return value


def _intensity(color, intensity, what: str) -> np.ndarray:
    rgb = _vector(color, f"{what} color")
    if rgb.min() < 0:
        raise ValueError(f"{what} color must be >= 0, got {color!r}")
    return scene_rules.emitted_intensity(rgb, _number(intensity, f"{what} intensity", minimum=0.0))


def _affine(matrix, what: str) -> np.ndarray:
    """A finite, affine, invertible 4x4 matrix (the compiler's rules for a world transform)."""
    try:
        m = np.asarray(matrix, dtype=np.float64)
    except (TypeError, ValueError):
        raise TypeError(f"{what} must be a 4x4 matrix of numbers") from None
    if m.shape != (4, 4):
        raise TypeError(f"{what} must be a 4x4 matrix, got shape {m.shape}")
    problem = affine_problem(m)
    if problem is not None:
        raise ValueError(f"{what} {problem}")
    return m


def _rectangle_axes(normal: np.ndarray, width: float, length: float) -> tuple[np.ndarray, np.ndarray]:
    """Half-axes of a ``width`` x ``length`` rectangle facing unit ``normal``, laid out as USD's Plane.

    The USD axis nearest to ``normal`` gives the width and length directions;
    the smallest rotation from that axis (signed towards ``normal``) to
    ``normal`` tilts them (Rodrigues' formula, exact for an axis normal).
    """
    token = "XYZ"[int(np.argmax(np.abs(normal)))]
    u_axis, v_axis, n_axis = PLANE_AXES[token]
    start = n_axis * np.sign(np.dot(normal, n_axis))
    axis = np.cross(start, normal)
    cosine = float(np.dot(start, normal))  # >= 1/sqrt(3): the nearest axis
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    rotation = np.eye(3) + k + k @ k / (1.0 + cosine)
    return rotation @ (0.5 * width * u_axis), rotation @ (0.5 * length * v_axis)
