"""Point lights (USD sphere lights): light from ``lights.position``, at a finite distance."""

from __future__ import annotations

import numpy as np

from whitted.core.ir import LIGHT_POINT

from .base import LightKind


class PointLight(LightKind):
    code = LIGHT_POINT
    name = "point"

    def towards(self, lights, light, points):
        to_light = lights.position[light][None, :] - points
        distance = np.linalg.norm(to_light, axis=1)
        return to_light / np.where(distance == 0, 1, distance)[:, None], distance

    def shadow_length(self, lights, light, starts, distance):
        # From the moved start, so the segment ends exactly at the light.
        return np.linalg.norm(lights.position[light][None, :] - starts, axis=1)

    def describe(self, lights, light):
        return {"position": [float(x) for x in lights.position[light]]}


LIGHT = PointLight()
