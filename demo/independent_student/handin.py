"""Hand in an assignment: every case's image and the ray tree of every probe pixel.

    python demo/independent_student/handin.py ASSIGNMENT_DIR -o OUT_DIR [--variant NAME] [--cases NAME ...]

or, from Python (with demo/ on sys.path):

    from independent_student.handin import hand_in
    hand_in("scenes/assignments/a3", "out/student", variant="correct")
"""
from __future__ import annotations

import argparse
import sys
import time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path

if __package__ in (None, ""):          # run as a script: make the package importable
    sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
    __package__ = "independent_student"

from independent_student.files import Recorder, scene_header, snapshot, write_json, write_png  # noqa: E402
from independent_student.scene import load_scene, variant_names  # noqa: E402
from independent_student.tracer import Options, Tracer  # noqa: E402

SETTING_KEYS = ("width", "height", "spp", "depth", "seed", "precision", "shadow_rule", "texture_filter")

# Each variant is one student.  The first eight are correct tracers with
# conventions of their own (offset-1e-4: a normal offset of 1e-4 of the scene's
# size, a common choice); the others each make the one mistake named.
VARIANTS = {
    "correct": Options(),
    "tmin": Options(offset="tmin"),
    "offset-along-ray": Options(offset="ray", textbook_quadratic=True),
    "minimal": Options(minimal=True),
    "rounded": Options(rounded=True),
    "float32": Options(precision="float32"),
    "spp4": Options(spp=4),
    "offset-1e-4": Options(epsilon=1e-4),
    "inverted-ratio": Options(inverted_ratio=True),
    "acne": Options(offset="none"),
    "depth-short": Options(depth_delta=-1),
    "depth-deep": Options(depth_delta=1),
    "csg-operand-prim": Options(csg_operand_prim=True),
    "no-texture": Options(no_texture=True),
    "no-area-filter": Options(no_area_filter=True),
    "unweighted-reflection": Options(unweighted_reflection=True),
    "no-shadows": Options(no_shadows=True),
    "light-reversed": Options(light_reversed=True),
    "srgb-twice": Options(srgb_twice=True),
    "no-tir": Options(no_tir=True),
    "first-light-only": Options(first_light_only=True),
}
CORRECT_VARIANTS = ("correct", "tmin", "offset-along-ray", "minimal", "rounded", "float32", "spp4", "offset-1e-4")


@dataclass
class Case:
    name: str
    scene: Path
    settings: dict
    variants: dict = field(default_factory=dict)
    probes: list = field(default_factory=list)


def read_assignment(assignment_dir) -> list[Case]:
    """The cases of assignment.toml, with `expand` turned into one case per variant."""
    folder = Path(assignment_dir)
    spec = tomllib.loads((folder / "assignment.toml").read_text())
    defaults = {k: v for k, v in spec.get("defaults", {}).items() if k in SETTING_KEYS}
    cases = []
    for entry in spec["cases"]:
        settings = dict(defaults)
        settings.update({k: v for k, v in entry.items() if k in SETTING_KEYS})
        scene = folder / entry["scene"]
        variants = dict(entry.get("variants", {}))
        probes = [tuple(p) for p in entry.get("probes", [])]
        if "expand" in entry:
            for v in variant_names(scene, entry["expand"]):
                cases.append(Case(f"{entry['name']}-{v}", scene, settings,
                                  {**variants, entry["expand"]: v}, probes))
        else:
            cases.append(Case(entry["name"], scene, settings, variants, probes))
    return cases


def hand_in(assignment_dir, out_dir, variant: str = "correct", cases=None, log=None,
            options: Options | None = None) -> list[Path]:
    """Write one student's submission folder; returns the files written.

    `options` replaces the variant's switches (for experiments)."""
    opts = options or VARIANTS[variant]
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    written = []
    for case in read_assignment(assignment_dir):
        if cases and case.name not in cases:
            continue
        start = time.perf_counter()
        scene = load_scene(case.scene, case.variants, case.settings)
        tracer = Tracer(scene, opts)
        image = tracer.render()
        png = out / f"{case.name}.png"
        write_png(png, image, srgb_twice=opts.srgb_twice)
        written.append(png)
        header = scene_header(scene, case.scene.relative_to(Path(assignment_dir)).as_posix(),
                              tracer.spp(), scene.settings.max_depth)
        for x, y in case.probes:
            rec = Recorder()
            color, samples = tracer.probe(x, y, rec)
            doc = snapshot([((x, y), color, samples)], header, opts.minimal, opts.rounded)
            path = out / f"{case.name}.px{x}_{y}.tree.json"
            write_json(path, doc)
            written.append(path)
        if log:
            log(f"{variant}: {case.name} in {time.perf_counter() - start:.2f} s")
    return written


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("assignment", help="the assignment folder (with assignment.toml)")
    parser.add_argument("-o", "--output", required=True, help="the submission folder to write")
    parser.add_argument("--variant", default="correct", choices=sorted(VARIANTS))
    parser.add_argument("--cases", nargs="*", help="only these cases")
    args = parser.parse_args(argv)
    start = time.perf_counter()
    files = hand_in(args.assignment, args.output, args.variant, args.cases, log=print)
    print(f"{len(files)} files in {args.output} ({time.perf_counter() - start:.1f} s)")


if __name__ == "__main__":
    main()
