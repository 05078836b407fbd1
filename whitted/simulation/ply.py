"""Ray trees and scenes as PLY, for any mesh viewer (MeshLab, Blender, plyfile).

Tree file: one ``vertex`` per ray end (x, y, z and a display colour by ray
kind) and one ``edge`` per ray with ``vertex1``, ``vertex2``, ``kind`` (0
primary, 1 reflected, 2 refracted, 3 shadow), ``depth`` and ``red``,
``green``, ``blue``: the intensity the ray returned, sRGB-encoded (shadow
rays: white if lit, black if blocked). Escaped rays end one scene diameter
away.

Scene file, from a snapshot's scene header: its ``objects`` (quadrics, that
is spheres, ellipsoids and CSG operands, tessellated as UV spheres; polygons
such as bounded planes as fans of triangles), coloured by their material
(vertex colours), plus the camera frustum and the view-plane outline as plain
edges (``vertex1``, ``vertex2`` only, which every reader accepts).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from plyfile import PlyData, PlyElement

from whitted.core.colours import srgb_encode
from whitted.core.files import atomic_path
from whitted.core.trace_format import iter_rays

KIND_CODES = {"primary": 0, "reflected": 1, "refracted": 2, "shadow": 3}
KIND_DISPLAY = {0: (31, 119, 180), 1: (44, 160, 44), 2: (148, 103, 189), 3: (255, 127, 14)}


def _rgb8(linear) -> tuple[int, int, int]:
    return tuple(int(round(v * 255)) for v in srgb_encode(linear))


def _write(path: str | Path, elements: list[PlyElement]) -> Path:
    with atomic_path(path) as tmp:
        PlyData(elements, text=False, byte_order="<").write(str(tmp))
    return Path(path)


def tree_elements(snapshot: dict, probe_index: int = 0) -> list[PlyElement]:
    probe = snapshot["probes"][probe_index]
    lights = {light["prim"]: light for light in snapshot.get("scene", {}).get("lights", [])}
    points = [np.asarray(r["origin"], float) for r in iter_rays(probe)]
    points += [np.asarray(r["hit"]["point"], float) for r in iter_rays(probe) if r["hit"]]
    reach = float(np.max(np.ptp(np.array(points), axis=0))) + 1.0 if points else 1.0
    vertices, edges = [], []

    def add_edge(a, b, kind: int, depth: int, color) -> None:
        display = KIND_DISPLAY[kind]
        vertices.append((*a, *display))
        vertices.append((*b, *display))
        edges.append((len(vertices) - 2, len(vertices) - 1, kind, depth, *color))

    for ray in iter_rays(probe):
        origin = np.asarray(ray["origin"], float)
        direction = np.asarray(ray["direction"], float)
        end = np.asarray(ray["hit"]["point"], float) if ray["hit"] else origin + reach * direction
        add_edge(origin, end, KIND_CODES[ray["kind"]], ray["depth"], _rgb8(ray["color"]))
        for shadow in (ray["hit"] or {}).get("shadows", []):
            start = np.asarray(shadow.get("origin") or ray["hit"]["point"], float)
            s_dir = np.asarray(shadow["direction"], float)
            if shadow["blocked_by"] is not None:
                s_end, color = start + shadow["blocked_by"]["t"] * s_dir, (0, 0, 0)
            else:
                light = lights.get(shadow["light"], {})
                if shadow["length"] is not None:
                    s_end = np.asarray(light.get("position", start + shadow["length"] * s_dir), float)
                else:
                    s_end = start + reach * s_dir
                color = (255, 255, 255)
            add_edge(start, s_end, 3, ray["depth"], color)
    vertex = np.array(vertices, dtype=[("x", "f4"), ("y", "f4"), ("z", "f4"), ("red", "u1"), ("green", "u1"), ("blue", "u1")])
    edge = np.array(
        edges,
        dtype=[("vertex1", "i4"), ("vertex2", "i4"), ("kind", "u1"), ("depth", "u1"), ("red", "u1"), ("green", "u1"), ("blue", "u1")],
    )
    return [PlyElement.describe(vertex, "vertex"), PlyElement.describe(edge, "edge")]


def write_tree_ply(path: str | Path, snapshot: dict, probe_index: int = 0) -> Path:
    """Write the rays of one probe as a PLY of edges."""
    return _write(path, tree_elements(snapshot, probe_index))


def _uv_sphere(stacks: int = 12, slices: int = 24) -> tuple[np.ndarray, np.ndarray]:
    """Unit sphere: vertices ``(V, 3)`` and triangles ``(F, 3)``."""
    theta = np.linspace(0, np.pi, stacks + 1)
    phi = np.linspace(0, 2 * np.pi, slices, endpoint=False)
    t, p = np.meshgrid(theta, phi, indexing="ij")
    verts = np.stack([np.sin(t) * np.cos(p), np.cos(t), np.sin(t) * np.sin(p)], axis=-1).reshape(-1, 3)
    faces = []
    for i in range(stacks):
        for j in range(slices):
            a, b = i * slices + j, i * slices + (j + 1) % slices
            c, d = a + slices, b + slices
            faces += [(a, c, b), (b, c, d)]
    return verts, np.array(faces)


def scene_elements(snapshot: dict) -> list[PlyElement]:
    """Faces of the snapshot's ``scene.objects`` and edges of its camera's frustum and view plane."""
    scene = snapshot.get("scene")
    if not scene:
        raise ValueError("the snapshot has no scene header: there is no scene to draw")
    sphere_v, sphere_f = _uv_sphere()
    vertices, faces, edges = [], [], []

    def mesh(points: np.ndarray, triangles: np.ndarray, color) -> None:
        base = len(vertices)
        rgb = _rgb8(color)
        vertices.extend((*p, *rgb) for p in points)
        faces.extend(([base + i for i in tri],) for tri in triangles)

    for obj in scene.get("objects", []):
        if obj["shape"] == "quadric":  # a CSG operand too: a solid appears as its operands
            to_world = np.asarray(obj["object_to_world"], dtype=float)
            mesh(sphere_v @ to_world[:3, :3].T + to_world[:3, 3], sphere_f, obj["color"])
        else:  # a planar polygon, as a fan of triangles
            points = np.asarray(obj["points"], dtype=float)
            mesh(points, np.array([(0, i, i + 1) for i in range(1, len(points) - 1)]), obj["color"])
    cam = scene.get("camera")
    if cam is not None:
        eye, origin, u, v = (np.asarray(cam[k], dtype=float) for k in ("eye", "window_origin", "window_u", "window_v"))
        corners = [origin, origin + u, origin + u + v, origin + v]
        base = len(vertices)
        vertices.append((*eye, 40, 40, 40))
        vertices.extend((*c, 40, 40, 40) for c in corners)
        for i in range(4):
            edges.append((base + 1 + i, base + 1 + (i + 1) % 4))  # the view-plane outline
            if cam["projection"] == "perspective":
                edges.append((base, base + 1 + i))  # the frustum
    vertex = np.array(vertices, dtype=[("x", "f4"), ("y", "f4"), ("z", "f4"), ("red", "u1"), ("green", "u1"), ("blue", "u1")])
    face = np.array(faces, dtype=[("vertex_indices", "i4", (3,))])
    # Edges carry only their two vertices (coloured by them): readers such as trimesh take
    # every edge property as an index and reject extra ones.
    edge = np.array(edges, dtype=[("vertex1", "i4"), ("vertex2", "i4")])
    return [PlyElement.describe(vertex, "vertex"), PlyElement.describe(face, "face"), PlyElement.describe(edge, "edge")]


def write_scene_ply(path: str | Path, snapshot: dict) -> Path:
    """Write the objects, frustum and view plane of a snapshot's scene header as a PLY."""
    return _write(path, scene_elements(snapshot))
