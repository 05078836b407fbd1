"""Reflection, refraction (Snell's law), the Fresnel equations and Schlick's approximation of them.

All functions take row arrays: ``d (N, 3)`` unit incident directions and
``n (N, 3)`` unit normals that face the incoming ray (``d . n <= 0``).
"""

from __future__ import annotations

import numpy as np


def dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot product of two ``(N, 3)`` arrays."""
    return np.einsum("nk,nk->n", a, b)


def normalize(v: np.ndarray) -> np.ndarray:
    """Rows scaled to unit length (rows of zero length stay zero)."""
    length = np.linalg.norm(v, axis=-1, keepdims=True)
    return v / np.where(length == 0, 1, length)


def reflect(d: np.ndarray, n: np.ndarray) -> np.ndarray:
    """Mirror direction ``r = d - 2 (d . n) n``."""
    return d - 2 * dot(d, n)[:, None] * n


def refract(d: np.ndarray, n: np.ndarray, eta: np.ndarray):
    """Snell's law for relative index ``eta = n1 / n2`` per ray.

    Returns ``(t, total, cos_t)``: the unit transmitted direction
    ``t = eta d + (eta cos_i - cos_t) n``, a mask of total internal reflection
    (where ``1 - eta**2 (1 - cos_i**2) < 0``; ``t`` is zero there) and the
    cosine of the transmission angle.
    """
    cos_i = np.clip(-dot(d, n), 0, 1)
    k = 1 - eta * eta * (1 - cos_i * cos_i)
    total = k < 0
    cos_t = np.sqrt(np.where(total, 0, k))
    t = eta[:, None] * d + (eta * cos_i - cos_t)[:, None] * n
    t = np.where(total[:, None], 0, normalize(t))
    return t, total, cos_t


def schlick(cos_i: np.ndarray, cos_t: np.ndarray, n1: np.ndarray, n2: np.ndarray) -> np.ndarray:
    """Schlick's reflectance ``R0 + (1 - R0)(1 - cos)^5``.

    ``cos`` is the cosine on the side of the lower index (the incident angle
    when entering a denser medium, the transmitted angle when leaving it), the
    form that stays right beyond the critical angle. Where ``n1 == n2`` there
    is no interface and F is 0 (the formula itself would leave a rim of
    ``(1 - cos)^5`` where the glass should vanish).
    """
    r0 = ((n1 - n2) / (n1 + n2)) ** 2
    cosine = np.where(n1 <= n2, cos_i, cos_t)
    return np.where(n1 == n2, 0, r0 + (1 - r0) * (1 - cosine) ** 5)


def dielectric(cos_i: np.ndarray, cos_t: np.ndarray, n1: np.ndarray, n2: np.ndarray) -> np.ndarray:
    """The exact Fresnel reflectance of unpolarized light at a dielectric interface (the mean of s and p).

    ``r_s = (n1 cos_i - n2 cos_t) / (n1 cos_i + n2 cos_t)``,
    ``r_p = (n2 cos_i - n1 cos_t) / (n2 cos_i + n1 cos_t)``, ``F = (r_s^2 + r_p^2) / 2``,
    with ``cos_t`` the cosine of the transmission angle (from :func:`refract`;
    callers set F = 1 under total internal reflection). F is 0 where
    ``n1 == n2`` and 1 at grazing incidence.
    """
    s_den = n1 * cos_i + n2 * cos_t
    p_den = n2 * cos_i + n1 * cos_t
    grazing = (s_den == 0) | (p_den == 0)  # cos_i = cos_t = 0
    r_s = (n1 * cos_i - n2 * cos_t) / np.where(grazing, 1, s_den)
    r_p = (n2 * cos_i - n1 * cos_t) / np.where(grazing, 1, p_den)
    return np.where(n1 == n2, 0, np.where(grazing, 1, (r_s * r_s + r_p * r_p) / 2))
