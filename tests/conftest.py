"""Shared fixtures: IR scenes built without USD (through SceneBuilder), and USD scenes written to tmp files."""

from __future__ import annotations

import dataclasses
import os
import shutil
import textwrap
from pathlib import Path

import pytest

from whitted import SceneBuilder
from whitted.builder import DEFAULT_MATERIAL
from whitted.core import ir
from whitted.options import SETTING_FIELDS

ROOT = Path(__file__).resolve().parent.parent
SCENES = ROOT / "scenes"

SHOWCASE = SCENES / "whitted_1980.usda"


@pytest.fixture(scope="session")
def showcase():
    """``scenes/whitted_1980.usda`` compiled once per test process, at its own settings (a SceneIR is not
    changed in place: take ``with_settings`` copies)."""
    from whitted.compiler import compile_file

    return compile_file(SHOWCASE)


MATERIAL_DEFAULTS = dict(DEFAULT_MATERIAL, fresnel=ir.FRESNEL_MODES.index(DEFAULT_MATERIAL["fresnel"]))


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
    """A validated SceneIR from Python lists, without USD, through :class:`whitted.SceneBuilder`.

    spheres: ``(center, radius, material)``; ellipsoids: ``(object_to_world 4x4, material)``;
    planes: ``(center, half_u, half_v, normal, material)``; lights: ``("point", position, color)``
    or ``("distant", direction_towards_light, color)``; materials: dicts overriding MATERIAL_DEFAULTS
    (``fresnel`` as an index into ``ir.FRESNEL_MODES``), named ``m0``, ``m1``, ...; settings by the
    IR's field names (``max_depth``, ``samples_per_pixel``, ...), 64x48 unless given; camera: an
    ``ir.Camera``, by default at (0, 0, 5) looking at the origin.
    """
    builder = SceneBuilder()
    for i, overrides in enumerate(materials):
        row = dict(MATERIAL_DEFAULTS, **overrides)
        builder.material(f"m{i}", **dict(row, fresnel=ir.FRESNEL_MODES[row["fresnel"]]))
    for i, (center, radius, material) in enumerate(spheres):
        builder.sphere(center, radius, material=f"m{material}", name=f"/sphere{i}")
    for i, (to_world, material) in enumerate(ellipsoids):
        builder.sphere(transform=to_world, keep_transform=True, material=f"m{material}", name=f"/ellipsoid{i}")
    for i, (center, half_u, half_v, normal, material) in enumerate(planes):
        builder.plane(center, half_u=half_u, half_v=half_v, normal=normal, material=f"m{material}", name=f"/plane{i}")
    for i, (kind, vector, color) in enumerate(lights):
        if kind == "point":
            builder.point_light(vector, color=color, name=f"/light{i}")
        else:
            builder.distant_light(vector, color=color, name=f"/light{i}")
    option_names = {field: option for option, field in SETTING_FIELDS.items()}
    builder.settings(**{option_names[field]: value for field, value in dict(dict(width=64, height=48), **settings).items()})
    builder.camera((0, 0, 5), (0, 0, 0), name="")
    scene = builder.build()
    return scene if camera is None else ir.validate(dataclasses.replace(scene, camera=camera))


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


def a3_subset(folder, cases):
    """A copy of Assignment 3 in ``folder`` holding only ``cases`` (names after expansion), with their settings and probes."""
    import json

    from whitted.batch.assignment import expand_variants, load_assignment

    a3 = SCENES / "assignments" / "a3"
    shutil.copytree(a3, folder)
    chosen = {case.name: case for case in expand_variants(load_assignment(a3)).cases}
    lines = ['title = "Assignment 3, a few cases"']
    for name in cases:
        case = chosen[name]
        lines += ["", "[[cases]]", f"name = {json.dumps(case.name)}", f"scene = {json.dumps(case.scene)}",
                  f"probes = {json.dumps([list(p) for p in case.probes])}", f"points = {json.dumps(case.points)}"]
        lines += [f"{key} = {json.dumps(value)}" for key, value in case.settings.items()]
        if case.variants:
            lines.append("variants = { " + ", ".join(f"{k} = {json.dumps(v)}" for k, v in case.variants.items()) + " }")
    (folder / "assignment.toml").write_text("\n".join(lines) + "\n")
    return folder
