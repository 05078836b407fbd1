"""Vector geometry of ray-tree snapshots: angles, the optics a ray should obey, the scene's size.

Snapshot numbers are JSON lists; these functions take them as they are
(any sequence of three numbers) and compute in float64.
"""

from __future__ import annotations

import math

import numpy as np


def cross(a, b) -> np.ndarray:
    """The cross product of two 3-vectors (NumPy's ``cross`` costs microseconds per call in its generality)."""
    return np.array((a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]), dtype=np.float64)


def vector(value) -> np.ndarray:
    """A snapshot's number list as a float64 array."""
    return np.asarray(value, dtype=np.float64)


def angle_degrees(a, b) -> float:
    """Angle between two vectors in degrees; 180 when either is zero (a zero normal points nowhere, so matches nothing)."""
    a, b = vector(a), vector(b)
    norms = np.linalg.norm(a) * np.linalg.norm(b)
    if norms == 0:
        return 180.0
    return float(np.degrees(np.arccos(np.clip(np.dot(a, b) / norms, -1.0, 1.0))))


def facing_normal(normal, direction) -> np.ndarray:
    """``normal`` (unit) flipped, if needed, to face a ray going along ``direction``."""
    n = vector(normal)
    n = n / max(np.linalg.norm(n), np.finfo(float).tiny)
    return -n if np.dot(n, vector(direction)) > 0 else n


def mirror_direction(direction, normal) -> np.ndarray:
    """``d - 2 (d . n) n`` (any orientation of ``n``)."""
    d, n = vector(direction), vector(normal)
    n = n / max(np.linalg.norm(n), np.finfo(float).tiny)
    return d - 2 * np.dot(d, n) * n


def snell_direction(direction, normal, ior: float) -> np.ndarray | None:
    """The refracted direction through a surface of index ``ior`` in vacuum, or None under total internal reflection.

    ``normal`` is the outward normal: the ray enters when it meets it from outside.
    """
    d = vector(direction) / max(np.linalg.norm(direction), np.finfo(float).tiny)
    outward = vector(normal)
    entering = np.dot(d, outward) < 0
    n = facing_normal(outward, d)
    eta = 1 / ior if entering else ior
    cos_i = min(max(-np.dot(d, n), 0.0), 1.0)
    k = 1 - eta * eta * (1 - cos_i * cos_i)
    if k < 0:
        return None
    t = eta * d + (eta * cos_i - math.sqrt(k)) * n
    return t / np.linalg.norm(t)


def scene_size(document: dict) -> float:
    """The diagonal of the box holding the scene's eye, window, objects, lights and the document's rays (> 0).

    Tolerances on lengths are fractions of it.
    """
    points = []
    scene = document.get("scene", {})
    camera = scene.get("camera", {})
    for key in ("eye", "window_origin"):
        if key in camera:
            points.append(vector(camera[key]))
    if "window_origin" in camera and "window_u" in camera and "window_v" in camera:
        origin = vector(camera["window_origin"])
        points.append(origin + vector(camera["window_u"]) + vector(camera["window_v"]))
    for obj in scene.get("objects", []):
        if obj.get("shape") == "polygon":
            points.extend(vector(p) for p in obj["points"])
        elif obj.get("shape") == "quadric":
            matrix = vector(obj["object_to_world"])
            centre, reach = matrix[:3, 3], np.abs(matrix[:3, :3]).sum(axis=1)
            points.extend((centre - reach, centre + reach))
    for light in scene.get("lights", []):
        if "position" in light:
            points.append(vector(light["position"]))
    for probe in document.get("probes", []):
        for sample in probe["samples"]:
            stack = [sample]
            while stack:
                ray = stack.pop()
                points.append(vector(ray["origin"]))
                if ray["hit"] is not None:
                    points.append(vector(ray["hit"]["point"]))
                stack.extend(ray["children"])
    if not points:
        return 1.0
    box = np.array(points)
    size = float(np.linalg.norm(box.max(axis=0) - box.min(axis=0)))
    return size if size > 0 else max(1.0, float(np.abs(box).max()))


def towards_light(lights: dict, light: str, point) -> np.ndarray | None:
    """The unit direction from ``point`` towards ``light`` by a header's lights (prim -> record), or None if they do not place it."""
    record = lights.get(light)
    if record is None:
        return None
    if "position" in record:
        v = vector(record["position"]) - vector(point)
        length = np.linalg.norm(v)
        return v / length if length > 0 else None
    if "direction" in record:
        v = vector(record["direction"])
        return v / np.linalg.norm(v)
    return None


def refract_direction(direction, normal, eta: float) -> np.ndarray | None:
    """Snell's law with relative index ``eta = n1/n2`` at a surface of ``normal`` (either orientation: it is
    turned to face the ray), or None under total internal reflection."""
    d = vector(direction) / max(np.linalg.norm(direction), np.finfo(float).tiny)
    n = facing_normal(normal, d)
    cos_i = min(max(-np.dot(d, n), 0.0), 1.0)
    k = 1 - eta * eta * (1 - cos_i * cos_i)
    if k < 0:
        return None
    t = eta * d + (eta * cos_i - math.sqrt(k)) * n
    return t / np.linalg.norm(t)


def relative_index(direction, normal, refracted, least_sine: float = 0.02) -> float | None:
    """The relative index ``n1/n2`` a refracted ray's bending shows (``sin t / sin i``), or None near
    normal incidence (sin i below ``least_sine``), where the bending says nothing about the index."""
    d = vector(direction) / max(np.linalg.norm(direction), np.finfo(float).tiny)
    n = facing_normal(normal, d)
    t = vector(refracted) / max(np.linalg.norm(refracted), np.finfo(float).tiny)
    sin_i = float(np.linalg.norm(cross(d, n)))
    if sin_i < least_sine:
        return None
    return float(np.linalg.norm(cross(t, n))) / sin_i


def fresnel_reflectance(mode: str, n1: float, n2: float, cos_i: float) -> float:
    """F of ``docs/illumination.md`` for a ray meeting an interface from index ``n1`` into ``n2`` at ``cos_i``
    (the cosine of the incidence angle, >= 0): 0 for ``none`` or where ``n1 == n2``, 1 under total internal
    reflection, Schlick's approximation or the exact unpolarized reflectance otherwise."""
    if mode == "none" or n1 == n2:
        return 0.0
    eta = n1 / n2
    sin_t2 = eta * eta * (1 - cos_i * cos_i)
    if sin_t2 >= 1:
        return 1.0
    cos_t = math.sqrt(1 - sin_t2)
    if mode == "schlick":
        r0 = ((n1 - n2) / (n1 + n2)) ** 2
        cos = cos_i if n1 <= n2 else cos_t  # the cosine on the side of the lower index
        return r0 + (1 - r0) * (1 - cos) ** 5
    r_s = (n1 * cos_i - n2 * cos_t) / (n1 * cos_i + n2 * cos_t)
    r_p = (n2 * cos_i - n1 * cos_t) / (n2 * cos_i + n1 * cos_t)
    return (r_s * r_s + r_p * r_p) / 2
