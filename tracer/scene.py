"""The render-time scene: the IR's arrays cast to one precision, plus derived data.

Everything the hot loop needs is built here, once, from a
:class:`whitted.core.ir.SceneIR` (as pbrt builds its render objects in one place):
arrays in the working dtype, plane dual vectors, one global numbering of the
primitives, and the feature flags that let the tracer skip absent work.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .texture import TextureArrays
from whitted.core.ir import FRESNEL_MODES, LIGHT_POINT, PRIMITIVE_KINDS, SceneIR, Settings, primitive_count

PRECISIONS = {"float64": np.float64, "float32": np.float32}

# Self-intersection offsets are relative to the magnitude of the coordinates:
# a point's rounding error grows with |p|, so a fixed epsilon is too large for
# tiny scenes and too small for large ones. These leave a wide margin over the
# error of the stable intersection formulas (a few ulps).
RELATIVE_OFFSET = {np.float64: 2.0**-32, np.float32: 2.0**-13}


@dataclass(frozen=True)
class SphereArrays:
    center: np.ndarray  # (P, 3)
    radius: np.ndarray  # (P,)


@dataclass(frozen=True)
class EllipsoidArrays:
    linear: np.ndarray  # (P, 3, 3) world-to-object linear part
    translation: np.ndarray  # (P, 3) world-to-object translation


@dataclass(frozen=True)
class PlaneArrays:
    center: np.ndarray  # (P, 3)
    normal: np.ndarray  # (P, 3) unit outward normal
    dual_u: np.ndarray  # (P, 3) (p - center) . dual_u = a, the coordinate along half_u
    dual_v: np.ndarray  # (P, 3)
    offset: np.ndarray  # (P,) center . normal, the plane's distance from the origin
    center_u: np.ndarray  # (P,) center . dual_u
    center_v: np.ndarray  # (P,) center . dual_v


@dataclass(frozen=True)
class CsgArrays:
    """The IR's CSG table plus its leaves as unit spheres, like :class:`EllipsoidArrays`."""

    table: object  # whitted.core.ir.Csg (node structure, integer arrays)
    leaves: EllipsoidArrays  # world-to-object maps of the leaves
    leaf_material: np.ndarray  # (L,)


@dataclass(frozen=True)
class MaterialArrays:
    diffuse_color: np.ndarray  # (M, 3)
    ka: np.ndarray
    kd: np.ndarray
    ks: np.ndarray
    specular_exponent: np.ndarray
    kr: np.ndarray
    kt: np.ndarray
    ior: np.ndarray
    schlick: np.ndarray  # (M,) bool


@dataclass(frozen=True)
class LightArrays:
    is_point: np.ndarray  # (L,) bool
    position: np.ndarray  # (L, 3)
    direction: np.ndarray  # (L, 3) towards the light (distant lights)
    color: np.ndarray  # (L, 3)


@dataclass(frozen=True)
class RenderScene:
    """An IR scene ready to trace. Build it with :func:`build_render_scene`."""

    dtype: type
    settings: Settings
    camera_eye: np.ndarray
    camera_forward: np.ndarray
    window_origin: np.ndarray
    window_u: np.ndarray
    window_v: np.ndarray
    orthographic: bool
    spheres: SphereArrays | None
    ellipsoids: EllipsoidArrays | None
    planes: PlaneArrays | None
    csg: CsgArrays | None
    kind_offsets: dict  # kind -> first global primitive id
    kind_counts: dict  # kind -> number of primitives (a CSG solid counts once)
    primitive_material: np.ndarray  # (NP,) material row of each global primitive
    primitive_prim: np.ndarray  # (NP,) index into prim_paths
    prim_paths: tuple
    materials: MaterialArrays
    lights: LightArrays | None
    ambient: np.ndarray  # (3,)
    background: np.ndarray  # (3,)
    transmissive_shadows: bool
    any_reflection: bool
    any_refraction: bool
    relative_offset: float
    textures: object = None  # tracer.texture.TextureArrays, if the scene has textures
    material_textures: object = None  # whitted.core.ir.MaterialTextures
    cone_spread: float = 0.0  # ray-cone widening per unit distance (pixel size over eye distance)
    cone_width: float = 0.0  # ray-cone width at the primary rays' origin


def hits_by_kind(scene: "RenderScene", primitive: np.ndarray):
    """Yield ``(kind, mask, index)`` for each kind with hits: which rows, and their index within the kind."""
    for kind, first in scene.kind_offsets.items():
        mask = (primitive >= first) & (primitive < first + scene.kind_counts[kind])
        if np.any(mask):
            yield kind, mask, primitive[mask] - first


def _plane_duals(half_u: np.ndarray, half_v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Dual basis of each parallelogram: ``dual_u . half_u = 1``, ``dual_u . half_v = 0``."""
    n = np.cross(half_u, half_v)
    dual_u = np.cross(half_v, n)
    dual_v = np.cross(n, half_u)
    dual_u /= np.einsum("ij,ij->i", dual_u, half_u)[:, None]
    dual_v /= np.einsum("ij,ij->i", dual_v, half_v)[:, None]
    return dual_u, dual_v


def build_render_scene(ir: SceneIR, precision: str = "float64") -> RenderScene:
    """Cast ``ir`` to ``precision`` (``"float64"`` or ``"float32"``) and derive render data."""
    if precision not in PRECISIONS:
        raise ValueError(f"precision must be one of {', '.join(PRECISIONS)}, got {precision!r}")
    dtype = PRECISIONS[precision]

    def cast(array) -> np.ndarray:
        return np.ascontiguousarray(array, dtype=dtype)

    offsets: dict[str, int] = {}
    counts: dict[str, int] = {}
    materials: list[np.ndarray] = []
    prims: list[np.ndarray] = []
    count = 0
    for kind in PRIMITIVE_KINDS:
        table = getattr(ir, kind)
        if table is not None:
            offsets[kind] = count
            counts[kind] = primitive_count(table)
            count += counts[kind]
            # A CSG hit takes the material of the leaf it hit (see hit_materials).
            materials.append(table.material if kind != "csg" else table.leaf_material[table.node_leaf[table.first_node].clip(0)])
            prims.append(table.prim)

    spheres = ellipsoids = planes = None
    if ir.spheres is not None:
        spheres = SphereArrays(cast(ir.spheres.center), cast(ir.spheres.radius))
    if ir.ellipsoids is not None:
        w2o = ir.ellipsoids.world_to_object
        ellipsoids = EllipsoidArrays(cast(w2o[:, :3, :3]), cast(w2o[:, :3, 3]))
    if ir.planes is not None:
        dual_u, dual_v = _plane_duals(ir.planes.half_u, ir.planes.half_v)
        center, normal = ir.planes.center, ir.planes.normal
        planes = PlaneArrays(
            cast(center),
            cast(normal),
            cast(dual_u),
            cast(dual_v),
            offset=cast(np.einsum("ij,ij->i", center, normal)),
            center_u=cast(np.einsum("ij,ij->i", center, dual_u)),
            center_v=cast(np.einsum("ij,ij->i", center, dual_v)),
        )

    csg = None
    if ir.csg is not None:
        w2o = ir.csg.leaf_world_to_object
        csg = CsgArrays(ir.csg, EllipsoidArrays(cast(w2o[:, :3, :3]), cast(w2o[:, :3, 3])), ir.csg.leaf_material)

    m = ir.materials
    used = ir.used_materials()
    material_arrays = MaterialArrays(
        diffuse_color=cast(m.diffuse_color),
        ka=cast(m.ka),
        kd=cast(m.kd),
        ks=cast(m.ks),
        specular_exponent=cast(m.specular_exponent),
        kr=cast(m.kr),
        kt=cast(m.kt),
        ior=cast(m.ior),
        schlick=m.fresnel == FRESNEL_MODES.index("schlick"),
    )
    lights = None
    if ir.lights is not None:
        lights = LightArrays(
            is_point=ir.lights.kind == LIGHT_POINT,
            position=cast(ir.lights.position),
            direction=cast(ir.lights.direction),
            color=cast(ir.lights.color),
        )
    camera = ir.camera
    features = ir.features
    pixel = float(np.linalg.norm(camera.window_u)) / ir.settings.width
    if camera.projection == "orthographic":
        cone_spread, cone_width = 0.0, pixel
    else:
        centre = camera.window_origin + 0.5 * (camera.window_u + camera.window_v)
        cone_spread, cone_width = pixel / float(np.linalg.norm(centre - camera.eye)), 0.0
    return RenderScene(
        dtype=dtype,
        settings=ir.settings,
        camera_eye=cast(camera.eye),
        camera_forward=cast(camera.forward),
        window_origin=cast(camera.window_origin),
        window_u=cast(camera.window_u),
        window_v=cast(camera.window_v),
        orthographic=camera.projection == "orthographic",
        spheres=spheres,
        ellipsoids=ellipsoids,
        planes=planes,
        csg=csg,
        kind_offsets=offsets,
        kind_counts=counts,
        primitive_material=np.concatenate(materials) if materials else np.zeros(0, np.int32),
        primitive_prim=np.concatenate(prims) if prims else np.zeros(0, np.int32),
        prim_paths=ir.prim_paths,
        materials=material_arrays,
        lights=lights,
        ambient=cast(ir.settings.ambient),
        background=cast(ir.settings.background),
        transmissive_shadows=ir.settings.shadow_rule == "transmissive",
        any_reflection="reflection" in features,
        any_refraction="refraction" in features and bool(np.any(m.kt[used] > 0)),
        relative_offset=RELATIVE_OFFSET[dtype],
        textures=None if ir.textures is None else TextureArrays.build(ir.textures),
        material_textures=ir.material_textures,
        cone_spread=cone_spread,
        cone_width=cone_width,
    )
