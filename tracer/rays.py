"""One generation of rays as the wavefront carries it: every ray's state in one structure.

Each field is an array with one row per ray; a subset or a concatenation
applies to every field at once, so no field can fall out of step with the
others. The fields a recorder needs (``id``, ``parent``, ``kind``,
``attenuation``) and the ray-cone width that textures need are carried for
every trace: they cost a few integer gathers per generation, and keeping them
unconditional keeps the loop free of branches for instrumentation.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from . import media

RAY_KINDS = ("primary", "reflected", "refracted")
PRIMARY, REFLECTED, REFRACTED = range(3)


def take_rows(array: np.ndarray, rows: np.ndarray) -> np.ndarray:
    """``array[rows]`` for an index array ``rows``: the same values, gathered by ``np.take``.

    For arrays of several columns (``(N, 3)`` points, ``(N, K)`` stacks)
    NumPy's advanced indexing copies the trailing axis element by element and
    is 5 to 6 times slower than ``np.take`` (NumPy 2.4, 12k of 16k rows);
    the wavefront gathers such rows several times per generation.
    """
    return np.take(array, rows, axis=0)


class Rays(NamedTuple):
    """N rays of one generation (all arrays have N rows)."""

    origin: np.ndarray  # (N, 3) world space, the scene's dtype
    direction: np.ndarray  # (N, 3) unit vectors, the scene's dtype
    weight: np.ndarray  # (N, 3) product of the attenuations on the path from the eye
    sample: np.ndarray  # (N,) int: the primary ray (sample) whose radiance this ray adds to
    cone: np.ndarray  # (N,) ray-cone width at the origin, scene units (texture footprints)
    id: np.ndarray  # (N,) int: unique within one trace, numbered generation by generation
    parent: np.ndarray  # (N,) int: id of the ray whose hit spawned this one; -1 for primary rays
    kind: np.ndarray  # (N,) int: index into RAY_KINDS
    attenuation: np.ndarray  # (N,) the factor (w_r or w_t) applied at the parent's hit; 1 for primary rays
    leaving: np.ndarray  # (N,) int: global id of the primitive the ray starts on, -1 for primary rays
    inward: np.ndarray  # (N,) bool: the ray goes into that primitive (see whitted.tracer.shapes.base.Leaving)
    media: np.ndarray  # (N, K) int32: materials of the solids the ray is inside, innermost last (whitted.tracer.media)

    @classmethod
    def primary(cls, origins: np.ndarray, directions: np.ndarray, cone_width: float, dtype) -> "Rays":
        """The first generation: ``origins``/``directions`` ``(N, 3)``, ids ``0 .. N-1``; floats in ``dtype``."""
        n = origins.shape[0]
        return cls(
            origin=origins,
            direction=directions,
            weight=np.ones((n, 3), dtype=dtype),
            sample=np.arange(n),
            cone=np.full(n, cone_width, dtype=dtype),
            id=np.arange(n),
            parent=np.full(n, -1),
            kind=np.full(n, PRIMARY),
            attenuation=np.ones(n, dtype=dtype),
            leaving=np.full(n, -1, dtype=np.int64),
            inward=np.zeros(n, dtype=bool),
            media=media.empty(n),
        )

    @property
    def size(self) -> int:
        """The number of rays N (``len()`` of a named tuple counts its fields)."""
        return self.origin.shape[0]

    def subset(self, rows: np.ndarray) -> "Rays":
        """The rays at ``rows`` (an index array), every field alike."""
        return Rays(*(take_rows(field, rows) for field in self))

    @staticmethod
    def concatenate(parts: list["Rays"]) -> "Rays":
        """One generation made of ``parts`` in order (at least one part)."""
        fields = list(zip(*parts))
        stacks = Rays._fields.index("media")
        fields[stacks] = media.pad(list(fields[stacks]))  # stacks of the parts may differ in width
        return Rays(*(np.concatenate(group) for group in fields))
