"""The render-time scene: the IR's arrays cast to one precision, plus derived data.

Everything the hot loop needs is built here, once, from a
:class:`whitted.core.ir.SceneIR` (as pbrt builds its render objects in one place):
arrays in the working dtype (each primitive kind's from its module in
:mod:`whitted.tracer.shapes`), one global numbering of the primitives, and the
feature flags that let the tracer skip absent work.

The render scene is *camera-relative*: the whole world is moved by minus the
eye, in float64, before anything is cast to the working dtype
(:attr:`RenderScene.origin_shift`). Rounding errors then grow with the
distance from the eye instead of the distance from the world's origin, so a
scene far from the origin renders as it does at the origin, and float32
keeps its precision where the camera looks. Values that leave the tracer
(ray trees, world-space textures) are moved back by ``origin_shift``.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from whitted.core.ir import Lights, Materials, SceneIR, Settings, cast_table

from .bvh import BVH, BVH_MIN_PRIMITIVES, build_bvh
from .lights import light_kind
from .shapes import SHAPES
from .texture import TextureArrays

PRECISIONS = {"float64": np.float64, "float32": np.float32}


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
    primitives: dict  # IR table name -> the render arrays of its shape (tracer.shapes), kinds present only
    kind_offsets: dict  # kind -> first global primitive id
    kind_counts: dict  # kind -> number of primitives (a CSG solid counts once)
    prim_paths: tuple
    materials: Materials  # the IR's table, float columns in the working dtype
    lights: Lights | None  # the IR's light table, float columns in the working dtype (kinds: tracer.lights)
    ambient: np.ndarray  # (3,)
    background: np.ndarray  # (3,)
    transmissive_shadows: bool
    any_reflection: bool
    any_refraction: bool
    textures: object = None  # tracer.texture.TextureArrays, if the scene has textures
    material_textures: object = None  # whitted.core.ir.MaterialTextures
    cone_spread: float = 0.0  # ray-cone widening per unit distance (pixel size over eye distance)
    cone_width: float = 0.0  # ray-cone width at the primary rays' origin
    origin_shift: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(3))
    """(3,) float64: world position of the render scene's origin (the eye); world = render + origin_shift."""
    bvh: BVH | None = None
    """The BVH over all primitives (global ids), or ``None``: rays test every primitive (see :mod:`whitted.tracer.intersect`)."""


def hits_by_kind(scene: "RenderScene", primitive: np.ndarray):
    """Yield ``(kind, mask, index)`` for each kind with hits: which rows, and their index within the kind."""
    for kind, first in scene.kind_offsets.items():
        mask = (primitive >= first) & (primitive < first + scene.kind_counts[kind])
        if np.any(mask):
            yield kind, mask, primitive[mask] - first


def bvh_of(primitives: dict, dtype: type) -> BVH:
    """The BVH of the render arrays ``primitives`` (kind -> arrays, in global-id order), from each kind's boxes."""
    boxes = [SHAPES[kind].bounds(arrays) for kind, arrays in primitives.items()]
    lo = np.concatenate([np.asarray(lo, dtype) for lo, _ in boxes])
    hi = np.concatenate([np.asarray(hi, dtype) for _, hi in boxes])
    return build_bvh(lo, hi)


def build_render_scene(
    ir: SceneIR, precision: str = "float64", *, camera_relative: bool = True, accelerate: bool | None = None
) -> RenderScene:
    """Cast ``ir`` to ``precision`` (``"float64"`` or ``"float32"``) and derive render data.

    With ``camera_relative`` (the default, and what every render and trace
    uses) the render scene's origin is the eye; ``False`` keeps world
    coordinates (``origin_shift`` zero), for code that works on the render
    arrays directly with world-space rays. ``accelerate`` builds a BVH
    (``True``), none (``False``), or one for scenes of at least
    :data:`whitted.tracer.bvh.BVH_MIN_PRIMITIVES` primitives (``None``);
    the images are the same either way.
    """
    if precision not in PRECISIONS:
        raise ValueError(f"precision must be one of {', '.join(PRECISIONS)}, got {precision!r}")
    dtype = PRECISIONS[precision]

    def cast(array) -> np.ndarray:
        return np.ascontiguousarray(array, dtype=dtype)

    camera = ir.camera
    shift = np.array(camera.eye, dtype=np.float64) if camera_relative else np.zeros(3)
    primitives: dict[str, object] = {}
    offsets: dict[str, int] = {}
    counts: dict[str, int] = {}
    count = 0
    for kind, shape in SHAPES.items():
        table = getattr(ir, kind)
        if table is not None:
            primitives[kind] = shape.build(shape.translated(table, shift), dtype)
            offsets[kind] = count
            counts[kind] = shape.count(primitives[kind])
            count += counts[kind]

    m = ir.materials
    used = ir.used_materials()
    material_arrays = cast_table(m, dtype)
    lights = None
    if ir.lights is not None:
        for code in np.unique(ir.lights.kind):
            light_kind(code)  # a clear error for a kind no module traces
        lights = cast_table(dataclasses.replace(ir.lights, position=ir.lights.position - shift), dtype)
    features = ir.features
    window_origin = camera.window_origin - shift  # float64, before the cast: the window's offset from the eye
    pixel = float(np.linalg.norm(camera.window_u)) / ir.settings.width
    if camera.projection == "orthographic":
        cone_spread, cone_width = 0.0, pixel
    else:
        centre = window_origin + 0.5 * (camera.window_u + camera.window_v)
        cone_spread, cone_width = pixel / float(np.linalg.norm(centre)), 0.0
    return RenderScene(
        dtype=dtype,
        settings=ir.settings,
        camera_eye=cast(camera.eye - shift),
        camera_forward=cast(camera.forward),
        window_origin=cast(window_origin),
        window_u=cast(camera.window_u),
        window_v=cast(camera.window_v),
        orthographic=camera.projection == "orthographic",
        primitives=primitives,
        kind_offsets=offsets,
        kind_counts=counts,
        prim_paths=ir.prim_paths,
        materials=material_arrays,
        lights=lights,
        ambient=cast(ir.settings.ambient),
        background=cast(ir.settings.background),
        transmissive_shadows=ir.settings.shadow_rule == "transmissive",
        any_reflection="reflection" in features,
        any_refraction="refraction" in features and bool(np.any(m.kt[used] > 0)),
        textures=None if ir.textures is None else TextureArrays.build(ir.textures),
        material_textures=ir.material_textures,
        cone_spread=cone_spread,
        cone_width=cone_width,
        origin_shift=shift,
        bvh=bvh_of(primitives, dtype) if count and (accelerate or (accelerate is None and count >= BVH_MIN_PRIMITIVES)) else None,
    )
