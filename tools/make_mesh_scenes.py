"""Write the mesh scenes: ``scenes/mesh_icosphere.usda`` and ``scenes/mesh_teapot.usda`` (with ``scenes/meshes/teapot.usdc``).

Run by hand (it needs ``pxr``); the scenes it writes are committed::

    python tools/make_mesh_scenes.py            # writes into scenes/

* **mesh_icosphere**: two icospheres of 320 faces (a 2-times subdivided
  icosahedron) on a floor, one flat-shaded (no normals: each triangle shows
  its geometric normal) and one smooth (vertex normals, the unit sphere's);
  small enough to render in tests.
* **mesh_teapot**: the Utah teapot, Martin Newell's 32 bicubic Bezier
  patches (1975; the public data set, given below as its 290 distinct control
  points and each patch's 16 of them), each patch evaluated on a
  ``TEAPOT_STEPS`` x ``TEAPOT_STEPS`` grid and cut into two triangles a cell:
  102,080 triangles once the degenerate ones at the lid's knob and the bottom's
  centre are dropped. The corners shared by neighbouring patches are welded,
  and the smooth normals are the area-weighted average of the welded
  triangles' normals. The patches are Z-up; the scene is Y-up, so the points
  are turned by -90 degrees about X. The mesh goes into a binary layer that
  the scene references (its text would be some 5 MB).

Both scenes are kept simple for other renderers (a POV-Ray ``mesh2`` export):
one camera, one point light, ambient, background, a floor plane, the meshes
and their materials, nothing else.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
from pxr import Gf, Sdf, Usd, UsdGeom, UsdShade, Vt

ROOT = Path(__file__).resolve().parent.parent
TEAPOT_STEPS = 40
"""Grid cells along each parameter of a Bezier patch: 32 x 32 x 2 triangles a patch."""

# Newell's teapot (public domain): distinct control points (x, y, z), Z up.
TEAPOT_POINTS = np.array([
    (1.4, 0, 2.4), (1.4, -0.784, 2.4), (0.784, -1.4, 2.4), (0, -1.4, 2.4), (1.3375, 0, 2.53125),
    (1.3375, -0.749, 2.53125), (0.749, -1.3375, 2.53125), (0, -1.3375, 2.53125), (1.4375, 0, 2.53125), (1.4375, -0.805, 2.53125),
    (0.805, -1.4375, 2.53125), (0, -1.4375, 2.53125), (1.5, 0, 2.4), (1.5, -0.84, 2.4), (0.84, -1.5, 2.4),
    (0, -1.5, 2.4), (-0.784, -1.4, 2.4), (-1.4, -0.784, 2.4), (-1.4, 0, 2.4), (-0.749, -1.3375, 2.53125),
    (-1.3375, -0.749, 2.53125), (-1.3375, 0, 2.53125), (-0.805, -1.4375, 2.53125), (-1.4375, -0.805, 2.53125), (-1.4375, 0, 2.53125),
    (-0.84, -1.5, 2.4), (-1.5, -0.84, 2.4), (-1.5, 0, 2.4), (-1.4, 0.784, 2.4), (-0.784, 1.4, 2.4),
    (0, 1.4, 2.4), (-1.3375, 0.749, 2.53125), (-0.749, 1.3375, 2.53125), (0, 1.3375, 2.53125), (-1.4375, 0.805, 2.53125),
    (-0.805, 1.4375, 2.53125), (0, 1.4375, 2.53125), (-1.5, 0.84, 2.4), (-0.84, 1.5, 2.4), (0, 1.5, 2.4),
    (0.784, 1.4, 2.4), (1.4, 0.784, 2.4), (0.749, 1.3375, 2.53125), (1.3375, 0.749, 2.53125), (0.805, 1.4375, 2.53125),
    (1.4375, 0.805, 2.53125), (0.84, 1.5, 2.4), (1.5, 0.84, 2.4), (1.75, 0, 1.875), (1.75, -0.98, 1.875),
    (0.98, -1.75, 1.875), (0, -1.75, 1.875), (2, 0, 1.35), (2, -1.12, 1.35), (1.12, -2, 1.35),
    (0, -2, 1.35), (2, 0, 0.9), (2, -1.12, 0.9), (1.12, -2, 0.9), (0, -2, 0.9),
    (-0.98, -1.75, 1.875), (-1.75, -0.98, 1.875), (-1.75, 0, 1.875), (-1.12, -2, 1.35), (-2, -1.12, 1.35),
    (-2, 0, 1.35), (-1.12, -2, 0.9), (-2, -1.12, 0.9), (-2, 0, 0.9), (-1.75, 0.98, 1.875),
    (-0.98, 1.75, 1.875), (0, 1.75, 1.875), (-2, 1.12, 1.35), (-1.12, 2, 1.35), (0, 2, 1.35),
    (-2, 1.12, 0.9), (-1.12, 2, 0.9), (0, 2, 0.9), (0.98, 1.75, 1.875), (1.75, 0.98, 1.875),
    (1.12, 2, 1.35), (2, 1.12, 1.35), (1.12, 2, 0.9), (2, 1.12, 0.9), (2, 0, 0.45),
    (2, -1.12, 0.45), (1.12, -2, 0.45), (0, -2, 0.45), (1.5, 0, 0.225), (1.5, -0.84, 0.225),
    (0.84, -1.5, 0.225), (0, -1.5, 0.225), (1.5, 0, 0.15), (1.5, -0.84, 0.15), (0.84, -1.5, 0.15),
    (0, -1.5, 0.15), (-1.12, -2, 0.45), (-2, -1.12, 0.45), (-2, 0, 0.45), (-0.84, -1.5, 0.225),
    (-1.5, -0.84, 0.225), (-1.5, 0, 0.225), (-0.84, -1.5, 0.15), (-1.5, -0.84, 0.15), (-1.5, 0, 0.15),
    (-2, 1.12, 0.45), (-1.12, 2, 0.45), (0, 2, 0.45), (-1.5, 0.84, 0.225), (-0.84, 1.5, 0.225),
    (0, 1.5, 0.225), (-1.5, 0.84, 0.15), (-0.84, 1.5, 0.15), (0, 1.5, 0.15), (1.12, 2, 0.45),
    (2, 1.12, 0.45), (0.84, 1.5, 0.225), (1.5, 0.84, 0.225), (0.84, 1.5, 0.15), (1.5, 0.84, 0.15),
    (-1.6, 0, 2.025), (-1.6, -0.3, 2.025), (-1.5, -0.3, 2.25), (-1.5, 0, 2.25), (-2.3, 0, 2.025),
    (-2.3, -0.3, 2.025), (-2.5, -0.3, 2.25), (-2.5, 0, 2.25), (-2.7, 0, 2.025), (-2.7, -0.3, 2.025),
    (-3, -0.3, 2.25), (-3, 0, 2.25), (-2.7, 0, 1.8), (-2.7, -0.3, 1.8), (-3, -0.3, 1.8),
    (-3, 0, 1.8), (-1.5, 0.3, 2.25), (-1.6, 0.3, 2.025), (-2.5, 0.3, 2.25), (-2.3, 0.3, 2.025),
    (-3, 0.3, 2.25), (-2.7, 0.3, 2.025), (-3, 0.3, 1.8), (-2.7, 0.3, 1.8), (-2.7, 0, 1.575),
    (-2.7, -0.3, 1.575), (-3, -0.3, 1.35), (-3, 0, 1.35), (-2.5, 0, 1.125), (-2.5, -0.3, 1.125),
    (-2.65, -0.3, 0.9375), (-2.65, 0, 0.9375), (-2, -0.3, 0.9), (-1.9, -0.3, 0.6), (-1.9, 0, 0.6),
    (-3, 0.3, 1.35), (-2.7, 0.3, 1.575), (-2.65, 0.3, 0.9375), (-2.5, 0.3, 1.125), (-1.9, 0.3, 0.6),
    (-2, 0.3, 0.9), (1.7, 0, 1.425), (1.7, -0.66, 1.425), (1.7, -0.66, 0.6), (1.7, 0, 0.6),
    (2.6, 0, 1.425), (2.6, -0.66, 1.425), (3.1, -0.66, 0.825), (3.1, 0, 0.825), (2.3, 0, 2.1),
    (2.3, -0.25, 2.1), (2.4, -0.25, 2.025), (2.4, 0, 2.025), (2.7, 0, 2.4), (2.7, -0.25, 2.4),
    (3.3, -0.25, 2.4), (3.3, 0, 2.4), (1.7, 0.66, 0.6), (1.7, 0.66, 1.425), (3.1, 0.66, 0.825),
    (2.6, 0.66, 1.425), (2.4, 0.25, 2.025), (2.3, 0.25, 2.1), (3.3, 0.25, 2.4), (2.7, 0.25, 2.4),
    (2.8, 0, 2.475), (2.8, -0.25, 2.475), (3.525, -0.25, 2.49375), (3.525, 0, 2.49375), (2.9, 0, 2.475),
    (2.9, -0.15, 2.475), (3.45, -0.15, 2.5125), (3.45, 0, 2.5125), (2.8, 0, 2.4), (2.8, -0.15, 2.4),
    (3.2, -0.15, 2.4), (3.2, 0, 2.4), (3.525, 0.25, 2.49375), (2.8, 0.25, 2.475), (3.45, 0.15, 2.5125),
    (2.9, 0.15, 2.475), (3.2, 0.15, 2.4), (2.8, 0.15, 2.4), (0, 0, 3.15), (0.8, 0, 3.15),
    (0.8, -0.45, 3.15), (0.45, -0.8, 3.15), (0, -0.8, 3.15), (0, 0, 2.85), (0.2, 0, 2.7),
    (0.2, -0.112, 2.7), (0.112, -0.2, 2.7), (0, -0.2, 2.7), (-0.45, -0.8, 3.15), (-0.8, -0.45, 3.15),
    (-0.8, 0, 3.15), (-0.112, -0.2, 2.7), (-0.2, -0.112, 2.7), (-0.2, 0, 2.7), (-0.8, 0.45, 3.15),
    (-0.45, 0.8, 3.15), (0, 0.8, 3.15), (-0.2, 0.112, 2.7), (-0.112, 0.2, 2.7), (0, 0.2, 2.7),
    (0.45, 0.8, 3.15), (0.8, 0.45, 3.15), (0.112, 0.2, 2.7), (0.2, 0.112, 2.7), (0.4, 0, 2.55),
    (0.4, -0.224, 2.55), (0.224, -0.4, 2.55), (0, -0.4, 2.55), (1.3, 0, 2.55), (1.3, -0.728, 2.55),
    (0.728, -1.3, 2.55), (0, -1.3, 2.55), (1.3, 0, 2.4), (1.3, -0.728, 2.4), (0.728, -1.3, 2.4),
    (0, -1.3, 2.4), (-0.224, -0.4, 2.55), (-0.4, -0.224, 2.55), (-0.4, 0, 2.55), (-0.728, -1.3, 2.55),
    (-1.3, -0.728, 2.55), (-1.3, 0, 2.55), (-0.728, -1.3, 2.4), (-1.3, -0.728, 2.4), (-1.3, 0, 2.4),
    (-0.4, 0.224, 2.55), (-0.224, 0.4, 2.55), (0, 0.4, 2.55), (-1.3, 0.728, 2.55), (-0.728, 1.3, 2.55),
    (0, 1.3, 2.55), (-1.3, 0.728, 2.4), (-0.728, 1.3, 2.4), (0, 1.3, 2.4), (0.224, 0.4, 2.55),
    (0.4, 0.224, 2.55), (0.728, 1.3, 2.55), (1.3, 0.728, 2.55), (0.728, 1.3, 2.4), (1.3, 0.728, 2.4),
    (0, 0, 0), (1.425, 0, 0), (1.425, 0.798, 0), (0.798, 1.425, 0), (0, 1.425, 0),
    (1.5, 0, 0.075), (1.5, 0.84, 0.075), (0.84, 1.5, 0.075), (0, 1.5, 0.075), (-0.798, 1.425, 0),
    (-1.425, 0.798, 0), (-1.425, 0, 0), (-0.84, 1.5, 0.075), (-1.5, 0.84, 0.075), (-1.5, 0, 0.075),
    (-1.425, -0.798, 0), (-0.798, -1.425, 0), (0, -1.425, 0), (-1.5, -0.84, 0.075), (-0.84, -1.5, 0.075),
    (0, -1.5, 0.075), (0.798, -1.425, 0), (1.425, -0.798, 0), (0.84, -1.5, 0.075), (1.5, -0.84, 0.075),
])
TEAPOT_PATCHES = np.array([
    (0, 1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15),
    (3, 16, 17, 18, 7, 19, 20, 21, 11, 22, 23, 24, 15, 25, 26, 27),
    (18, 28, 29, 30, 21, 31, 32, 33, 24, 34, 35, 36, 27, 37, 38, 39),
    (30, 40, 41, 0, 33, 42, 43, 4, 36, 44, 45, 8, 39, 46, 47, 12),
    (12, 13, 14, 15, 48, 49, 50, 51, 52, 53, 54, 55, 56, 57, 58, 59),
    (15, 25, 26, 27, 51, 60, 61, 62, 55, 63, 64, 65, 59, 66, 67, 68),
    (27, 37, 38, 39, 62, 69, 70, 71, 65, 72, 73, 74, 68, 75, 76, 77),
    (39, 46, 47, 12, 71, 78, 79, 48, 74, 80, 81, 52, 77, 82, 83, 56),
    (56, 57, 58, 59, 84, 85, 86, 87, 88, 89, 90, 91, 92, 93, 94, 95),
    (59, 66, 67, 68, 87, 96, 97, 98, 91, 99, 100, 101, 95, 102, 103, 104),
    (68, 75, 76, 77, 98, 105, 106, 107, 101, 108, 109, 110, 104, 111, 112, 113),
    (77, 82, 83, 56, 107, 114, 115, 84, 110, 116, 117, 88, 113, 118, 119, 92),
    (120, 121, 122, 123, 124, 125, 126, 127, 128, 129, 130, 131, 132, 133, 134, 135),
    (123, 136, 137, 120, 127, 138, 139, 124, 131, 140, 141, 128, 135, 142, 143, 132),
    (132, 133, 134, 135, 144, 145, 146, 147, 148, 149, 150, 151, 68, 152, 153, 154),
    (135, 142, 143, 132, 147, 155, 156, 144, 151, 157, 158, 148, 154, 159, 160, 68),
    (161, 162, 163, 164, 165, 166, 167, 168, 169, 170, 171, 172, 173, 174, 175, 176),
    (164, 177, 178, 161, 168, 179, 180, 165, 172, 181, 182, 169, 176, 183, 184, 173),
    (173, 174, 175, 176, 185, 186, 187, 188, 189, 190, 191, 192, 193, 194, 195, 196),
    (176, 183, 184, 173, 188, 197, 198, 185, 192, 199, 200, 189, 196, 201, 202, 193),
    (203, 203, 203, 203, 204, 205, 206, 207, 208, 208, 208, 208, 209, 210, 211, 212),
    (203, 203, 203, 203, 207, 213, 214, 215, 208, 208, 208, 208, 212, 216, 217, 218),
    (203, 203, 203, 203, 215, 219, 220, 221, 208, 208, 208, 208, 218, 222, 223, 224),
    (203, 203, 203, 203, 221, 225, 226, 204, 208, 208, 208, 208, 224, 227, 228, 209),
    (209, 210, 211, 212, 229, 230, 231, 232, 233, 234, 235, 236, 237, 238, 239, 240),
    (212, 216, 217, 218, 232, 241, 242, 243, 236, 244, 245, 246, 240, 247, 248, 249),
    (218, 222, 223, 224, 243, 250, 251, 252, 246, 253, 254, 255, 249, 256, 257, 258),
    (224, 227, 228, 209, 252, 259, 260, 229, 255, 261, 262, 233, 258, 263, 264, 237),
    (265, 265, 265, 265, 266, 267, 268, 269, 270, 271, 272, 273, 92, 119, 118, 113),
    (265, 265, 265, 265, 269, 274, 275, 276, 273, 277, 278, 279, 113, 112, 111, 104),
    (265, 265, 265, 265, 276, 280, 281, 282, 279, 283, 284, 285, 104, 103, 102, 95),
    (265, 265, 265, 265, 282, 286, 287, 266, 285, 288, 289, 270, 95, 94, 93, 92),
])
"""Each row: one bicubic patch, its 4 x 4 control points (rows of TEAPOT_POINTS), u fastest."""


# --------------------------------------------------------------------------- geometry


def icosphere(subdivisions: int) -> tuple[np.ndarray, np.ndarray]:
    """``(points (V, 3), triangles (F, 3))`` of the unit icosphere, counter-clockwise seen from outside."""
    t = (1 + 5**0.5) / 2
    points = [(-1, t, 0), (1, t, 0), (-1, -t, 0), (1, -t, 0), (0, -1, t), (0, 1, t),
              (0, -1, -t), (0, 1, -t), (t, 0, -1), (t, 0, 1), (-t, 0, -1), (-t, 0, 1)]
    faces = [(0, 11, 5), (0, 5, 1), (0, 1, 7), (0, 7, 10), (0, 10, 11), (1, 5, 9), (5, 11, 4), (11, 10, 2), (10, 7, 6),
             (7, 1, 8), (3, 9, 4), (3, 4, 2), (3, 2, 6), (3, 6, 8), (3, 8, 9), (4, 9, 5), (2, 4, 11), (6, 2, 10),
             (8, 6, 7), (9, 8, 1)]
    points = [np.array(p, dtype=np.float64) / np.linalg.norm(p) for p in points]
    for _ in range(subdivisions):
        middle: dict[tuple[int, int], int] = {}

        def midpoint(a: int, b: int) -> int:
            key = (min(a, b), max(a, b))
            if key not in middle:
                m = points[a] + points[b]
                points.append(m / np.linalg.norm(m))
                middle[key] = len(points) - 1
            return middle[key]

        finer = []
        for a, b, c in faces:
            ab, bc, ca = midpoint(a, b), midpoint(b, c), midpoint(c, a)
            finer += [(a, ab, ca), (b, bc, ab), (c, ca, bc), (ab, bc, ca)]
        faces = finer
    return np.array(points), np.array(faces)


def bezier_patches(steps: int) -> np.ndarray:
    """``(32, steps + 1, steps + 1, 3)`` points of every teapot patch on a regular (u, v) grid, Z up."""
    s = np.linspace(0.0, 1.0, steps + 1)
    bernstein = np.stack([(1 - s) ** 3, 3 * s * (1 - s) ** 2, 3 * s**2 * (1 - s), s**3], axis=1)  # (steps + 1, 4)
    control = TEAPOT_POINTS[TEAPOT_PATCHES].reshape(32, 4, 4, 3)  # (patch, v, u, xyz)
    return np.einsum("av,bu,pvuk->pabk", bernstein, bernstein, control)


def teapot(steps: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(points (V, 3), triangles (F, 3), normals (V, 3))``: the welded, Y-up teapot with area-weighted vertex normals."""
    grid = bezier_patches(steps)
    n = steps + 1
    index = np.arange(32 * n * n).reshape(32, n, n)
    a, b = index[:, :-1, :-1], index[:, :-1, 1:]
    c, d = index[:, 1:, 1:], index[:, 1:, :-1]
    triangles = np.concatenate([np.stack([a, b, c], -1).reshape(-1, 3), np.stack([a, c, d], -1).reshape(-1, 3)])
    # Weld the corners that neighbouring patches (and the poles) share: equal up to rounding.
    points = grid.reshape(-1, 3)
    welded, remap = np.unique(np.round(points, 9), axis=0, return_inverse=True)
    triangles = remap.reshape(-1)[triangles]
    distinct = (triangles[:, 0] != triangles[:, 1]) & (triangles[:, 1] != triangles[:, 2]) & (triangles[:, 2] != triangles[:, 0])
    triangles = triangles[distinct]
    welded = welded @ np.array([[1.0, 0, 0], [0, 0, 1.0], [0, -1.0, 0]]).T  # Z up -> Y up: (x, y, z) -> (x, z, -y)
    corners = welded[triangles]
    face_normals = np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0])  # length: twice the area
    normals = np.zeros_like(welded)
    for k in range(3):
        np.add.at(normals, triangles[:, k], face_normals)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    return welded, triangles, normals


# --------------------------------------------------------------------------- USD


def _xform_look_at(prim: Usd.Prim, eye, target) -> None:
    """Give ``prim`` (a camera) one ``xformOp:transform``: at ``eye``, looking at ``target``, Y up."""
    view = Gf.Matrix4d().SetLookAt(Gf.Vec3d(*eye), Gf.Vec3d(*target), Gf.Vec3d(0, 1, 0))
    UsdGeom.Xformable(prim).AddTransformOp().Set(view.GetInverse())


def _camera(stage: Usd.Stage, eye, target, focal_length: float) -> None:
    camera = UsdGeom.Camera.Define(stage, "/World/Camera")
    camera.CreateFocalLengthAttr(focal_length)
    camera.CreateHorizontalApertureAttr(36.0)
    camera.CreateVerticalApertureAttr(27.0)
    _xform_look_at(camera.GetPrim(), eye, target)


def _material(stage: Usd.Stage, path: str, colour, ka: float, kd: float, ks: float = 0.0, exponent: float = 0.0) -> UsdShade.Material:
    material = UsdShade.Material.Define(stage, path)
    prim = material.GetPrim()
    prim.AddAppliedSchema("WhittedMaterialAPI")
    prim.CreateAttribute("whitted:diffuseColor", Sdf.ValueTypeNames.Color3f, custom=False).Set(Gf.Vec3f(*colour))
    for name, value in (("ka", ka), ("kd", kd), ("ks", ks), ("specularExponent", exponent)):
        if value:
            prim.CreateAttribute(f"whitted:{name}", Sdf.ValueTypeNames.Float, custom=False).Set(value)
    return material


def _bind(prim: Usd.Prim, material: UsdShade.Material) -> None:
    UsdShade.MaterialBindingAPI.Apply(prim).Bind(material)


def _floor(stage: Usd.Stage, material: UsdShade.Material, width: float, length: float) -> None:
    floor = UsdGeom.Plane.Define(stage, "/World/Floor")
    floor.CreateAxisAttr("Y")
    floor.CreateWidthAttr(width)
    floor.CreateLengthAttr(length)
    _bind(floor.GetPrim(), material)


def _point_light(stage: Usd.Stage, position, intensity: float) -> None:
    from pxr import UsdLux

    light = UsdLux.SphereLight.Define(stage, "/World/Light")
    light.CreateIntensityAttr(intensity)
    light.CreateRadiusAttr(0.1)
    light.AddTranslateOp().Set(Gf.Vec3d(*position))


def _render_settings(stage: Usd.Stage, width: int, height: int, depth: int, background, ambient) -> None:
    from pxr import UsdRender

    settings = UsdRender.Settings.Define(stage, "/Render/Settings")
    prim = settings.GetPrim()
    prim.AddAppliedSchema("WhittedRenderSettingsAPI")
    settings.CreateResolutionAttr(Gf.Vec2i(width, height))
    settings.CreateCameraRel().SetTargets(["/World/Camera"])
    prim.CreateAttribute("whitted:maxDepth", Sdf.ValueTypeNames.Int, custom=False).Set(depth)
    prim.CreateAttribute("whitted:backgroundColor", Sdf.ValueTypeNames.Color3f, custom=False).Set(Gf.Vec3f(*background))
    prim.CreateAttribute("whitted:ambientLight", Sdf.ValueTypeNames.Color3f, custom=False).Set(Gf.Vec3f(*ambient))
    stage.SetMetadata("renderSettingsPrimPath", "/Render/Settings")


def _new_stage(path: Path, doc: str) -> Usd.Stage:
    stage = Usd.Stage.CreateNew(str(path))
    stage.GetRootLayer().documentation = doc
    UsdGeom.SetStageUpAxis(stage, UsdGeom.Tokens.y)
    UsdGeom.SetStageMetersPerUnit(stage, 1.0)
    stage.SetDefaultPrim(UsdGeom.Xform.Define(stage, "/World").GetPrim())
    return stage


def _define_mesh(stage_or_layer_stage: Usd.Stage, path: str, points, triangles, normals=None) -> UsdGeom.Mesh:
    mesh = UsdGeom.Mesh.Define(stage_or_layer_stage, path)
    mesh.CreatePointsAttr(Vt.Vec3fArray.FromNumpy(np.asarray(points, np.float32)))
    mesh.CreateFaceVertexCountsAttr(Vt.IntArray.FromNumpy(np.full(len(triangles), 3, dtype=np.int32)))
    mesh.CreateFaceVertexIndicesAttr(Vt.IntArray.FromNumpy(np.asarray(triangles, np.int32).reshape(-1)))
    mesh.CreateSubdivisionSchemeAttr(UsdGeom.Tokens.none)
    if normals is not None:
        primvar = UsdGeom.PrimvarsAPI(mesh).CreatePrimvar("normals", Sdf.ValueTypeNames.Normal3fArray, UsdGeom.Tokens.vertex)
        primvar.Set(Vt.Vec3fArray.FromNumpy(np.asarray(normals, np.float32)))
    extent = np.stack([np.min(points, axis=0), np.max(points, axis=0)]).astype(np.float32)
    mesh.CreateExtentAttr(Vt.Vec3fArray.FromNumpy(extent))
    return mesh


ICOSPHERE_DOC = """mesh_icosphere: triangle meshes, flat and smooth shading.

    What it teaches: a UsdGeomMesh is traced as its triangles, with the
    watertight ray-triangle test (no ray slips through a shared edge). Two
    icospheres of 320 triangles stand on a floor. The LEFT one authors no
    normals: every triangle is lit by its own geometric normal, so its facets
    show (flat shading). The RIGHT one authors vertex normals (the sphere's
    own): the normal at a hit is interpolated from the triangle's corners
    (Phong's normal interpolation), so the sphere looks round except at its
    silhouette and in the shape of its shadow, which are still the polygons'.
    Written by tools/make_mesh_scenes.py.
    """


def write_icosphere_scene(path: Path) -> None:
    stage = _new_stage(path, ICOSPHERE_DOC)
    _camera(stage, eye=(0.0, 2.6, 7.0), target=(0.0, 0.9, 0.0), focal_length=35)
    UsdGeom.Scope.Define(stage, "/World/Looks")
    floor = _material(stage, "/World/Looks/Floor", (0.8, 0.8, 0.75), ka=0.08, kd=0.85)
    ball = _material(stage, "/World/Looks/Ball", (0.25, 0.45, 0.85), ka=0.08, kd=0.75, ks=0.5, exponent=60)
    _floor(stage, floor, 12.0, 10.0)
    points, triangles = icosphere(2)
    for name, x, normals in (("Flat", -1.3, None), ("Smooth", 1.3, points)):
        mesh = _define_mesh(stage, f"/World/{name}", points, triangles, normals)
        mesh.AddTranslateOp().Set(Gf.Vec3d(x, 1.0, 0.0))
        _bind(mesh.GetPrim(), ball)
    _point_light(stage, (4.0, 7.0, 5.0), 1.0)
    _render_settings(stage, 320, 240, 3, background=(0.05, 0.06, 0.08), ambient=(1, 1, 1))
    stage.GetRootLayer().Save()


TEAPOT_DOC = """mesh_teapot: the Utah teapot, 102,080 smooth-shaded triangles.

    What it teaches: a big triangle mesh traced with smooth (interpolated)
    normals. Martin Newell's teapot (1975), the 32 bicubic Bezier patches of
    the public data set, tessellated by tools/make_mesh_scenes.py into
    102,080 triangles with area-weighted vertex normals (the mesh itself is in
    meshes/teapot.usdc, which this layer references). One point light, a
    diffuse and specular glaze, a matte floor; depth 3 (nothing here is a
    mirror or glass, so the depth only bounds the work). The highlight on
    the body is smooth although every triangle is flat: only the normals are
    interpolated, as the teapot's silhouette and shadow edge show if you
    look closely.
    """


def write_teapot_scene(path: Path, mesh_path: Path, steps: int = TEAPOT_STEPS) -> None:
    points, triangles, normals = teapot(steps)
    mesh_path.parent.mkdir(parents=True, exist_ok=True)
    mesh_stage = Usd.Stage.CreateNew(str(mesh_path))
    mesh_stage.SetDefaultPrim(_define_mesh(mesh_stage, "/Teapot", points, triangles, normals).GetPrim())
    mesh_stage.GetRootLayer().documentation = (
        "The Utah teapot (Martin Newell, 1975): its 32 Bezier patches tessellated by tools/make_mesh_scenes.py"
    )
    mesh_stage.GetRootLayer().Save()

    stage = _new_stage(path, TEAPOT_DOC)
    _camera(stage, eye=(0.0, 5.2, 9.5), target=(0.2, 1.35, 0.0), focal_length=40)
    UsdGeom.Scope.Define(stage, "/World/Looks")
    floor = _material(stage, "/World/Looks/Floor", (0.75, 0.75, 0.72), ka=0.1, kd=0.8)
    glaze = _material(stage, "/World/Looks/Glaze", (0.85, 0.42, 0.25), ka=0.1, kd=0.7, ks=0.6, exponent=80)
    _floor(stage, floor, 16.0, 12.0)
    teapot_prim = stage.DefinePrim("/World/Teapot")
    teapot_prim.GetReferences().AddReference(mesh_path.relative_to(path.parent).as_posix())
    _bind(teapot_prim, glaze)
    _point_light(stage, (5.0, 9.0, 6.0), 1.0)
    _render_settings(stage, 640, 480, 3, background=(0.1, 0.12, 0.16), ambient=(1, 1, 1))
    stage.GetRootLayer().Save()


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--out", type=Path, default=ROOT / "scenes", help="the folder to write the scenes into")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    for old in (args.out / "mesh_icosphere.usda", args.out / "mesh_teapot.usda", args.out / "meshes" / "teapot.usdc"):
        old.unlink(missing_ok=True)  # Usd.Stage.CreateNew refuses a layer that exists
    write_icosphere_scene(args.out / "mesh_icosphere.usda")
    write_teapot_scene(args.out / "mesh_teapot.usda", args.out / "meshes" / "teapot.usdc")
    print(f"wrote {args.out / 'mesh_icosphere.usda'}, {args.out / 'mesh_teapot.usda'} and {args.out / 'meshes' / 'teapot.usdc'}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
