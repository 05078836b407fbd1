"""The viewpoint of the drawings: a parallel projection of the world from outside the camera.

The viewpoint looks at the scene from the direction

    o = cos(elevation) (cos(azimuth) B + sin(azimuth) R) + sin(elevation) U

where B, R and U are the camera's backward, right and up axes: azimuth 0 and
elevation 0 is straight behind the camera (the frustum seen end-on); the
default, azimuth 60 and elevation 25 degrees, is behind, to the right and
above, so the frustum shows as a pyramid. The projection is orthographic (no
perspective), so spheres stay circles and sizes compare across the drawing.
World points map to SVG pixels by a uniform scale that fits every framed
point inside the panel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

DEFAULT_AZIMUTH = 60.0
DEFAULT_ELEVATION = 25.0


def camera_axes(camera: dict) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(right, up, forward)`` unit vectors of a snapshot camera."""
    right = np.asarray(camera["window_u"], dtype=float)
    up = -np.asarray(camera["window_v"], dtype=float)
    right /= np.linalg.norm(right)
    up /= np.linalg.norm(up)
    forward = np.cross(up, right)  # right-handed: right x up = backward
    return right, up, forward


@dataclass(frozen=True)
class Viewpoint:
    right: np.ndarray  # screen x axis in world space
    up: np.ndarray  # screen y axis (upwards) in world space
    view: np.ndarray  # the direction the viewpoint looks
    scale: float  # SVG pixels per scene unit
    center_world: np.ndarray  # (2,) projected world point at the panel centre
    center_panel: np.ndarray  # (2,) that point in SVG pixels

    def project(self, points) -> np.ndarray:
        """SVG pixel coordinates ``(N, 2)`` of world points ``(N, 3)`` (y down)."""
        p = np.atleast_2d(np.asarray(points, dtype=float))
        plane = np.stack([p @ self.right, p @ self.up], axis=1)
        xy = (plane - self.center_world) * self.scale
        return np.stack([self.center_panel[0] + xy[:, 0], self.center_panel[1] - xy[:, 1]], axis=1)

    def depth(self, points) -> np.ndarray:
        """Distance along the viewing direction (larger is farther)."""
        return np.atleast_2d(np.asarray(points, dtype=float)) @ self.view


def choose_viewpoint(camera: dict, points, panel: tuple[float, float, float, float], azimuth=DEFAULT_AZIMUTH,
                    elevation=DEFAULT_ELEVATION, margin: float = 30.0) -> Viewpoint:
    """An viewpoint that frames ``points`` (``(N, 3)``) inside ``panel`` = ``(x, y, width, height)``."""
    right, up, forward = camera_axes(camera)
    az, el = math.radians(azimuth), math.radians(elevation)
    towards_viewer = math.cos(el) * (math.cos(az) * -forward + math.sin(az) * right) + math.sin(el) * up
    view = -towards_viewer / np.linalg.norm(towards_viewer)
    screen_right = np.cross(view, up)
    if np.linalg.norm(screen_right) < 1e-9:  # looking straight down or up
        screen_right = right
    screen_right /= np.linalg.norm(screen_right)
    screen_up = np.cross(screen_right, view)
    p = np.asarray(points, dtype=float)
    plane = np.stack([p @ screen_right, p @ screen_up], axis=1)
    low, high = plane.min(axis=0), plane.max(axis=0)
    extent = np.maximum(high - low, 1e-9)
    x, y, width, height = panel
    scale = min((width - 2 * margin) / extent[0], (height - 2 * margin) / extent[1])
    return Viewpoint(screen_right, screen_up, view, float(scale), (low + high) / 2, np.array([x + width / 2, y + height / 2]))
