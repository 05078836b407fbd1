"""Surface parameterizations (u, v) in [0, 1]^2, each kind's from its module in :mod:`whitted.tracer.shapes`.

* **Bounded plane**: from its own axes over its extent (:mod:`.shapes.plane`).
* **Sphere and ellipsoid**: longitude and latitude of the point on the
  object-space unit sphere, poles on its Y axis (:mod:`.shapes.sphere`).
* **CSG**: the parameterization of the operand that was hit.
* **Triangle**: the mesh's st at the corners, interpolated with the hit's
  barycentric coordinates (without st: the barycentric coordinates
  themselves); ``uv_per_world`` is ``sqrt(st area / world area)`` of the
  triangle (:mod:`.shapes.triangles`).

Each also gives ``uv_per_world``, the rate of change of (u, v) per scene unit
on the surface (an average over both directions), used to turn a ray's
footprint into texture space.
"""

from __future__ import annotations

import numpy as np

from .intersect import Hits
from .scene import RenderScene, hits_by_kind
from .shapes import SHAPES


def surface_uv(scene: RenderScene, hits: Hits, points: np.ndarray):
    """``(uv (N, 2), uv_per_world (N,), object_point (N, 3), object_per_world (N,))`` for real hits.

    ``object_point`` is the point in the primitive's object space (the unit
    sphere for spheres, ellipsoids and CSG operands; the plane's ``(a, b, 0)``),
    used by solid textures; ``object_per_world`` converts lengths on the
    surface from scene units to object-space units.
    """
    n = points.shape[0]
    uv = np.zeros((n, 2), dtype=points.dtype)
    rate = np.ones(n, dtype=points.dtype)
    object_point = np.zeros_like(points)
    object_rate = np.ones(n, dtype=points.dtype)
    for kind, mask, index in hits_by_kind(scene, hits.primitive):
        uv[mask], rate[mask], object_point[mask], object_rate[mask] = SHAPES[kind].uv(
            scene.primitives[kind], index, hits.subset(mask), points[mask]
        )
    return uv, rate, object_point, object_rate
