"""Per-hit material coefficients where textures feed them (Od, ks, kr).

The texture's value *replaces* the coefficient it is connected to, as in
USD: a texture on the diffuse colour gives Od, so ``kd * Od`` is modulated
by the image. A float slot (ks, kr) takes one channel (the mean of r, g, b
for an ``rgb`` connection).

Footprints come from ray cones (Akenine-Moller et al., 2019): every primary
ray is a cone as wide as its pixel where it crosses the view plane; the cone
keeps its spread through reflections and refractions (curvature is ignored),
and its width at a hit, divided by the cosine of the incidence angle, is the
side of the square the area filter averages over.
"""

from __future__ import annotations

import numpy as np

from whitted.core.ir import TEXTURE_CHANNELS, TEXTURE_SLOTS

from .intersect import Hits
from .scene import RenderScene
from .uv import surface_uv

MIN_COSINE = 0.05  # grazing hits: cap the footprint's stretch at 20 times its width


def footprint_widths(scene: RenderScene, width_at_origin: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Cone widths (scene units) at distance ``t`` along rays that start ``width_at_origin`` wide."""
    return width_at_origin + scene.cone_spread * t


def textured_coefficients(scene: RenderScene, material: np.ndarray, hits: Hits, points: np.ndarray, normals: np.ndarray, directions: np.ndarray, widths: np.ndarray):
    """``(od (N, 3), ks (N,), kr (N,))`` with textures applied, for real hits."""
    m = scene.materials
    od = m.diffuse_color[material].copy()
    ks = m.ks[material].copy()
    kr = m.kr[material].copy()
    bindings = scene.material_textures
    involved = np.isin(material, bindings.material)
    if not np.any(involved):
        return od, ks, kr
    rows = np.flatnonzero(involved)
    uv, uv_per_world, object_point, object_per_world = surface_uv(scene, hits.subset(rows), points[rows])
    cosine = np.maximum(np.abs(np.einsum("nk,nk->n", directions[rows], normals[rows])), MIN_COSINE)
    footprint_world = widths[rows] / cosine
    footprint = {"uv": footprint_world * uv_per_world, "object": footprint_world * object_per_world, "world": footprint_world}
    for material_row, slot, texture, channel in zip(bindings.material, bindings.slot, bindings.texture, bindings.channel):
        mine = material[rows] == material_row
        if not np.any(mine):
            continue
        value = scene.textures.evaluate(
            int(texture), uv[mine], {k: v[mine] for k, v in footprint.items()}, object_point[mine], points[rows][mine] + scene.origin_shift,
            scene.settings.texture_filter,
        )
        target = rows[mine]
        name = TEXTURE_CHANNELS[channel]
        rgb = value[:, :3] if name == "rgb" else np.repeat(value[:, TEXTURE_CHANNELS.index(name), None], 3, axis=1)
        scalar = rgb.mean(axis=1)
        if TEXTURE_SLOTS[slot] == "diffuse":
            od[target] = rgb
        elif TEXTURE_SLOTS[slot] == "ks":
            ks[target] = scalar
        else:
            kr[target] = np.clip(scalar, 0, 1 - m.kt[material[target]])
    return od.astype(scene.dtype, copy=False), ks.astype(scene.dtype, copy=False), kr.astype(scene.dtype, copy=False)
