"""What every light kind gives the tracer: :class:`LightKind`.

``lights`` is the scene's light table (:class:`whitted.core.ir.Lights`, its
float columns in the working dtype for the tracer) and ``light`` a row of it.
Points are ``(N, 3)`` world-space rows.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np


class LightKind(ABC):
    """One light kind. A module of :mod:`whitted.tracer.lights` defines ``LIGHT``, an instance of a subclass."""

    code: int
    """The kind's code in the IR's ``lights.kind`` column (``whitted.core.ir.LIGHT_POINT``, ...)."""
    name: str
    """The kind's name in snapshots (``"point"``, ...)."""

    @abstractmethod
    def towards(self, lights, light: int, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(direction (N, 3), distance (N,))``: the unit direction from each point towards the light and the
        distance to it in scene units (``inf`` for a light at infinity)."""

    @abstractmethod
    def shadow_length(self, lights, light: int, starts: np.ndarray, distance: np.ndarray) -> np.ndarray:
        """``(N,)`` length of the shadow segments that leave ``starts`` (points moved off the surface) towards
        the light; ``distance`` is :meth:`towards`' distance from the unmoved points."""

    def intensity(self, lights, light: int, points: np.ndarray, direction: np.ndarray) -> np.ndarray:
        """Il arriving at ``points`` (``(N, 3)``, or ``(3,)`` when the same everywhere), linear RGB.

        ``direction`` is :meth:`towards`' unit direction from each point to the
        light. Whitted's lights have no falloff, so the default is the light's
        colour; a kind with a cone or a falloff overrides this.
        """
        return lights.color[light]

    @abstractmethod
    def describe(self, lights, light: int) -> dict:
        """The light's place for a snapshot's scene header: ``{"position": [x, y, z]}`` if it has one,
        ``{"direction": [x, y, z]}`` (unit, towards the light) if it has one, or both."""
