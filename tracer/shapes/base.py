"""What every primitive kind gives the tracer: the :class:`Shape` interface and the :class:`Hits` it reports.

Rays are ``origins (N, 3)`` and unit ``directions (N, 3)`` in the working
dtype; a ray is ``p(t) = o + t d`` with ``t`` in scene units. A kind's
*arrays* are what its :meth:`Shape.build` made from its IR table, and a
primitive's *index* counts within its kind (``0 .. count - 1``); the global
primitive id that :class:`Hits` carries is that index plus the kind's offset
in :attr:`whitted.tracer.scene.RenderScene.kind_offsets`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Iterator, NamedTuple

import numpy as np


@dataclass
class Hits:
    """Nearest hits of N rays. ``primitive`` is a global id, ``-1`` for a miss.

    ``leaf`` is the part of the primitive whose surface was hit, for kinds made
    of parts (the operand of a CSG solid), and ``flip`` whether the
    primitive's outward normal is that part's surface normal reversed; ``leaf``
    is -1 and ``flip`` false elsewhere, and both are ``None`` when no kind of
    the scene has parts.
    """

    t: np.ndarray  # (N,)
    primitive: np.ndarray  # (N,) int64
    leaf: np.ndarray | None = None  # (N,) int64
    flip: np.ndarray | None = None  # (N,) bool

    @property
    def hit(self) -> np.ndarray:
        return self.primitive >= 0

    def subset(self, index) -> "Hits":
        pick = lambda a: None if a is None else a[index]  # noqa: E731
        return Hits(self.t[index], self.primitive[index], pick(self.leaf), pick(self.flip))


class Leaving(NamedTuple):
    """The surface each of N rays starts on, so that the ray cannot meet it again by rounding error.

    Secondary and shadow rays start *on* the surface they were spawned at.
    A convex surface (sphere, ellipsoid) cannot be met again by a ray that
    leaves it outward, and a ray that goes into it meets only its far side; a
    plane is never met again. So those kinds skip the start surface (or its
    near root) instead of moving the origin off it by an epsilon: no offset,
    hence no acne and no light leaking through thin gaps, at any scale and in
    either precision. Kinds that are not convex (CSG solids) ignore this and
    their rays start offset by :meth:`Shape.point_error`.
    """

    primitive: np.ndarray  # (N,) int64: the primitive (global id in intersect; index within the kind in Shape methods), -1 for none
    inward: np.ndarray  # (N,) bool: the ray goes into that primitive's interior (against its outward normal)


def leaving_none(n: int) -> Leaving:
    """N rays that start on no surface (primary rays, probes)."""
    return Leaving(np.full(n, -1, dtype=np.int64), np.zeros(n, dtype=bool))


def xyz(vectors: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The x, y and z components of ``(..., 3)`` vectors: three contiguous ``(...)`` arrays.

    The root arithmetic of the kinds works on components, each one array of
    the broadcast shape: rays ``(N, 1)`` with primitives ``(1, P)`` give
    ``(N, P)`` contiguous temporaries (no strided ``(N, P, 3)`` ones), and
    pairs ``(n,)`` with ``(n,)`` give ``(n,)``.
    """
    return tuple(np.ascontiguousarray(vectors[..., i]) for i in range(3))


def dot3(a, b) -> np.ndarray:
    """``a . b`` of vectors given by their components (:func:`xyz`), broadcasting.

    Elementwise products and sums in a fixed order (not BLAS or einsum, whose
    summation order depends on the shapes), so a ray gets the same bits
    against a primitive whether it is tested against all of a kind's
    primitives at once or as one (ray, primitive) pair of a BVH.
    """
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def matvec3(rows, v) -> tuple:
    """``m v`` by components: ``rows`` the components of m's three rows (``rows[i]`` as :func:`xyz` gives), ``v`` a vector's."""
    return tuple(dot3(row, v) for row in rows)


def without_start(near: np.ndarray, far: np.ndarray, leaving: Leaving | None):
    """Convex kinds: ``(near, far)`` ``(N, P)`` roots with the surface each ray leaves skipped, in place.

    The start primitive's near root is dropped (it is the start point, up to
    rounding); its far root too unless the ray goes inward. Dropped roots
    become ``-inf``: behind the ray, so no test of ``t > 0`` counts them.
    """
    if leaving is None:
        return near, far
    rows = np.flatnonzero(leaving.primitive >= 0)
    if rows.size:
        behind = np.asarray(-np.inf, dtype=near.dtype)
        near[rows, leaving.primitive[rows]] = behind
        outward = rows[~leaving.inward[rows]]
        far[outward, leaving.primitive[outward]] = behind
    return near, far


def without_start_pairs(near: np.ndarray, far: np.ndarray, index: np.ndarray, leaving: Leaving | None):
    """:func:`without_start` for ``(n,)`` roots of (ray i, primitive ``index[i]``) pairs; new arrays."""
    if leaving is None:
        return near, far
    start = leaving.primitive == index
    behind = np.asarray(-np.inf, dtype=near.dtype)
    return np.where(start, behind, near), np.where(start & ~leaving.inward, behind, far)


class Nearest(NamedTuple):
    """A kind's nearest hit in front of each of N rays (``t > 0``; ``t = inf`` and any index where none)."""

    t: np.ndarray  # (N,)
    index: np.ndarray  # (N,) int64, the primitive within its kind
    leaf: np.ndarray | None = None  # (N,) int64, for kinds made of parts (see Hits)
    flip: np.ndarray | None = None  # (N,) bool


class Crossings(NamedTuple):
    """Surfaces a shadow segment ``0 < t < t_max`` crosses: ``count (N, Q)`` with the material of each column.

    ``material`` is ``(Q,)`` when column q is one primitive for every ray, or
    ``(N, Q)`` when it varies per ray (the operand of a CSG span boundary).
    """

    count: np.ndarray  # (N, Q) int8
    material: np.ndarray  # (Q,) or (N, Q) int, rows of the material table


class SurfaceUV(NamedTuple):
    """The (u, v) parameterization at N hit points (see ``whitted.tracer.uv``)."""

    uv: np.ndarray  # (N, 2) in [0, 1]^2
    uv_per_world: np.ndarray  # (N,) rate of change of (u, v) per scene unit on the surface
    object_point: np.ndarray  # (N, 3) the point in the primitive's object space
    object_per_world: np.ndarray  # (N,) object-space units per scene unit


def first_positive(t_near: np.ndarray, t_far: np.ndarray) -> np.ndarray:
    """The nearest root in front of the origin (``t > 0``), per ray and primitive."""
    inf = np.asarray(np.inf, dtype=t_near.dtype)
    return np.where(t_near > 0, t_near, np.where(t_far > 0, t_far, inf))


def nearest_of(t: np.ndarray) -> Nearest:
    """The nearest of ``(N, P)`` hit parameters (``inf`` for none), per ray; ties go to the lower index."""
    index = np.argmin(t, axis=1)
    return Nearest(t[np.arange(t.shape[0]), index], index)


def translated_maps(object_to_world: np.ndarray, world_to_object: np.ndarray, offset: np.ndarray):
    """``(object_to_world, world_to_object)`` ``(P, 4, 4)`` of affine maps after the world moved by ``-offset``.

    A world point ``p`` becomes ``p - offset``: object-to-world maps lose
    ``offset`` from their translation, world-to-object maps gain ``L offset``
    (``L`` their linear part), all in float64.
    """
    offset = np.asarray(offset, dtype=np.float64)
    to_world = np.array(object_to_world, dtype=np.float64)
    to_object = np.array(world_to_object, dtype=np.float64)
    to_world[:, :3, 3] -= offset
    to_object[:, :3, 3] += np.einsum("pij,j->pi", to_object[:, :3, :3], offset)
    return to_world, to_object


def semi_axes(object_to_world: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(centre, smallest, largest)`` semi-axes of unit spheres under ``(P, 4, 4)`` affine maps."""
    singular = np.linalg.svd(np.asarray(object_to_world, np.float64)[:, :3, :3], compute_uv=False)
    return np.asarray(object_to_world, np.float64)[:, :3, 3], singular.min(axis=1), singular.max(axis=1)


def quadric_drawable(prim: str, object_to_world: np.ndarray, color, role: str = "solid") -> dict:
    """The drawing of the unit sphere under the affine map ``object_to_world`` (4 x 4)."""
    return {"prim": prim, "shape": "quadric", "object_to_world": np.asarray(object_to_world, float).tolist(),
            "color": [float(c) for c in color], "role": role}


def polygon_drawable(prim: str, points: np.ndarray, color, role: str = "solid") -> dict:
    """The drawing of a planar polygon with corners ``points`` (``(K, 3)``, in order)."""
    return {"prim": prim, "shape": "polygon", "points": np.asarray(points, float).tolist(),
            "color": [float(c) for c in color], "role": role}


class Shape(ABC):
    """One primitive kind: everything the tracer and the drawings need of it.

    A module of :mod:`whitted.tracer.shapes` defines ``SHAPE``, an instance of
    a subclass, and the registry finds it. All methods are vectorized over
    rays; none loops over rays in Python.
    """

    table: str
    """The name of the kind's table in :class:`whitted.core.ir.SceneIR` (``"spheres"``, ...)."""

    has_parts: bool = False
    """Whether the kind's primitives are made of parts: its :class:`Nearest` carries ``leaf`` and ``flip`` (see :class:`Hits`)."""

    @abstractmethod
    def build(self, table, dtype: type):
        """The kind's render-time arrays, in ``dtype``, from its IR table."""

    @abstractmethod
    def translated(self, table, offset: np.ndarray):
        """The kind's IR table moved by ``-offset`` (``(3,)``, float64), computed in float64.

        The tracer renders camera-relative (the eye at the origin, see
        :func:`whitted.tracer.scene.build_render_scene`): the move happens here,
        before any cast to the working dtype, so the working precision is spent
        on the scene around the eye rather than on its distance from the origin.
        """

    @abstractmethod
    def sizes(self, table) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``(centre (P, 3), smallest (P,), largest (P,), prim (P,))`` of the IR table's parts, world space, float64.

        A part is a primitive, or an operand of a CSG solid; ``prim`` indexes
        ``SceneIR.prim_paths``.

        ``smallest`` is the primitive's smallest feature (a radius, a half
        side, a semi-axis) and ``largest`` its largest; the float32 advice of
        :mod:`whitted.tracer.precision` weighs the one against the other.
        """

    @abstractmethod
    def count(self, arrays) -> int:
        """How many primitives the tracer numbers (a CSG solid counts once)."""

    @abstractmethod
    def nearest(self, arrays, origins: np.ndarray, directions: np.ndarray, leaving: Leaving | None = None) -> Nearest:
        """The nearest hit in front of each ray over the kind's primitives.

        ``leaving`` names the surface each ray starts on (indices within the
        kind, see :class:`Leaving`); ``None`` for rays that start on none.
        """

    @abstractmethod
    def crossings(
        self, arrays, origins: np.ndarray, directions: np.ndarray, t_max: np.ndarray, leaving: Leaving | None = None
    ) -> Iterator[Crossings]:
        """The surfaces each segment ``0 < t < t_max`` crosses, for the shadow rules (``leaving`` as in :meth:`nearest`).

        One :class:`Crossings` for the whole kind, its columns in primitive
        order (and, within a primitive, in the order of its surfaces): the
        transmissive rule multiplies the factors in that order, and the BVH
        gathers its crossings in the same order, for the same bits.
        """

    @abstractmethod
    def bounds(self, arrays) -> tuple[np.ndarray, np.ndarray]:
        """``(lo (P, 3), hi (P, 3))``: a conservative axis-aligned box of each primitive (index within the kind).

        In the render scene's (camera-relative) space and working dtype; the
        BVH (:mod:`whitted.tracer.bvh`) pads the boxes for rounding.
        """

    @abstractmethod
    def nearest_pairs(
        self, arrays, origins: np.ndarray, directions: np.ndarray, index: np.ndarray, leaving: Leaving | None = None
    ) -> Nearest:
        """Pairwise: the nearest hit in front of ray i (``origins[i]``, ``directions[i]``, each ``(n, 3)``) on primitive ``index[i]``.

        ``index`` ``(n,)`` counts within the kind; ``leaving`` is a
        :class:`Leaving` of n rows with indices within the kind (or ``None``).
        Returns ``Nearest(t (n,), index (n,) == index, leaf (n,) or None, flip (n,) or None)``,
        ``t = inf`` for a miss, bit for bit the value :meth:`nearest` finds
        for that ray and primitive.
        """

    @abstractmethod
    def crossing_pairs(
        self, arrays, origins: np.ndarray, directions: np.ndarray, t_max: np.ndarray, index: np.ndarray,
        leaving: Leaving | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """Pairwise shadow crossings: ``(count (n,) int8, material (n,))``.

        ``count`` is how many surfaces of primitive ``index[i]`` the segment
        ``0 < t < t_max[i]`` of ray i crosses and ``material`` their rows of the
        material table. A kind made of parts whose surfaces have different
        materials (CSG) returns ``(n, Q)`` for both, in :meth:`crossings`'
        column order, zero counts padding.
        """

    @abstractmethod
    def point_error(self, arrays, index: np.ndarray, hits: Hits, points: np.ndarray) -> np.ndarray:
        """``(n,)`` how far new rays start off the surface at n hits, scene units (0 for none).

        Kinds that skip the surface a ray leaves (:class:`Leaving`) return
        zeros. Others return a bound on the rounding error of the
        :meth:`surface` points along the normal (pbrt's approach: an error
        bound carried from the arithmetic, not a fixed epsilon), so a ray
        started that far off the surface cannot meet it again at ``t > 0``.
        """

    @abstractmethod
    def surface(self, arrays, index: np.ndarray, hits: Hits, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(points, normals)``, each ``(n, 3)``, at n hits on the kind.

        ``points`` (``o + t d``) come back projected onto the surface hit, which
        removes most of their rounding error before secondary rays leave them;
        ``normals`` are unit and outward. ``hits`` holds the n hits.
        """

    @abstractmethod
    def uv(self, arrays, index: np.ndarray, hits: Hits, points: np.ndarray) -> SurfaceUV:
        """The (u, v) parameterization at n hit points on the kind."""

    @abstractmethod
    def material(self, arrays, index: np.ndarray, hits: Hits) -> np.ndarray:
        """``(n,)`` material row of n hits on the kind."""

    @abstractmethod
    def drawables(self, table, prim_paths: tuple[str, ...], diffuse_color: np.ndarray) -> list[dict]:
        """The kind's primitives for the drawings, in world space, from its IR table.

        Each is a ``"quadric"`` (the unit sphere under ``object_to_world``) or a
        ``"polygon"`` (``points``), with ``prim``, ``color`` (the material's
        linear diffuse colour) and ``role`` (``"solid"``, or ``"operand"`` for
        a part of a solid that is drawn as an outline); see
        ``docs/trace-format.md``.
        """

    def hit_records(self, arrays, first: int, origins: np.ndarray, directions: np.ndarray, hits: Hits) -> dict[int, dict]:
        """Extra facts about hits on the kind, for ray trees: ``{row: record}``; none by default.

        ``first`` is the kind's first global primitive id. A record carries
        ``"kind"`` (the table name) so :meth:`describe_record` of the same
        kind can write it into a snapshot.
        """
        return {}

    def describe_record(self, table, prim_paths: tuple[str, ...], record: dict) -> dict:
        """The keys a record of :meth:`hit_records` adds to a snapshot's hit."""
        raise NotImplementedError(f"{self.table} records no hit details")


def chord_crossings(near: np.ndarray, far: np.ndarray, limit: np.ndarray) -> np.ndarray:
    """``int8`` like ``near``: how many of the two roots lie on ``0 < t < limit`` (2 through, 1 from or to inside).

    ``limit`` broadcasts against the roots: ``t_max[:, None]`` for ``(N, P)``, ``t_max`` for pairs.
    """
    inside_near = (near > 0) & (near < limit)
    inside_far = (far > 0) & (far < limit)
    return inside_near.astype(np.int8) + inside_far.astype(np.int8)


class ConvexShape(Shape):
    """A kind whose primitives are convex: a ray meets each at most twice, at the two roots of :meth:`roots`.

    So the nearest hit, the shadow crossings and the start surface (a ray leaving a
    convex surface outward cannot meet it again; going in, it meets only the far
    root) follow from the roots alone, and the kind needs no offset of its rays.
    """

    @abstractmethod
    def roots(self, arrays, origins: np.ndarray, directions: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(t_near, t_far)``, each ``(N, P)``, ``+inf`` where a ray misses a primitive."""

    @abstractmethod
    def root_pairs(self, arrays, origins: np.ndarray, directions: np.ndarray, index: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(t_near, t_far)``, each ``(n,)``, of ray i and primitive ``index[i]``: the same arithmetic as :meth:`roots`."""

    def nearest(self, arrays, origins, directions, leaving=None) -> Nearest:
        return nearest_of(first_positive(*without_start(*self.roots(arrays, origins, directions), leaving)))

    def crossings(self, arrays, origins, directions, t_max, leaving=None):
        yield Crossings(chord_crossings(*without_start(*self.roots(arrays, origins, directions), leaving), t_max[:, None]), arrays.material)

    def nearest_pairs(self, arrays, origins, directions, index, leaving=None) -> Nearest:
        near, far = without_start_pairs(*self.root_pairs(arrays, origins, directions, index), index, leaving)
        return Nearest(first_positive(near, far), index)

    def crossing_pairs(self, arrays, origins, directions, t_max, index, leaving=None):
        near, far = without_start_pairs(*self.root_pairs(arrays, origins, directions, index), index, leaving)
        return chord_crossings(near, far, t_max), arrays.material[index]

    def point_error(self, arrays, index, hits: Hits, points):
        return np.zeros(points.shape[0], dtype=points.dtype)  # convex: rays skip the primitive they leave
