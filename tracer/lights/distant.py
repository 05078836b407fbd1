"""Distant lights: parallel light from ``lights.direction`` (unit, towards the light), infinitely far."""

from __future__ import annotations

import numpy as np

from whitted.core.ir import LIGHT_DISTANT

from .base import LightKind


class DistantLight(LightKind):
    code = LIGHT_DISTANT
    name = "distant"

    def towards(self, lights, light, points):
        direction = np.broadcast_to(lights.direction[light], points.shape)
        return direction, np.full(points.shape[0], np.inf, dtype=points.dtype)

    def shadow_length(self, lights, light, starts, distance):
        return distance

    def describe(self, lights, light):
        return {"direction": [float(x) for x in lights.direction[light]]}


LIGHT = DistantLight()
