"""Shared fixtures: IR scenes built directly in NumPy, and USD scenes written to tmp files."""

from __future__ import annotations

import os
import shutil
import textwrap
from pathlib import Path

import numpy as np
import pytest

from whitted.core import ir

ROOT = Path(__file__).resolve().parent.parent
SCENES = ROOT / "scenes"

MATERIAL_DEFAULTS = dict(
    diffuse_color=(0.8, 0.8, 0.8), ka=0.1, kd=0.9, ks=0.0, specular_exponent=32.0, kr=0.0, kt=0.0, ior=1.5, fresnel=0
)


def make_ir(
    *,
    spheres=(),
    ellipsoids=(),
    planes=(),
    lights=(),
    materials=(MATERIAL_DEFAULTS,),
    camera=None,
    **settings,
) -> ir.SceneIR:
    """A validated SceneIR from Python lists, without USD.

    spheres: ``(center, radius, material)``; ellipsoids: ``(object_to_world 4x4, material)``;
    planes: ``(center, half_u, half_v, normal, material)``; lights: ``("point", position, color)``
    or ``("distant", direction_towards_light, color)``; materials: dicts overriding MATERIAL_DEFAULTS.
    """
    rows = [dict(MATERIAL_DEFAULTS, **m) for m in materials]
    table = ir.Materials(
        names=tuple(f"m{i}" for i in range(len(rows))),
        diffuse_color=np.array([r["diffuse_color"] for r in rows], dtype=np.float64),
        fresnel=np.array([r["fresnel"] for r in rows], dtype=np.int8),
        **{k: np.array([r[k] for r in rows], dtype=np.float64) for k in ("ka", "kd", "ks", "specular_exponent", "kr", "kt", "ior")},
    )
    paths: list[str] = []

    def prim(name: str) -> int:
        paths.append(name)
        return len(paths) - 1

    kw: dict = {}
    if spheres:
        kw["spheres"] = ir.Spheres(
            np.array([s[0] for s in spheres], dtype=np.float64),
            np.array([s[1] for s in spheres], dtype=np.float64),
            np.array([s[2] for s in spheres], dtype=np.int32),
            np.array([prim(f"/sphere{i}") for i in range(len(spheres))], dtype=np.int32),
        )
    if ellipsoids:
        to_world = np.array([e[0] for e in ellipsoids], dtype=np.float64)
        kw["ellipsoids"] = ir.Ellipsoids(
            to_world,
            np.linalg.inv(to_world),
            np.array([e[1] for e in ellipsoids], dtype=np.int32),
            np.array([prim(f"/ellipsoid{i}") for i in range(len(ellipsoids))], dtype=np.int32),
        )
    if planes:
        columns = [np.array([p[k] for p in planes], dtype=np.float64) for k in range(4)]
        columns[3] /= np.linalg.norm(columns[3], axis=1, keepdims=True)
        kw["planes"] = ir.Planes(
            *columns,
            np.array([p[4] for p in planes], dtype=np.int32),
            np.array([prim(f"/plane{i}") for i in range(len(planes))], dtype=np.int32),
        )
    if lights:
        kinds, pos, dirs = [], [], []
        for kind, vector, _ in lights:
            kinds.append(ir.LIGHT_POINT if kind == "point" else ir.LIGHT_DISTANT)
            v = np.array(vector, dtype=np.float64)
            pos.append(v if kind == "point" else np.zeros(3))
            dirs.append(np.zeros(3) if kind == "point" else v / np.linalg.norm(v))
        kw["lights"] = ir.Lights(
            np.array(kinds, dtype=np.int8),
            np.array(pos),
            np.array(dirs),
            np.array([l[2] for l in lights], dtype=np.float64),
            np.zeros(len(lights)),
            np.array([prim(f"/light{i}") for i in range(len(lights))], dtype=np.int32),
        )
    base = dict(width=64, height=48)
    base.update(settings)
    s = ir.Settings(**base)
    if camera is None:
        camera = ir.look_at_camera((0, 0, 5), (0, 0, 0), aspect=s.width / s.height)
    return ir.make_scene(camera=camera, settings=s, materials=table, prim_paths=tuple(paths), **kw)


@pytest.fixture
def usda(tmp_path):
    """Write a .usda layer from text (dedented) and return its path."""

    def write(text: str, name: str = "scene.usda") -> Path:
        path = tmp_path / name
        path.write_text("#usda 1.0\n" + textwrap.dedent(text).lstrip("\n"))
        return path

    return write


def require_tool(name: str, debian_package: str) -> str:
    """The path of command ``name``, or skip the test saying how to get it.

    Under CI (``CI=true``) a missing tool fails instead: ``make test``
    installs it there, so its absence is a broken set-up, not a choice.
    """
    path = shutil.which(name)
    if path:
        return path
    reason = f"{name} is not installed (Debian package {debian_package}; make test installs it when run as root)"
    if os.environ.get("CI", "").lower() == "true":
        pytest.fail(reason)
    pytest.skip(reason)
