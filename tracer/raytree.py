"""Ray trees recorded by the wavefront itself: the process simulation's data.

:class:`RayTreeRecorder` observes :func:`whitted.tracer.wavefront.radiance` and
keeps the very arrays it renders with, so a recorded tree always shows what
the image did. The result is a :class:`RayTree`: one row per ray, flat
arrays, parents before children. The JSON, SVG and PLY writers all read it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .intersect import Hits, hit_records, first_blockers
from .observers import Shading, ShadowRays, TraceObserver
from .rays import Rays
from .scene import RenderScene


@dataclass(frozen=True)
class RayTree:
    """Every ray traced for a set of primary rays (the roots), as rows.

    Ray rows (R of them): ``root`` (which primary ray it descends from),
    ``parent`` (-1 for a root), ``kind`` (index into :data:`RAY_KINDS`),
    ``depth`` (1 for primary rays), ``origin``/``direction`` (world space),
    ``weight`` (the attenuation w_r or w_t applied to its colour on the way
    up; 1 for roots), ``t`` (+inf if it escaped), ``primitive`` (global id,
    -1 if escaped), ``point``/``normal`` (hit point and outward normal, NaN if
    escaped), ``entering``, ``material`` (-1 if escaped), ``local`` (the local
    illumination term; the background for an escaped ray), ``fresnel`` (the
    Fresnel reflectance F used at the hit, 0 without Fresnel, 1 under total
    internal reflection), ``total_internal`` and ``color`` (linear RGB returned
    by the ray's subtree).

    Shadow rows (S): ``shadow_ray`` (the ray whose hit casts it), ``shadow_light``
    (light index), ``shadow_origin``, ``shadow_direction``, ``shadow_length``
    (+inf for distant lights), ``shadow_transmittance`` (the factor S used),
    ``shadow_blocker`` (first primitive in the way, -1 if none) and
    ``shadow_blocker_t``.

    ``hit_records`` maps the rows of rays whose hit a kind records more about
    (today only CSG solids: the spans of each
    operand and of the solid along that ray: the Boolean operation, visible).

    Positions (``origin``, ``point``, ``shadow_origin``) are world coordinates
    in float64: the tracer works camera-relative and the recorder adds the
    scene's ``origin_shift`` back.
    """

    root: np.ndarray
    parent: np.ndarray
    kind: np.ndarray
    depth: np.ndarray
    origin: np.ndarray
    direction: np.ndarray
    weight: np.ndarray
    t: np.ndarray
    primitive: np.ndarray
    point: np.ndarray
    normal: np.ndarray
    entering: np.ndarray
    material: np.ndarray
    local: np.ndarray
    fresnel: np.ndarray
    total_internal: np.ndarray
    color: np.ndarray
    shadow_ray: np.ndarray
    shadow_light: np.ndarray
    shadow_origin: np.ndarray
    shadow_direction: np.ndarray
    shadow_length: np.ndarray
    shadow_transmittance: np.ndarray
    shadow_blocker: np.ndarray
    shadow_blocker_t: np.ndarray
    hit_records: dict  # ray row -> what the hit's kind records about it (see tracer.intersect.hit_records)

    def __len__(self) -> int:
        return len(self.parent)

    def children(self, ray: int) -> np.ndarray:
        """Rows of the rays spawned at ``ray``'s hit, reflected before refracted."""
        rows = np.flatnonzero(self.parent == ray)
        return rows[np.argsort(self.kind[rows], kind="stable")]

    def shadows_of(self, ray: int) -> np.ndarray:
        return np.flatnonzero(self.shadow_ray == ray)

    def roots(self) -> np.ndarray:
        return np.flatnonzero(self.parent < 0)


class RayTreeRecorder(TraceObserver):
    """Observes a trace of ``scene`` and assembles its :class:`RayTree` (see :meth:`build`).

    Besides what the wavefront computes anyway, it finds the first blocker of
    every shadow ray and the CSG spans of every CSG hit: work done only when
    recording, to explain the tree.
    """

    def __init__(self, scene: RenderScene):
        self.scene = scene
        self._count = 0
        self._rays: list[dict] = []
        self._hits: list[dict] = []
        self._shadows: list[dict] = []
        self._pending_shadows: list[ShadowRays] = []  # of the current generation, until its hits arrive
        self._hit_records: dict[int, dict] = {}

    def intersected(self, depth: int, rays: Rays, hits: Hits, seconds: float) -> None:
        self._count += rays.size
        self._rays.append(
            dict(
                ids=rays.id, root=rays.sample, parent=rays.parent, kind=rays.kind, depth=np.full(rays.size, depth),
                origin=rays.origin, direction=rays.direction, weight=rays.attenuation, t=hits.t, primitive=hits.primitive,
            )
        )

    def shadow_rays(self, shadows: ShadowRays, seconds: float) -> None:
        self._pending_shadows.append(shadows)

    def shaded(self, rays: Rays, hits: Hits, shading: Shading) -> None:
        n = rays.size
        self._hits.append(
            dict(
                ids=rays.id, point=shading.point, normal=shading.normal, entering=shading.entering,
                material=shading.material, local=shading.local,
                fresnel=np.zeros(n) if shading.fresnel is None else shading.fresnel,
                total_internal=np.zeros(n, bool) if shading.total_internal is None else shading.total_internal,
            )
        )
        for shadows in self._pending_shadows:
            blocker, blocker_t = first_blockers(self.scene, shadows.origin, shadows.direction, shadows.length, shadows.leaving)
            self._shadows.append(
                dict(
                    ray=rays.id[shadows.rows], light=np.full(len(shadows.rows), shadows.light), origin=shadows.origin,
                    direction=shadows.direction, length=shadows.length, transmittance=shadows.transmittance,
                    blocker=blocker, blocker_t=blocker_t,
                )
            )
        self._pending_shadows = []
        for row, record in hit_records(self.scene, rays.origin, rays.direction, hits).items():
            self._hit_records[int(rays.id[row])] = record

    def build(self, background: np.ndarray | None = None) -> RayTree:
        """The tree of every ray observed; escaped rays return ``background`` (default: the scene's)."""
        background = self.scene.background if background is None else background
        n = self._count
        rays = {key: np.concatenate([g[key] for g in self._rays]) for key in self._rays[0]}
        order = np.argsort(rays["ids"])
        rays = {key: value[order] for key, value in rays.items()}
        point = np.full((n, 3), np.nan)
        normal = np.full((n, 3), np.nan)
        entering = np.zeros(n, bool)
        material = np.full(n, -1)
        local = np.broadcast_to(np.asarray(background, dtype=np.float64), (n, 3)).copy()
        fresnel = np.zeros(n)
        total_internal = np.zeros(n, bool)
        for g in self._hits:
            ids = g["ids"]
            point[ids], normal[ids], entering[ids] = g["point"], g["normal"], g["entering"]
            material[ids], local[ids] = g["material"], g["local"]
            fresnel[ids], total_internal[ids] = g["fresnel"], g["total_internal"]
        shift = self.scene.origin_shift
        point += shift  # render space -> world (NaN rows of escaped rays stay NaN)
        color = returned_colors(rays["parent"], rays["depth"], rays["weight"], local)
        shadow = {
            key: (np.concatenate([g[key] for g in self._shadows]) if self._shadows else np.zeros((0,) + shape))
            for key, shape in (
                ("ray", ()), ("light", ()), ("origin", (3,)), ("direction", (3,)), ("length", ()),
                ("transmittance", ()), ("blocker", ()), ("blocker_t", ()),
            )
        }
        shadow["origin"] = shadow["origin"].astype(np.float64) + shift
        order = np.lexsort((shadow["light"], shadow["ray"])) if len(shadow["ray"]) else np.zeros(0, int)
        return RayTree(
            root=rays["root"], parent=rays["parent"], kind=rays["kind"], depth=rays["depth"],
            origin=rays["origin"].astype(np.float64) + shift, direction=rays["direction"].astype(np.float64),
            weight=rays["weight"].astype(np.float64), t=rays["t"].astype(np.float64), primitive=rays["primitive"],
            point=point, normal=normal, entering=entering, material=material, local=local,
            fresnel=fresnel, total_internal=total_internal, color=color,
            **{f"shadow_{key}": value[order] for key, value in shadow.items()},
            hit_records=dict(self._hit_records),
        )


def returned_colors(parent: np.ndarray, depth: np.ndarray, weight: np.ndarray, base: np.ndarray) -> np.ndarray:
    """Colour returned by each ray's subtree: ``base + sum(child weight * child colour)``.

    Evaluated from the deepest generation up, one generation at a time; this
    is Whitted's recursion ``I = I_local + w_r I_r + w_t I_t`` read backwards.
    """
    color = np.array(base, dtype=np.float64)
    for d in range(int(depth.max(initial=1)), 1, -1):
        rows = np.flatnonzero(depth == d)
        np.add.at(color, parent[rows], weight[rows, None] * color[rows])
    return color
