"""Point lights (USD sphere lights): light from ``lights.position``, at a finite distance."""

from __future__ import annotations

import numpy as np

from whitted.core.ir import LIGHT_POINT

from .base import LightKind


SHADOW_END = {np.dtype(np.float64): 2.0**-26, np.dtype(np.float32): 2.0**-12}
"""Relative shortening of a shadow segment at the light's end, per working dtype (about the square root of the
unit roundoff). A surface through the light itself (a lamp lying on the floor) meets the segment at its end,
``t = length`` up to rounding; it must not shadow the light. pbrt ends its shadow rays at ``1 - ShadowEpsilon``
(1e-4) of the way for the same reason."""


class PointLight(LightKind):
    code = LIGHT_POINT
    name = "point"

    def towards(self, lights, light, points):
        to_light = lights.position[light][None, :] - points
        distance = np.linalg.norm(to_light, axis=1)
        return to_light / np.where(distance == 0, 1, distance)[:, None], distance

    def shadow_length(self, lights, light, starts, distance):
        # From the start, ending just short of the light (SHADOW_END): a surface the light lies in does not block it.
        length = np.linalg.norm(lights.position[light][None, :] - starts, axis=1)
        return length * (1 - SHADOW_END[length.dtype])

    def describe(self, lights, light):
        return {"position": [float(x) for x in lights.position[light]]}


LIGHT = PointLight()
