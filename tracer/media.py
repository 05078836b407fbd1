"""The medium each ray travels in: a stack of the transmissive materials it has entered.

The textbook's n1 and n2 are the indices on either side of a surface. A ray
carries the materials of the solids it is inside, innermost last, as one row
of an ``(N, K)`` int32 array (material rows, ``-1`` for empty slots, entries
packed to the left); an empty stack is vacuum (index 1). At a hit on
material M:

* entering (against the outward normal): ``n1`` is the innermost medium's
  index, ``n2`` M's; the refracted ray's stack gains M;
* exiting: ``n1`` is M's index; the refracted ray's stack loses its innermost
  M, and ``n2`` is the medium left innermost (vacuum if none).

Reflected rays keep their parent's stack. Media are matched by material, not
by primitive, so a glass slab made of six bounded planes is entered through
one plane and left through another. An exit from a material the ray is not
inside (a camera placed inside a solid) leaves the stack as it is, with
``n2`` its innermost medium: vacuum for an empty stack, as before media were
tracked. A surface with the same material on both sides (a glass sphere
inside a glass sphere) is no interface at all: see :func:`seamless`.
"""

from __future__ import annotations

import numpy as np


def empty(n: int) -> np.ndarray:
    """Stacks of ``n`` rays that start in vacuum: ``(n, 0)``."""
    return np.zeros((n, 0), dtype=np.int32)


def depth(media: np.ndarray) -> np.ndarray:
    """``(N,)`` how many media each ray is inside."""
    return np.count_nonzero(media >= 0, axis=1)


def innermost(media: np.ndarray) -> np.ndarray:
    """``(N,)`` material row of each ray's innermost medium, -1 for vacuum."""
    count = depth(media)
    top = np.full(media.shape[0], -1, dtype=np.int32)
    rows = np.flatnonzero(count > 0)
    top[rows] = media[rows, count[rows] - 1]
    return top


def entered(media: np.ndarray, material: np.ndarray) -> np.ndarray:
    """The stacks with ``material`` ``(N,)`` pushed innermost (a column is added when a stack is full)."""
    count = depth(media)
    width = max(media.shape[1], int(count.max(initial=0)) + 1)
    out = np.full((media.shape[0], width), -1, dtype=np.int32)
    out[:, : media.shape[1]] = media
    out[np.arange(media.shape[0]), count] = material
    return out


def left(media: np.ndarray, material: np.ndarray) -> np.ndarray:
    """The stacks without their innermost entry equal to ``material`` ``(N,)`` (unchanged where there is none)."""
    if media.shape[1] == 0:
        return media
    columns = np.arange(media.shape[1])
    matches = media == material[:, None]
    last = np.where(matches, columns[None, :], -1).max(axis=1)
    # Entries after the removed one move one slot to the left (a gather, not a sort); the freed last slot empties.
    shift = (columns[None, :] >= last[:, None]) & (last >= 0)[:, None]
    source = np.minimum(columns[None, :] + shift, media.shape[1] - 1)
    out = np.take_along_axis(media, source, axis=1)
    out[last >= 0, -1] = -1
    return out


def pad(parts: list[np.ndarray]) -> list[np.ndarray]:
    """Stacks of several groups of rays widened to one width (so they can be concatenated)."""
    width = max(part.shape[1] for part in parts)
    return [part if part.shape[1] == width else np.pad(part, ((0, 0), (0, width - part.shape[1])), constant_values=-1) for part in parts]


def _sides(media: np.ndarray, material: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(outside, after_exit)`` ``(N,)``: the innermost medium now, and after leaving ``material`` (-1 for vacuum)."""
    return innermost(media), innermost(left(media, material))


def _indices(ior, material, entering, outside, after_exit):
    medium_index = lambda rows: np.where(rows >= 0, ior[np.maximum(rows, 0)], 1)  # noqa: E731
    own = ior[material]
    n1 = np.where(entering, medium_index(outside), own)
    n2 = np.where(entering, own, medium_index(after_exit))
    return n1.astype(ior.dtype, copy=False), n2.astype(ior.dtype, copy=False)


def indices(ior: np.ndarray, media: np.ndarray, material: np.ndarray, entering: np.ndarray):
    """``(n1, n2, inner_after)`` at N hits on ``material`` ``(N,)``: the indices on the incident and far side.

    ``ior`` is the material table's column; ``inner_after`` ``(N,)`` is the
    material the refracted ray will be in (-1 for vacuum), which decides
    :func:`seamless`.
    """
    outside, after_exit = _sides(media, material)
    n1, n2 = _indices(ior, material, entering, outside, after_exit)
    return n1, n2, np.where(entering, material, after_exit)


def seamless(media: np.ndarray, material: np.ndarray, entering: np.ndarray) -> np.ndarray:
    """``(N,)`` bool: hits where the material on the far side is the hit's own: no surface is there.

    Entering M while inside M, or leaving M into M (two solids of one glass,
    nested or touching, are one body of glass). The ray goes on unchanged,
    with no local light and no reflection.
    """
    outside, after_exit = _sides(media, material)
    return np.where(entering, outside == material, after_exit == material)


def interface(ior: np.ndarray, media: np.ndarray, material: np.ndarray, entering: np.ndarray):
    """``(n1, n2, seamless)`` at N hits: :func:`indices`' n1 and n2 and :func:`seamless`, the stacks read once."""
    outside, after_exit = _sides(media, material)
    n1, n2 = _indices(ior, material, entering, outside, after_exit)
    return n1, n2, np.where(entering, outside == material, after_exit == material)


def refracted_media(media: np.ndarray, material: np.ndarray, entering: np.ndarray) -> np.ndarray:
    """The stacks of the refracted rays spawned at N hits: ``material`` pushed where entering, removed where exiting."""
    pushed = entered(media, material)
    popped = pad([left(media, material), pushed])[0]
    return np.where(entering[:, None], pushed, popped)
