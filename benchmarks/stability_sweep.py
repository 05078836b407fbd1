"""Numerical stability at the extremes, measured (docs/stability.md).

Each case renders a scene changed in a way that should not change its image
(moved, scaled) or that isolates one degenerate detail (a tangent ray, a light
in a surface, ior 1, nested glass), and compares it with its reference: the
same scene unmoved, or without the degenerate detail. A case *fails* when
more than 0.1 % of the pixels differ by more than 1/255 in any channel after
sRGB encoding (8 bits). Renders are 160x120 unless a case says otherwise.

    python benchmarks/stability_sweep.py --output docs/stability.md

The transforms of a scene (:func:`translated`, :func:`scaled`) act on the IR,
in float64, so the moved scene is the reference's exact image under the move
up to the rounding of its float64 coordinates.
"""

from __future__ import annotations

import argparse
import dataclasses
import datetime
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from whitted.core.colours import srgb_encode  # noqa: E402
from whitted.core.ir import SceneIR  # noqa: E402

FAIL_FRACTION = 0.001
"""A case fails when more than this fraction of the pixels differ by more than one 8-bit level."""


def _affine(matrix: np.ndarray, scale: float, offset: np.ndarray) -> np.ndarray:
    """``(P, 4, 4)`` object-to-world maps composed with ``p -> scale p + offset``."""
    out = np.array(matrix, dtype=np.float64)
    out[:, :3, :] *= scale
    out[:, :3, 3] += offset
    return out


def _inverse_affine(matrix: np.ndarray, scale: float, offset: np.ndarray) -> np.ndarray:
    """World-to-object maps ``W`` after the world moved by ``p -> scale p + offset``: ``W (p - offset) / scale``."""
    out = np.array(matrix, dtype=np.float64)
    linear = out[:, :3, :3] / scale
    out[:, :3, 3] = out[:, :3, 3] - np.einsum("pij,j->pi", linear, offset)
    out[:, :3, :3] = linear
    return out


def transformed(ir: SceneIR, scale: float = 1.0, offset=(0.0, 0.0, 0.0)) -> SceneIR:
    """``ir`` with its whole world (geometry, lights, camera) mapped by ``p -> scale p + offset``, in float64."""
    offset = np.asarray(offset, dtype=np.float64)
    changes = {}
    if ir.spheres is not None:
        changes["spheres"] = dataclasses.replace(ir.spheres, center=ir.spheres.center * scale + offset, radius=ir.spheres.radius * scale)
    if ir.planes is not None:
        p = ir.planes
        changes["planes"] = dataclasses.replace(p, center=p.center * scale + offset, half_u=p.half_u * scale, half_v=p.half_v * scale)
    if ir.ellipsoids is not None:
        e = ir.ellipsoids
        changes["ellipsoids"] = dataclasses.replace(
            e, object_to_world=_affine(e.object_to_world, scale, offset), world_to_object=_inverse_affine(e.world_to_object, scale, offset)
        )
    if ir.csg is not None:
        c = ir.csg
        changes["csg"] = dataclasses.replace(
            c,
            leaf_object_to_world=_affine(c.leaf_object_to_world, scale, offset),
            leaf_world_to_object=_inverse_affine(c.leaf_world_to_object, scale, offset),
        )
    if ir.lights is not None:
        point = np.any(ir.lights.position != 0, axis=1) | (np.linalg.norm(ir.lights.direction, axis=1) == 0)
        position = np.where(point[:, None], ir.lights.position * scale + offset, ir.lights.position)
        changes["lights"] = dataclasses.replace(ir.lights, position=position, radius=ir.lights.radius * scale)
    cam = ir.camera
    changes["camera"] = dataclasses.replace(
        cam, eye=cam.eye * scale + offset, window_origin=cam.window_origin * scale + offset,
        window_u=cam.window_u * scale, window_v=cam.window_v * scale,
    )
    return dataclasses.replace(ir, **changes)


def encoded(image: np.ndarray) -> np.ndarray:
    """8-bit sRGB levels of a linear image, as integers."""
    return np.round(np.clip(srgb_encode(np.clip(np.asarray(image, np.float64), 0, 1)), 0, 1) * 255).astype(np.int16)


def differing_fraction(image: np.ndarray, reference: np.ndarray) -> float:
    """Fraction of pixels whose 8-bit sRGB value differs from the reference's by more than one level in a channel."""
    difference = np.abs(encoded(image) - encoded(reference)).max(axis=-1)
    return float(np.mean(difference > 1))


def render_image(ir: SceneIR, precision: str = "float64") -> np.ndarray:
    """The linear image of ``ir`` (its own settings) in ``precision``; non-finite pixels as NaN."""
    import warnings

    from whitted.tracer import render

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return render(ir, precision=precision, progress=False).image


def load(name: str, width: int = 160, height: int = 120) -> SceneIR:
    from whitted.scene_files import load_scene

    return load_scene(str(ROOT / "scenes" / f"{name}.usda")).with_settings(width=width, height=height)


# --------------------------------------------------------------------------- scenes that isolate one detail


def _builder(width: int = 160, height: int = 120):
    from whitted import SceneBuilder

    return SceneBuilder().settings(width=width, height=height)


GLASS = dict(diffuse_color=(1, 1, 1), ka=0.0, kd=0.0, ks=0.0, kr=0.0, kt=1.0, ior=1.5, fresnel="schlick")


def tiny_on_huge(width: int = 160, height: int = 120, huge: bool = True) -> SceneIR:
    """A matte sphere of radius 1e-4 resting on one of radius 1e4 (or, ``huge=False``, on the plane tangent there)."""
    b = _builder(width, height)
    b.material("matte", diffuse_color=(0.8, 0.3, 0.2), ka=0.1, kd=0.9)
    b.material("ground", diffuse_color=(0.3, 0.6, 0.3), ka=0.1, kd=0.9)
    if huge:
        b.sphere((0, -1e4, 0), 1e4, material="ground", name="/Huge")
    else:
        b.plane((0, 0, 0), width=4e4, length=4e4, normal=(0, 1, 0), material="ground", name="/Huge")
    b.sphere((0, 1e-4, 0), 1e-4, material="matte", name="/Tiny")
    b.point_light((3e-4, 8e-4, 4e-4), name="/Light")
    b.camera((0, 3e-4, 8e-4), (0, 1e-4, 0), vertical_fov=40)
    return b.build()


def light_in_floor(width: int = 160, height: int = 120, lift: float = 0.0) -> SceneIR:
    """A point light lying in the floor (``lift`` 0) under a sphere; the reference lifts it by 1e-9."""
    b = _builder(width, height)
    b.material("matte", diffuse_color=(0.9, 0.9, 0.9), ka=0.05, kd=0.95)
    b.plane((0, 0, 0), width=8, length=8, normal=(0, 1, 0), material="matte", name="/Floor")
    b.sphere((0, 1.2, 0), 1.0, material="matte", name="/Ball")
    b.point_light((0.3, lift, 0.2), name="/Lamp")
    b.camera((0, 0.6, 4), (0, 0.9, 0), vertical_fov=50)
    return b.build()


def glass_over_checker(width: int = 160, height: int = 120, ior: float = 1.5, fresnel: str = "schlick",
                       glass: bool = True, inner: float | None = None) -> SceneIR:
    """A glass ball (kt 1, no local light) before a lit checker wall; ``inner``: a second ball of the same glass inside.

    Shadows follow the transmissive rule, so glass of kt 1 casts none: at ior 1 the ball should vanish.
    """
    b = _builder(width, height).settings(shadow_rule="transmissive")
    b.material("red", diffuse_color=(0.9, 0.1, 0.1), ka=0.2, kd=0.8)
    b.material("white", diffuse_color=(0.9, 0.9, 0.9), ka=0.2, kd=0.8)
    b.material("glass", **dict(GLASS, ior=ior, fresnel=fresnel))
    for i in range(8):
        for j in range(6):
            b.plane((-3.5 + i, -2.5 + j, -3), width=1, length=1, normal=(0, 0, 1),
                    material="red" if (i + j) % 2 else "white", name=f"/Wall/tile_{i}_{j}")
    if glass:
        b.sphere((0, 0, 0), 1.0, material="glass", name="/Ball")
        if inner is not None:
            b.sphere((0.1, 0.1, 0), inner, material="glass", name="/Ball2")
    b.point_light((2, 3, 5), name="/Light")
    b.camera((0, 0, 5), (0, 0, 0), vertical_fov=40)
    return b.build()


def glass_spheres(width: int = 40, height: int = 30, depth: int = 12, min_weight: float = 0.0, count: int = 75) -> SceneIR:
    """``count`` glass spheres (kr 0.1, kt 0.85, Schlick) in a block over a floor: exponential ray trees."""
    b = _builder(width, height).settings(depth=depth, min_weight=min_weight, ray_budget=0)
    b.material("glass", diffuse_color=(1, 1, 1), ka=0.0, kd=0.05, ks=0.3, kr=0.1, kt=0.85, ior=1.5, fresnel="schlick")
    b.material("floor", diffuse_color=(0.5, 0.5, 0.8), ka=0.1, kd=0.9)
    b.plane((0, -1, 0), width=40, length=40, normal=(0, 1, 0), material="floor", name="/Floor")
    for k in range(count):
        x, y, z = k % 5, (k // 5) % 5, k // 25
        b.sphere((x - 2.0, y * 0.9 - 0.5, -z * 1.0), 0.45, material="glass", name=f"/Ball_{k}")
    b.point_light((4, 8, 6), name="/Light")
    b.camera((0, 1.5, 7), (0, 1.0, -1), vertical_fov=45)
    return b.build()


def tangent_probe_colour(offset: float = 0.0) -> np.ndarray:
    """Linear colour of the ray ``(1 + offset, 0, 5) -> (0, 0, -1)`` past a unit glass sphere: tangent when ``offset`` is 0."""
    from whitted.tracer.probe import probe_ray

    b = _builder(8, 6).settings(background=(0.2, 0.3, 0.8))
    b.material("glass", **GLASS)
    b.sphere((0, 0, 0), 1.0, material="glass", name="/Ball")
    b.camera((0, 0, 5), (0, 0, 0))
    return probe_ray(b.build(), (1.0 + offset, 0.0, 5.0), (0.0, 0.0, -1.0)).color


def fresnel_error(ior: float = 1.5, samples: int = 2001) -> dict:
    """Largest and mean ``|F_schlick - F_exact|`` over incidence angles, entering and leaving a medium of ``ior``."""
    from whitted.tracer.optics import dielectric, schlick

    cos_i = np.linspace(0, 1, samples)
    out = {}
    for side, (n1, n2) in (("entering", (1.0, ior)), ("leaving", (ior, 1.0))):
        k = 1 - (n1 / n2) ** 2 * (1 - cos_i**2)
        ok = k >= 0
        cos_t = np.sqrt(np.where(ok, k, 0))
        a, b = np.full(samples, n1), np.full(samples, n2)
        gap = np.abs(schlick(cos_i, cos_t, a, b) - dielectric(cos_i, cos_t, a, b))[ok]
        out[side] = (float(gap.max()), float(gap.mean()))
    return out


# --------------------------------------------------------------------------- the sweep


def cases():
    """``(section, case, precision, test scene builder, reference builder)`` for every image comparison."""
    whitted, refraction = (lambda: load("whitted_1980")), (lambda: load("refraction"))
    out = []
    for scale in (1e-150, 1e-15, 1e-6, 1e-3, 1e3, 1e6, 1e9, 1e15, 1e150):
        for precision in ("float64", "float32") if 1e-15 <= scale <= 1e15 else ("float64",):
            out.append(("uniform scale", f"whitted_1980 scaled by {scale:g}", precision,
                        lambda s=scale: transformed(whitted(), s), whitted))
    for name, scene in (("whitted_1980", whitted), ("refraction", refraction)):
        for offset in (10, 1e4, 1e6, 1e8):
            for precision in ("float64", "float32"):
                out.append(("translation", f"{name} moved by ({offset:g}, {offset:g}, {offset:g})", precision,
                            lambda o=offset, f=scene: transformed(f(), 1.0, (o, o, o)), scene))
    for precision in ("float64", "float32"):
        out.append(("acne", "radius-1e-4 sphere on a radius-1e4 sphere (reference: on its tangent plane)", precision,
                    tiny_on_huge, lambda: tiny_on_huge(huge=False)))
        out.append(("light in a surface", "point light lying in the floor (reference: lifted by 1e-9)", precision,
                    light_in_floor, lambda: light_in_floor(lift=1e-9)))
    for fresnel in ("schlick", "dielectric"):
        for ior in (1.0, 1.0001, 0.9999):
            out.append(("ior", f"kt-1 glass ball of ior {ior:g}, fresnel {fresnel} (reference: no ball)", "float64",
                        lambda i=ior, f=fresnel: glass_over_checker(ior=i, fresnel=f), lambda: glass_over_checker(glass=False)))
    out.append(("nested media", "glass ball inside a ball of the same glass (reference: the outer ball alone)", "float64",
                lambda: glass_over_checker(inner=0.5), glass_over_checker))
    return out


def run_cases(selected=None) -> list[dict]:
    """Render every case (or those whose section is in ``selected``): a row per case with the differing fraction."""
    rows = []
    references: dict = {}
    for section, case, precision, build, reference in cases():
        if selected and section not in selected:
            continue
        key = id(reference)
        if key not in references:
            references[key] = render_image(reference())
        started = time.perf_counter()
        fraction = differing_fraction(render_image(build(), precision), references[key])
        rows.append(dict(section=section, case=case, precision=precision, fraction=fraction,
                         passed=fraction <= FAIL_FRACTION, seconds=time.perf_counter() - started))
    return rows


def ray_tree_rows(depths=(12, 16), weights=(0.0, 1e-5, 1e-3)) -> list[dict]:
    """The 75 glass spheres at 80x60: rays, seconds and peak memory per depth and weight cut-off, each in a fresh process."""
    import json
    import subprocess

    rows = []
    for depth in depths:
        for weight in weights:
            if depth > 12 and weight == 0:
                continue  # 4 GB and more: the case the ray budget refuses (see the text)
            code = (
                "import json, resource, sys, time; sys.path.insert(0, 'benchmarks'); import stability_sweep as s; "
                "from whitted.tracer import render; "
                f"ir = s.glass_spheres(depth={depth}, min_weight={weight}); t = time.perf_counter(); "
                "r = render(ir, progress=False); dt = time.perf_counter() - t; "
                "print(json.dumps(dict(seconds=dt, rays=sum(r.stats.get(k, 0) for k in ('primary', 'reflected', 'refracted')), "
                "peak_mb=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024)))"
            )
            done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, check=True)
            rows.append(dict(depth=depth, min_weight=weight, **json.loads(done.stdout.strip().splitlines()[-1])))
    return rows


def float32_rows() -> list[dict]:
    """Per shipped scene: the float32 risk estimate and how float32 compares with float64."""
    from whitted.tracer.precision import float32_risk

    rows = []
    for path in sorted((ROOT / "scenes").glob("*.usda")):
        ir = load(path.stem)
        ratio, _ = float32_risk(ir)
        fraction = differing_fraction(render_image(ir, "float32"), render_image(ir))
        rows.append(dict(scene=path.stem, log2_ratio=float(np.log2(ratio)), fraction=fraction))
    ratio, _ = float32_risk(tiny_on_huge())
    rows.append(dict(scene="tiny sphere on a huge sphere", log2_ratio=float(np.log2(ratio)),
                     fraction=differing_fraction(render_image(tiny_on_huge(), "float32"), render_image(tiny_on_huge(huge=False)))))
    return rows


def _percent(fraction: float) -> str:
    return f"{100 * fraction:.2f} %"


def report(rows: list[dict], trees: list[dict], float32: list[dict], tangent: dict, fresnel: dict, seconds: float) -> str:
    """docs/stability.md's measured part, as Markdown."""
    lines = [
        "<!-- Generated by `python benchmarks/stability_sweep.py --output docs/stability.md`; do not edit this part. -->",
        "",
        "## Measurements",
        "",
        f"Measured on {datetime.date.today().isoformat()}, Python {platform.python_version()}, NumPy {np.__version__}, "
        f"{platform.machine()}; {seconds:.0f} s in all. A case **fails** when more than {100 * FAIL_FRACTION:g} % of "
        "its pixels differ from the reference by more than one 8-bit sRGB level. 160x120 renders. "
        "What each case guarantees is stated above.",
        "",
        "| section | case | precision | pixels differing | verdict |",
        "|---|---|---|---:|---|",
    ]
    for row in rows:
        lines.append(f"| {row['section']} | {row['case']} | {row['precision']} | {_percent(row['fraction'])} | "
                     f"{'passes' if row['passed'] else '**fails**'} |")
    lines += [
        "",
        "### A ray exactly tangent to a glass sphere",
        "",
        "The ray `(1, 0, 5) -> (0, 0, -1)` grazes a unit glass sphere (kt 1, no local light) before a background of "
        "(0.2, 0.3, 0.8): linear colour returned "
        + ", ".join(f"{label} `{np.round(colour, 6).tolist()}`" for label, colour in tangent.items()) + ".",
        "",
        "### Schlick's approximation against the exact Fresnel equations (ior 1.5)",
        "",
        "| side | largest abs(F_schlick - F_exact) | mean |",
        "|---|---:|---:|",
    ]
    for side, (largest, mean) in fresnel.items():
        lines.append(f"| {side} | {largest:.4f} | {mean:.4f} |")
    lines += [
        "",
        "### Exponential ray trees: 75 glass spheres at 40x30",
        "",
        "Each render in a fresh process; peak memory is the process's maximum resident set.",
        "",
        "| depth | min weight | rays (primary + secondary) | seconds | peak MB |",
        "|---:|---:|---:|---:|---:|",
    ]
    for row in trees:
        lines.append(f"| {row['depth']} | {row['min_weight']:g} | {row['rays']:,} | {row['seconds']:.2f} | {row['peak_mb']:.0f} |")
    lines += [
        "",
        "### float32: the estimate and the images",
        "",
        "log2 of the estimated rounding error over the smallest feature "
        "(`whitted.tracer.precision.float32_risk`; float32 renders warn above 2^-12), and the pixels of the float32 "
        "render that differ from the float64 render (for the last row: from its float64 reference).",
        "",
        "| scene | log2 estimate | pixels differing |",
        "|---|---:|---:|",
    ]
    for row in float32:
        lines.append(f"| {row['scene']} | {row['log2_ratio']:.1f} | {_percent(row['fraction'])} |")
    return "\n".join(lines) + "\n"


BEGIN, END = "<!-- stability-sweep: begin -->", "<!-- stability-sweep: end -->"


def write_report(path: Path, text: str) -> None:
    """Write ``text`` into ``path`` between the BEGIN and END markers (the rest of the file is prose), or as the file."""
    body = f"{BEGIN}\n{text}{END}\n"
    old = path.read_text(encoding="utf-8") if path.exists() else ""
    if BEGIN in old and END in old:
        body = old[: old.index(BEGIN)] + body + old[old.index(END) + len(END) + 1 :]
    path.write_text(body, encoding="utf-8")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--output", type=Path, help="write the Markdown report here (default: print it)")
    parser.add_argument("--section", action="append", help="only the image cases of this section (repeatable)")
    parser.add_argument("--no-trees", action="store_true", help="skip the exponential ray-tree measurements")
    args = parser.parse_args()
    started = time.perf_counter()
    rows = run_cases(args.section)
    for row in rows:
        print(f"{row['section']:20s} {row['precision']:8s} {_percent(row['fraction']):>9s}  {row['case']}", file=sys.stderr)
    trees = [] if args.no_trees else ray_tree_rows()
    float32 = float32_rows()
    tangent = {"tangent": tangent_probe_colour(0.0), "just outside (x = 1 + 1e-9)": tangent_probe_colour(1e-9),
               "just inside (x = 1 - 1e-9)": tangent_probe_colour(-1e-9)}
    text = report(rows, trees, float32, tangent, fresnel_error(), time.perf_counter() - started)
    if args.output:
        write_report(args.output, text)
    else:
        print(text)
    return 0

if __name__ == "__main__":
    sys.exit(main())
