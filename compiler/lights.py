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

import numpy as np
from pxr import Usd, UsdLux

from whitted.core.affine import similarity_scale
from whitted.core.ir import Lights
from whitted.core.scene_rules import emitted_intensity, light_row, lights_table

from .diagnostics import Collector
from .geometry import PrimitiveTables
from .values import read
from .transforms import world_matrix


def light_intensity(prim: Usd.Prim, collector: Collector) -> np.ndarray | None:
    """Linear RGB intensity Il of a UsdLux light, or ``None`` after an error."""
    intensity = read(prim, "inputs:intensity", "float", collector, 1.0)
    exposure = read(prim, "inputs:exposure", "float", collector, 0.0)
    color = read(prim, "inputs:color", "color3", collector, (1.0, 1.0, 1.0))
    if intensity is None or exposure is None or color is None:
        return None
    if intensity < 0:
        collector.error_at(prim, "intensity must be >= 0", "inputs:intensity", intensity)
        return None
    if any(c < 0 for c in color):
        collector.error_at(prim, "colour must be three values >= 0", "inputs:color", tuple(color))
        return None
    if not -64 <= exposure <= 64:
        collector.error_at(prim, "exposure must be from -64 to 64 (stops)", "inputs:exposure", exposure)
        return None
    rgb = np.array(color, dtype=np.float64)
    if read(prim, "inputs:enableColorTemperature", "bool", collector, False):
        kelvin = read(prim, "inputs:colorTemperature", "float", collector, 6500.0)
        if kelvin is None or not 500 <= kelvin <= 50000:
            if kelvin is not None:
                collector.error_at(prim, "colour temperature must be from 500 to 50000 kelvin", "inputs:colorTemperature", kelvin)
            return None
        rgb = rgb * np.array(UsdLux.BlackbodyTemperatureAsRgb(kelvin), dtype=np.float64)
    return emitted_intensity(rgb, intensity, exposure)


def add_light(prim: Usd.Prim, rows: list[tuple], tables: PrimitiveTables, collector: Collector) -> bool:
    """Append a supported light to ``rows``; return False for unsupported types."""
    if prim.IsA(UsdLux.SphereLight):
        kind = "point"
    elif prim.IsA(UsdLux.DistantLight):
        kind = "distant"
    else:
        return False
    color = light_intensity(prim, collector)
    matrix = world_matrix(prim, collector)
    if color is None or matrix is None:
        return True
    if kind == "point":
        radius = read(prim, "inputs:radius", "float", collector, 0.0) or 0.0
        radius *= similarity_scale(matrix[:3, :3]) or float(np.cbrt(abs(np.linalg.det(matrix[:3, :3]))))
        columns = {"position": matrix[:3, 3].copy(), "radius": radius}
    else:
        towards = matrix[:3, :3] @ np.array([0.0, 0.0, 1.0])
        columns = {"direction": towards / np.linalg.norm(towards)}
    rows.append(light_row(kind, color=color, prim=tables.prim_index(prim), **columns))
    return True


def build_lights(rows: list[dict]) -> Lights | None:
    return lights_table(rows)
