"""Gprims to primitive tables: spheres, ellipsoids (transformed spheres), bounded planes.

A ``UsdGeomSphere`` under a similarity transform (rotation, translation,
uniform scale) becomes a world-space sphere; under any other affine transform
it is an ellipsoid, traced in object space. A ``UsdGeomPlane`` is a *bounded*
plane of ``width`` by ``length`` centred at its origin (see ``docs/ir.md``).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from pxr import Usd, UsdGeom

from whitted.core.ir import make_table

from .diagnostics import Collector
from .materials import MaterialTable
from .transforms import similarity_scale, transform_normal, world_matrix
from .values import get, read

# USD's Plane: for each axis token, the object-space (width direction, length
# direction, normal). See the UsdGeomPlane documentation of width and length.
_PLANE_AXES = {
    "X": (np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0]), np.array([1.0, 0.0, 0.0])),
    "Y": (np.array([1.0, 0.0, 0.0]), np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 0.0])),
    "Z": (np.array([1.0, 0.0, 0.0]), np.array([0.0, 1.0, 0.0]), np.array([0.0, 0.0, 1.0])),
}


@dataclass
class PrimitiveTables:
    """Rows of each primitive kind, appended prim by prim."""

    prim_paths: list[str] = field(default_factory=list)
    spheres: list[tuple] = field(default_factory=list)
    ellipsoids: list[tuple] = field(default_factory=list)
    planes: list[tuple] = field(default_factory=list)
    csg_nodes: list[tuple] = field(default_factory=list)  # (op, left, right, leaf), post-order
    csg_leaves: list[tuple] = field(default_factory=list)  # (object_to_world, world_to_object, material, prim)
    csg_solids: list[tuple] = field(default_factory=list)  # (first node, root node, prim)

    def prim_index(self, prim: Usd.Prim) -> int:
        self.prim_paths.append(str(prim.GetPath()))
        return len(self.prim_paths) - 1

    def build(self) -> dict[str, object]:
        """IR tables; a kind without rows is ``None`` (absent from the IR)."""
        out: dict[str, object] = {"spheres": None, "ellipsoids": None, "planes": None, "csg": None}
        if self.spheres:
            out["spheres"] = make_table("spheres", **dict(zip(("center", "radius", "material", "prim"), zip(*self.spheres))))
        if self.ellipsoids:
            names = ("object_to_world", "world_to_object", "material", "prim")
            out["ellipsoids"] = make_table("ellipsoids", **dict(zip(names, zip(*self.ellipsoids))))
        if self.planes:
            names = ("center", "half_u", "half_v", "normal", "material", "prim")
            out["planes"] = make_table("planes", **dict(zip(names, zip(*self.planes))))
        if self.csg_solids:
            columns = dict(zip(("node_op", "node_left", "node_right", "node_leaf"), zip(*self.csg_nodes)))
            columns.update(zip(("leaf_object_to_world", "leaf_world_to_object", "leaf_material", "leaf_prim"), zip(*self.csg_leaves)))
            columns.update(zip(("first_node", "root", "prim"), zip(*self.csg_solids)))
            out["csg"] = make_table("csg", **columns)
        return out


def _positive_length(prim: Usd.Prim, name: str, collector: Collector) -> float | None:
    value = read(prim, name, "float", collector)
    if value is None:
        if get(prim, name, collector) is None:
            collector.error_at(prim, f"{name} must be a finite number > 0", name, None)
        return None
    if value <= 0:
        collector.error_at(prim, f"{name} must be a finite number > 0", name, value)
        return None
    return value


def add_sphere(prim: Usd.Prim, tables: PrimitiveTables, materials: MaterialTable, collector: Collector) -> None:
    radius = _positive_length(prim, "radius", collector)
    matrix = world_matrix(prim, collector)
    if radius is None or matrix is None:
        return
    material = materials.index_for(prim)
    scale = similarity_scale(matrix[:3, :3])
    # A textured sphere keeps its full transform: its (u, v) turn with it.
    if scale is not None and not materials.is_textured(material):
        tables.spheres.append((matrix[:3, 3].copy(), radius * scale, material, tables.prim_index(prim)))
        return
    to_world = matrix @ np.diag([radius, radius, radius, 1.0])
    tables.ellipsoids.append((to_world, np.linalg.inv(to_world), material, tables.prim_index(prim)))


def add_plane(prim: Usd.Prim, tables: PrimitiveTables, materials: MaterialTable, collector: Collector) -> None:
    width = _positive_length(prim, "width", collector)
    length = _positive_length(prim, "length", collector)
    axis = get(prim, "axis", collector)
    if axis not in _PLANE_AXES:
        collector.error_at(prim, "unknown token (allowed: X, Y, Z)", "axis", axis)
        return
    matrix = world_matrix(prim, collector)
    if width is None or length is None or matrix is None:
        return
    u_axis, v_axis, n_axis = _PLANE_AXES[axis]
    if get(prim, "orientation", collector) == UsdGeom.Tokens.leftHanded:
        n_axis = -n_axis
    linear = matrix[:3, :3]
    tables.planes.append(
        (
            matrix[:3, 3].copy(),
            linear @ (0.5 * width * u_axis),
            linear @ (0.5 * length * v_axis),
            transform_normal(matrix, n_axis),
            materials.index_for(prim),
            tables.prim_index(prim),
        )
    )


TRACED_GPRIMS = {"Sphere": add_sphere, "Plane": add_plane}
