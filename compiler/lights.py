"""UsdLux lights to the IR light table.

* ``SphereLight`` -> a point light at the sphere's centre (the radius is kept
  for soft shadows).
* ``DistantLight`` -> a directional light; USD's distant light shines along
  its local -Z, so the direction *towards* the light is its world +Z.

The intensity Il is USD's emitted radiance: ``color * intensity * 2**exposure``,
times the blackbody colour of ``colorTemperature`` when
``enableColorTemperature`` is on. Whitted's model has no distance falloff.
"""

from __future__ import annotations

import math

import numpy as np
from pxr import Usd, UsdLux

from whitted.ir import LIGHT_DISTANT, LIGHT_POINT, Lights

from .diagnostics import Collector
from .geometry import PrimitiveTables
from .stage import TIME
from .transforms import similarity_scale, world_matrix


def light_intensity(prim: Usd.Prim, collector: Collector) -> np.ndarray | None:
    """Linear RGB intensity Il of a UsdLux light, or ``None`` after an error."""
    light = UsdLux.LightAPI(prim)
    intensity = light.GetIntensityAttr().Get(TIME)
    exposure = light.GetExposureAttr().Get(TIME)
    color = light.GetColorAttr().Get(TIME)
    ok = True
    for name, value in (("inputs:intensity", intensity), ("inputs:exposure", exposure)):
        if value is None or not math.isfinite(value):
            collector.error_at(prim, "must be a finite number", name, value)
            ok = False
    if intensity is not None and math.isfinite(intensity) and intensity < 0:
        collector.error_at(prim, "must be >= 0", "inputs:intensity", intensity)
        ok = False
    rgb = np.array(color, dtype=np.float64)
    if rgb.shape != (3,) or not np.all(np.isfinite(rgb)) or np.any(rgb < 0):
        collector.error_at(prim, "colour must be three finite values >= 0", "inputs:color", tuple(color))
        ok = False
    if not ok:
        return None
    if light.GetEnableColorTemperatureAttr().Get(TIME):
        kelvin = light.GetColorTemperatureAttr().Get(TIME)
        rgb = rgb * np.array(UsdLux.BlackbodyTemperatureAsRgb(kelvin), dtype=np.float64)
    return rgb * intensity * 2.0**exposure


def add_light(prim: Usd.Prim, rows: list[tuple], tables: PrimitiveTables, collector: Collector) -> bool:
    """Append a supported light to ``rows``; return False for unsupported types."""
    if prim.IsA(UsdLux.SphereLight):
        kind = LIGHT_POINT
    elif prim.IsA(UsdLux.DistantLight):
        kind = LIGHT_DISTANT
    else:
        return False
    color = light_intensity(prim, collector)
    matrix = world_matrix(prim, collector)
    if color is None or matrix is None:
        return True
    position = np.zeros(3)
    direction = np.zeros(3)
    radius = 0.0
    if kind == LIGHT_POINT:
        position = matrix[:3, 3].copy()
        radius = float(UsdLux.SphereLight(prim).GetRadiusAttr().Get(TIME) or 0.0)
        radius *= similarity_scale(matrix[:3, :3]) or float(np.cbrt(abs(np.linalg.det(matrix[:3, :3]))))
    else:
        towards = matrix[:3, :3] @ np.array([0.0, 0.0, 1.0])
        direction = towards / np.linalg.norm(towards)
    rows.append((kind, position, direction, color, radius, tables.prim_index(prim)))
    return True


def build_lights(rows: list[tuple]) -> Lights | None:
    if not rows:
        return None
    kind, position, direction, color, radius, prim = zip(*rows)
    return Lights(
        kind=np.array(kind, dtype=np.int8),
        position=np.array(position, dtype=np.float64),
        direction=np.array(direction, dtype=np.float64),
        color=np.array(color, dtype=np.float64),
        radius=np.array(radius, dtype=np.float64),
        prim=np.array(prim, dtype=np.int32),
    )
