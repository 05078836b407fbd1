"""Render benchmark on the showcase scene (scenes/whitted_1980.usda, depth 5).

Run from the repository root with ``make bench``, or::

    python benchmarks/bench_render.py --output benchmarks/results.md [--repeats N]

The parent process compiles the scene once (the only place USD is needed),
saves the IR to a temporary ``.npz`` and runs every configuration in a fresh
subprocess (``bench_render.py --run-one CONFIG_JSON``) that loads the IR,
renders once untimed at a tiny size (warm-up), then renders the measured
configuration and prints one JSON object on stdout. Peak memory is therefore
that of the render alone, not of the compiler or of earlier renders. (The
render processes are started by a small launcher process, itself started
before anything heavy is imported, because Linux carries ``ru_maxrss`` over
fork and exec.)

Timed configurations are run in rounds: every round runs each configuration
once, so two configurations that are compared were measured minutes apart at
most, under the same load. The table values are the best (lowest) time over
the rounds; ratios are best over best, with the range of the per-round ratios
next to them. Nothing here asserts anything about time.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import hashlib
import json
import os
import platform
import resource
import subprocess
import sys
import tempfile
import time

SCENE = "scenes/whitted_1980.usda"
MEMORY_SCENES = {"showcase": SCENE, "refraction": "scenes/refraction.usda"}  # the 4K memory rows render both
DEPTH = 5
TILE_SIZES = (2048, 4096, 8192, 16384, 32768, 65536)  # samples per tile, measured against each other at 640x480
KINDS = ("primary", "reflected", "refracted", "shadow")
BLAS_THREAD_VARS = ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS")
ONE_BLAS_THREAD = {name: "1" for name in BLAS_THREAD_VARS}
# glibc malloc: keep freed blocks of up to 32 MiB in the heap instead of
# returning them to the kernel, so they are not page-faulted in again.
MALLOC_KEEP = {"GLIBC_TUNABLES": "glibc.malloc.mmap_threshold=33554432:glibc.malloc.trim_threshold=268435456"}

# ---------------------------------------------------------------------------
# Child: one render, JSON on stdout.
# ---------------------------------------------------------------------------


def _usage() -> dict:
    """CPU seconds, page faults and context switches of this process and of its waited-for children."""
    out = {}
    for who, key in ((resource.RUSAGE_SELF, "self"), (resource.RUSAGE_CHILDREN, "children")):
        u = resource.getrusage(who)
        out[key] = {
            "user": u.ru_utime,
            "sys": u.ru_stime,
            "minflt": u.ru_minflt,
            "majflt": u.ru_majflt,
            "nivcsw": u.ru_nivcsw,
        }
    return out


def machine_busy_seconds() -> float | None:
    """CPU seconds all processes of the machine have been busy (Linux ``/proc/stat``), or None."""
    try:
        with open("/proc/stat", encoding="ascii") as handle:
            fields = [int(x) for x in handle.readline().split()[1:]]
    except (OSError, ValueError):
        return None
    idle = fields[3] + (fields[4] if len(fields) > 4 else 0)  # idle + iowait
    guest = sum(fields[8:10]) if len(fields) > 9 else 0  # already counted in user and nice
    return (sum(fields) - idle - guest) / os.sysconf("SC_CLK_TCK")


def source_fingerprint() -> str:
    """Hash of the source of the project modules this process has loaded (to notice code changing)."""
    digest = hashlib.sha256()
    for name in sorted(sys.modules):
        if name.split(".")[0] != "whitted":
            continue
        path = getattr(sys.modules[name], "__file__", None)
        if not path or not os.path.isfile(path):
            continue
        digest.update(name.encode())
        with open(path, "rb") as handle:
            digest.update(handle.read())
    return digest.hexdigest()[:12]


def run_one(config: dict) -> dict:
    """Render one configuration in this (fresh) process and describe it."""
    import tracemalloc

    import numpy as np

    from whitted.tracer import render, renderer
    from whitted.core import ir as irmod

    source = source_fingerprint()
    if config.get("tile_samples"):
        renderer.TILE_SAMPLES = config["tile_samples"]  # the one tunable this benchmark sweeps
    ir = irmod.load(config["irs"][config.get("scene", "showcase")]).with_settings(
        width=config["width"],
        height=config["height"],
        max_depth=config["depth"],
        samples_per_pixel=config["spp"],
    )
    # Warm-up: first calls into NumPy and the tracer pay one-off costs
    # (lazy imports, caches) that are not part of rendering an image.
    warm = ir.with_settings(width=32, height=24, samples_per_pixel=1)
    render(warm, precision=config["precision"], workers=1, progress=False, tune_process=True)

    rss_before = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    before = _usage()
    busy_before = machine_busy_seconds()
    if config.get("tracemalloc"):
        tracemalloc.start()
    wall = time.perf_counter()
    # Tuned as the whitted command renders (whitted.tracer.tuning); the library's default leaves the process alone.
    result = render(ir, precision=config["precision"], workers=config["workers"], progress=False, tune_process=True)
    wall = time.perf_counter() - wall
    traced_peak = None
    if config.get("tracemalloc"):
        traced_peak = tracemalloc.get_traced_memory()[1]
        tracemalloc.stop()
    after = _usage()
    busy_after = machine_busy_seconds()
    usage = {who: {k: after[who][k] - before[who][k] for k in after[who]} for who in after}
    rss_peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss
    rss_children = resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss

    image = np.ascontiguousarray(result.image)
    if config.get("image_out") and not config.get("memory"):
        np.save(config["image_out"], image)
    stats = dict(result.stats)
    stats["seconds_per_generation"] = {str(k): v for k, v in stats.get("seconds_per_generation", {}).items()}
    return {
        "seconds": result.seconds,
        "wall_seconds": wall,
        "cpu_seconds_self": usage["self"]["user"] + usage["self"]["sys"],
        "cpu_seconds_children": usage["children"]["user"] + usage["children"]["sys"],
        "usage": usage,
        # CPU seconds the rest of the machine used while this render ran (other load).
        "other_cpu_seconds": None
        if busy_before is None or busy_after is None
        else max(0.0, busy_after - busy_before - sum(usage[w]["user"] + usage[w]["sys"] for w in usage)),
        "source": source,
        "maxrss_kib_before": rss_before,  # Linux: ru_maxrss is in KiB
        "maxrss_kib": rss_peak,
        "maxrss_kib_children": rss_children,
        "tracemalloc_peak_bytes": traced_peak,
        "tile_samples": renderer.TILE_SAMPLES,
        "image_sha256": hashlib.sha256(image.tobytes()).hexdigest(),
        "image_dtype": str(image.dtype),
        "image_nbytes": int(image.nbytes),
        "warnings": list(result.warnings),
        "stats": stats,
    }


# ---------------------------------------------------------------------------
# Parent: plan, run, compare, write markdown.
# ---------------------------------------------------------------------------


def _config(name, label, width, height, precision="float64", spp=1, workers=1, env=None, **extra):
    return dict(
        name=name,
        label=label,
        width=width,
        height=height,
        depth=DEPTH,
        spp=spp,
        precision=precision,
        workers=workers,
        env=env or {},
        **extra,
    )


def plan() -> tuple[list[dict], list[dict]]:
    """``(timed, once)``: configurations repeated in rounds, and those run once."""
    timed = [
        _config("f64_640", "640x480 float64", 640, 480),
        _config("f32_640", "640x480 float32", 640, 480, precision="float32"),
        _config("w2_640", "640x480 float64, workers=2", 640, 480, workers=2),
        _config("f64_1280", "1280x960 float64", 1280, 960),
        _config("w2_1280", "1280x960 float64, workers=2", 1280, 960, workers=2),
        _config("spp1_160", "160x120, 1 spp", 160, 120, spp=1),
        _config("spp4_160", "160x120, 4 spp", 160, 120, spp=4),
        _config("spp16_160", "160x120, 16 spp", 160, 120, spp=16),
        _config("b1w1_640", "640x480 float64, workers=1, 1 BLAS thread", 640, 480, env=ONE_BLAS_THREAD),
        _config("b1w2_640", "640x480 float64, workers=2, 1 BLAS thread", 640, 480, workers=2, env=ONE_BLAS_THREAD),
        _config(
            "b1m_640",
            "640x480 float64, 1 BLAS thread, malloc keeps memory",
            640,
            480,
            env={**ONE_BLAS_THREAD, **MALLOC_KEEP},
        ),
        *(_config(f"tile{size}_640", f"640x480 float64, tiles of {size:,} samples", 640, 480, tile_samples=size) for size in TILE_SIZES),
    ]
    once = [
        _config("spp64_160", "160x120, 64 spp (reference)", 160, 120, spp=64),
        _config("mem_640", "640x480 float64 (tracemalloc on)", 640, 480, tracemalloc=True),
        _config("mem_1280", "1280x960 float64 (tracemalloc on)", 1280, 960, tracemalloc=True),
        *(
            _config(f"mem4k_{scene}_w{workers}", f"3840x2160 {scene}, workers={workers}", 3840, 2160, workers=workers, scene=scene, memory=True)
            for scene in MEMORY_SCENES
            for workers in (1, 2)
        ),
    ]
    return timed, once


def _log(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


class Launcher:
    """A small process, started before anything heavy is imported, that starts the render processes.

    Linux carries ``ru_maxrss`` over fork and exec: a process started by the
    parent (which has loaded USD) would report at least the parent's peak.
    Started from this launcher, which imports only the standard library, a
    render process's ``ru_maxrss`` is its own.
    """

    def __init__(self):
        self.process = subprocess.Popen(
            [sys.executable, os.path.abspath(__file__), "--launcher"],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
        )

    def run(self, argv: list[str], env: dict) -> tuple[int, str]:
        self.process.stdin.write(json.dumps({"argv": argv, "env": env}) + "\n")
        self.process.stdin.flush()
        line = self.process.stdout.readline()
        if not line:
            raise SystemExit("the benchmark's launcher process died")
        answer = json.loads(line)
        return answer["returncode"], answer["stdout"]

    def close(self) -> None:
        self.process.stdin.close()
        self.process.wait()


def launcher_loop() -> int:
    """``--launcher``: run each requested command, answer with its exit code and stdout."""
    for line in sys.stdin:
        request = json.loads(line)
        done = subprocess.run(request["argv"], stdout=subprocess.PIPE, text=True, env=request["env"], check=False)
        sys.stdout.write(json.dumps({"returncode": done.returncode, "stdout": done.stdout}) + "\n")
        sys.stdout.flush()
    return 0


def spawn(launcher: Launcher, config: dict, ir_paths: dict, image_out: str | None) -> dict:
    """Run ``config`` in a fresh interpreter; return its JSON answer."""
    child = {k: v for k, v in config.items() if k not in ("label", "env")}
    child.update(irs=ir_paths, image_out=image_out)
    env = {**os.environ, **config["env"]}
    command = [sys.executable, os.path.abspath(__file__), "--run-one", json.dumps(child)]
    returncode, stdout = launcher.run(command, env)
    if returncode != 0:
        raise SystemExit(f"benchmark run {config['name']} failed with exit code {returncode}")
    lines = [line for line in stdout.splitlines() if line.strip()]
    return json.loads(lines[-1])


def execute(repeats: int, workdir: str, launcher: Launcher) -> dict:
    """Compile once, run every configuration, return everything measured."""
    from whitted.compiler import compile_file
    from whitted.core import ir as irmod

    ir_paths = {}
    for name, path in MEMORY_SCENES.items():
        _log(f"compiling {path}")
        ir_paths[name] = os.path.join(workdir, f"{name}.npz")
        irmod.save(compile_file(path), ir_paths[name])
    ir = irmod.load(ir_paths["showcase"])
    scene_info = {
        "spheres": 0 if ir.spheres is None else len(ir.spheres.radius),
        "ellipsoids": 0 if ir.ellipsoids is None else len(ir.ellipsoids.material),
        "planes": 0 if ir.planes is None else len(ir.planes.material),
        "lights": 0 if ir.lights is None else len(ir.lights.kind),
        "shadow_rule": ir.settings.shadow_rule,
    }

    timed, once = plan()
    total = len(timed) * repeats + len(once)
    runs: dict[str, list[dict]] = {c["name"]: [] for c in timed + once}
    step = 0
    started = time.perf_counter()

    def go(config, round_index, rounds):
        nonlocal step
        step += 1
        image_out = os.path.join(workdir, f"{config['name']}_{round_index}.npy")
        answer = spawn(launcher, config, ir_paths, image_out)
        answer["image_path"] = image_out
        answer["step"] = step
        runs[config["name"]].append(answer)
        _log(
            f"[{step:2d}/{total}] {config['label']:<52s} round {round_index + 1}/{rounds}: "
            f"{answer['seconds']:7.2f} s"
            + ("" if answer["other_cpu_seconds"] is None else f", other load {answer['other_cpu_seconds']:5.2f} CPU s")
            + f"  (elapsed {time.perf_counter() - started:6.1f} s)"
        )

    for round_index in range(repeats):
        for config in timed:
            go(config, round_index, repeats)
    for config in once:
        go(config, 0, 1)
    return {
        "configs": {c["name"]: c for c in timed + once},
        "runs": runs,
        "repeats": repeats,
        "scene": scene_info,
        "elapsed": time.perf_counter() - started,
        "sources": sorted({r["source"] for rs in runs.values() for r in rs}),
    }


# -- analysis ----------------------------------------------------------------


def best(runs: list[dict]) -> dict:
    return min(runs, key=lambda r: r["seconds"])


def ratio_cell(data: dict, numerator: str, denominator: str) -> str:
    """``best/best (per-round min-max)``."""
    a, b = data["runs"][numerator], data["runs"][denominator]
    value = best(a)["seconds"] / best(b)["seconds"]
    per_round = [x["seconds"] / y["seconds"] for x, y in zip(a, b)]
    if len(per_round) > 1:
        return f"**{value:.2f}** ({min(per_round):.2f}-{max(per_round):.2f})"
    return f"**{value:.2f}**"


def load_image(run: dict):
    import numpy as np

    return np.load(run["image_path"])


def deterministic(runs: list[dict]) -> bool:
    return len({r["image_sha256"] for r in runs}) == 1


def mib(n_bytes: float) -> str:
    return f"{n_bytes / 2**20:,.0f}"


def rays_per_second(run: dict) -> dict:
    stats = run["stats"]
    by_kind = stats.get("seconds_by_kind", {})
    out = {}
    for kind in KINDS:
        count = stats.get(kind, 0)
        seconds = by_kind.get(kind, 0.0)
        out[kind] = count / seconds if seconds > 0 else float("nan")
    return out


def environment() -> dict:
    import numpy as np

    cpu_model = ""
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as handle:
            for line in handle:
                if line.startswith("model name"):
                    cpu_model = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    try:
        usable = len(os.sched_getaffinity(0))
    except AttributeError:
        usable = os.cpu_count()
    blas = ""
    try:
        config = np.show_config(mode="dicts")
        info = config.get("Build Dependencies", {}).get("blas", {})
        blas = f"{info.get('name', '?')} {info.get('version', '')}".strip()
    except Exception:  # noqa: BLE001 - purely informational
        pass
    commit = ""
    try:
        head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, check=True)
        dirty = subprocess.run(["git", "status", "--porcelain", "--untracked-files=no"], capture_output=True, text=True)
        commit = head.stdout.strip() + (" with uncommitted changes" if dirty.stdout.strip() else "")
    except (OSError, subprocess.CalledProcessError):
        pass
    return {
        "date": _dt.datetime.now(_dt.timezone.utc).strftime("%Y-%m-%d %H:%M UTC"),
        "cpus": os.cpu_count(),
        "usable_cpus": usable,
        "cpu_model": cpu_model,
        "python": platform.python_version(),
        "numpy": np.__version__,
        "blas": blas,
        "platform": f"{platform.system()} {platform.machine()}",
        "commit": commit,
        "blas_env": {name: os.environ.get(name) for name in BLAS_THREAD_VARS if os.environ.get(name)},
    }


def report(data: dict, env: dict) -> str:
    import numpy as np

    from whitted.tracer import renderer
    from whitted.tracer.renderer import TILE_SAMPLES

    def tiling(width, height, spp, size):
        saved, renderer.TILE_SAMPLES = renderer.TILE_SAMPLES, size
        try:
            return renderer.tiles(width, height, spp)
        finally:
            renderer.TILE_SAMPLES = saved

    runs, configs, repeats = data["runs"], data["configs"], data["repeats"]
    lines: list[str] = []
    add = lines.append
    notes: list[str] = []

    # -- header --------------------------------------------------------------
    add("# Render benchmark")
    add("")
    add(f"Produced by `make bench` (`benchmarks/bench_render.py`) on {env['date']}.")
    add("")
    add(f"- CPUs: {env['cpus']} ({env['usable_cpus']} usable by this process)" + (f", {env['cpu_model']}" if env["cpu_model"] else ""))
    add(f"- Python {env['python']}, NumPy {env['numpy']}" + (f" (BLAS: {env['blas']})" if env["blas"] else "") + f", {env['platform']}")
    if env["commit"]:
        add(f"- Source: commit {env['commit']}")
    blas_env = ", ".join(f"{k}={v}" for k, v in env["blas_env"].items()) or "none set (library defaults)"
    add(f"- BLAS thread variables in the environment: {blas_env}")
    sc = data["scene"]
    add(
        f"- Scene: `{SCENE}` ({sc['spheres']} spheres, {sc['ellipsoids']} ellipsoids, {sc['planes']} bounded planes, "
        f"{sc['lights']} lights, shadow rule {sc['shadow_rule']}), max depth {DEPTH}, 1 spp unless stated; "
        f"tiles of about {TILE_SAMPLES:,} samples"
    )
    add(
        f"- Every render ran in a fresh process after an untimed 32x24 warm-up render. Timed configurations ran "
        f"in {repeats} interleaved rounds; times are the best of {repeats}. The whole benchmark took "
        f"{data['elapsed'] / 60:.1f} min."
    )
    add("")
    add(
        "Ratios were measured side by side in this run and are the figures to quote; absolute times depend "
        "on the machine and its load. A ratio cell reads **best/best** (lowest-highest of the per-round "
        "ratios). See `benchmarks/README.md` for how each number is computed."
    )
    add("")

    # -- headline ratios -----------------------------------------------------
    f64, f32 = best(runs["f64_640"]), best(runs["f32_640"])
    img64, img32 = load_image(f64), load_image(f32).astype(np.float64)
    diff = np.abs(img32 - img64)
    over = (diff > 1 / 255).any(axis=2)
    w1_img, w2_img = load_image(f64), load_image(best(runs["w2_640"]))
    identical = bool(np.array_equal(w1_img, w2_img)) and w1_img.dtype == w2_img.dtype
    all_identical = identical and len({r["image_sha256"] for r in runs["f64_640"] + runs["w2_640"]}) == 1
    ref = load_image(runs["spp64_160"][0])
    rmse = {}
    for spp in (1, 4, 16):
        img = load_image(best(runs[f"spp{spp}_160"]))
        rmse[spp] = float(np.sqrt(np.mean((img - ref) ** 2)))

    add("## Headline ratios (side by side, this run)")
    add("")
    add("| comparison | time ratio | accuracy |")
    add("|---|---|---|")
    add(
        f"| float32 / float64, 640x480 | {ratio_cell(data, 'f32_640', 'f64_640')} | "
        f"max abs diff {diff.max():.3g}, {over.mean():.2%} of pixels off by > 1/255 |"
    )
    add(
        f"| workers=2 / workers=1, 640x480 | {ratio_cell(data, 'w2_640', 'f64_640')} | "
        f"images bit-identical: **{'yes' if all_identical else 'NO'}** |"
    )
    add(
        f"| workers=2 / workers=1, 1280x960 | {ratio_cell(data, 'w2_1280', 'f64_1280')} "
        f"(speed-up {best(runs['f64_1280'])['seconds'] / best(runs['w2_1280'])['seconds']:.2f}x) | images bit-identical: "
        f"**{'yes' if len({r['image_sha256'] for r in runs['f64_1280'] + runs['w2_1280']}) == 1 else 'NO'}** |"
    )
    add(
        f"| same, with 1 BLAS thread per process | {ratio_cell(data, 'b1w2_640', 'b1w1_640')} | "
        f"images bit-identical: **{'yes' if len({r['image_sha256'] for r in runs['b1w1_640'] + runs['b1w2_640'] + runs['f64_640']}) == 1 else 'NO'}** |"
    )
    add(f"| 1 BLAS thread / default, workers=1, 640x480 | {ratio_cell(data, 'b1w1_640', 'f64_640')} | - |")
    add(
        f"| 1 BLAS thread + malloc keeps memory / default, workers=1, 640x480 | "
        f"{ratio_cell(data, 'b1m_640', 'f64_640')} | images bit-identical: "
        f"**{'yes' if all(r['image_sha256'] == runs['f64_640'][0]['image_sha256'] for r in runs['b1m_640']) else 'NO'}** |"
    )
    for spp in (4, 16):
        add(f"| {spp} spp / 1 spp, 160x120 | {ratio_cell(data, f'spp{spp}_160', 'spp1_160')} | RMSE vs 64 spp {rmse[spp]:.4f} (1 spp: {rmse[1]:.4f}) |")
    add(f"| 1280x960 / 640x480, float64 | {ratio_cell(data, 'f64_1280', 'f64_640')} | (4x the pixels) |")
    fastest_tile = min(TILE_SIZES, key=lambda size: best(runs[f"tile{size}_640"])["seconds"])
    add(
        f"| tiles of {fastest_tile:,} / {TILE_SAMPLES:,} samples (the fastest measured / today's), 640x480 | "
        f"{ratio_cell(data, f'tile{fastest_tile}_640', f'tile{TILE_SAMPLES}_640')} | (section 6) |"
    )
    add("")

    # -- 1. resolution -------------------------------------------------------
    add("## 1. Float64 at 640x480 and 1280x960")
    add("")
    add("Rays traced and throughput per kind (best round). Rays/s is the kind's count over the seconds spent")
    add("intersecting rays of that kind (`seconds_by_kind`); shading, spawning and bookkeeping are not in it.")
    add("")
    add("| config | total s | kind | rays | intersect s | rays/s |")
    add("|---|---:|---|---:|---:|---:|")
    for name in ("f64_640", "f64_1280"):
        run = best(runs[name])
        stats = run["stats"]
        rps = rays_per_second(run)
        for i, kind in enumerate(KINDS):
            head = f"{configs[name]['label']} | {run['seconds']:.2f}" if i == 0 else " | "
            add(
                f"| {head} | {kind} | {stats.get(kind, 0):,} | {stats.get('seconds_by_kind', {}).get(kind, 0.0):.2f} | "
                f"{rps[kind]:,.0f} |"
            )
        rays = sum(stats.get(k, 0) for k in KINDS)
        in_kinds = sum(stats.get("seconds_by_kind", {}).values())
        add(f"| | | all | {rays:,} | {in_kinds:.2f} | {rays / run['seconds']:,.0f} per total s |")
    add("")
    add("Seconds per generation (generation 1 = primary rays with their shadow rays):")
    add("")
    gens = sorted({int(g) for name in ("f64_640", "f64_1280") for g in best(runs[name])["stats"]["seconds_per_generation"]})
    add("| config | " + " | ".join(f"gen {g}" for g in gens) + " | sum | outside generations |")
    add("|---|" + "---:|" * (len(gens) + 2))
    for name in ("f64_640", "f64_1280"):
        run = best(runs[name])
        per = run["stats"]["seconds_per_generation"]
        values = [per.get(str(g), 0.0) for g in gens]
        add(
            f"| {configs[name]['label']} | "
            + " | ".join(f"{v:.2f}" for v in values)
            + f" | {sum(values):.2f} | {run['seconds'] - sum(values):.2f} |"
        )
    add("")
    add("Seconds per phase, summed over the generations (`seconds_by_phase`, see `whitted.tracer.observers.PHASES`):")
    add("intersect = nearest hits; surface = escaped rays, hit points, normals, materials, media; shading = local")
    add("illumination without its shadow rays; shadow = the shadow rays' transmittance; secondary = reflected and")
    add("refracted weights and directions; spawn = the next generation built. With workers=2 the seconds are")
    add("summed over the processes (so they are CPU-like, not wall-clock).")
    add("")
    phases = ("intersect", "surface", "shading", "shadow", "secondary", "spawn")
    add("| config | " + " | ".join(phases) + " | sum |")
    add("|---|" + "---:|" * (len(phases) + 1))
    for name in ("f64_640", "f64_1280", "w2_1280", "f32_640"):
        by_phase = best(runs[name])["stats"].get("seconds_by_phase", {})
        add(
            f"| {configs[name]['label']} | " + " | ".join(f"{by_phase.get(p, 0.0):.2f}" for p in phases)
            + f" | {sum(by_phase.values()):.2f} |"
        )
    add("")
    add("Peak memory. `maxrss` is `getrusage(RUSAGE_SELF).ru_maxrss` of the render's process (interpreter,")
    add("NumPy, tracer and IR included; 'before' is after import, IR load and warm-up, so 'increase' is the")
    add("render's); the tracemalloc peak is the largest traced allocation total during the render alone")
    add("(a separate untimed run with tracing on).")
    add("")
    add("| config | maxrss before render MiB | maxrss peak MiB | increase MiB | tracemalloc peak MiB | image MiB |")
    add("|---|---:|---:|---:|---:|---:|")
    for name, mem in (("f64_640", "mem_640"), ("f64_1280", "mem_1280")):
        rss_before = max(r["maxrss_kib_before"] for r in runs[name]) * 1024
        rss_peak = max(r["maxrss_kib"] for r in runs[name]) * 1024
        traced = runs[mem][0]["tracemalloc_peak_bytes"]
        add(
            f"| {configs[name]['label']} | {mib(rss_before)} | {mib(rss_peak)} | {mib(rss_peak - rss_before)} | "
            f"{mib(traced)} | {mib(runs[name][0]['image_nbytes'])} |"
        )
    add("")

    # -- 2. precision --------------------------------------------------------
    add("## 2. Precision: float32 against float64, 640x480")
    add("")
    add("| precision | best s | s per round | CPU s (best round) | primary rays/s | reflected rays/s | refracted rays/s | shadow rays/s |")
    add("|---|---:|---|---:|---:|---:|---:|---:|")
    for name in ("f64_640", "f32_640"):
        run = best(runs[name])
        rps = rays_per_second(run)
        add(
            f"| {configs[name]['precision']} | {run['seconds']:.2f} | "
            + ", ".join(f"{r['seconds']:.2f}" for r in runs[name])
            + f" | {run['cpu_seconds_self'] + run['cpu_seconds_children']:.2f} | "
            + " | ".join(f"{rps[k]:,.0f}" for k in KINDS)
            + " |"
        )
    add("")
    add(f"Time ratio float32 / float64: {ratio_cell(data, 'f32_640', 'f64_640')}.")
    add("")
    add("Accuracy of the float32 image against the float64 one (linear RGB, all pixels and channels):")
    add("")
    add("| max abs diff | mean abs diff | pixels with a channel off by > 1/255 | ... by > 0.1 | rays float64 | rays float32 |")
    add("|---:|---:|---:|---:|---|---|")
    counts64 = ", ".join(f"{f64['stats'].get(k, 0):,}" for k in KINDS)
    counts32 = ", ".join(f"{f32['stats'].get(k, 0):,}" for k in KINDS)
    add(
        f"| {diff.max():.3g} | {diff.mean():.3g} | {over.mean():.3%} ({int(over.sum()):,} of {over.size:,}) | "
        f"{int((diff > 0.1).any(axis=2).sum()):,} | "
        f"{counts64} | {counts32} |"
    )
    add("")
    add("(Ray counts in the order primary, reflected, refracted, shadow.)")
    add("")

    # -- 3. samples per pixel -------------------------------------------------
    add("## 3. Samples per pixel at 160x120 against a 64-spp reference")
    add("")
    add("| spp | best s | s per round | time / 1 spp | RMSE vs 64 spp | rays traced |")
    add("|---:|---:|---|---|---:|---:|")
    for spp in (1, 4, 16):
        name = f"spp{spp}_160"
        run = best(runs[name])
        add(
            f"| {spp} | {run['seconds']:.2f} | " + ", ".join(f"{r['seconds']:.2f}" for r in runs[name])
            + f" | {ratio_cell(data, name, 'spp1_160')} | {rmse[spp]:.4f} | {sum(run['stats'].get(k, 0) for k in KINDS):,} |"
        )
    ref_run = runs["spp64_160"][0]
    add(
        f"| 64 (reference, 1 run) | {ref_run['seconds']:.2f} | - | {ref_run['seconds'] / best(runs['spp1_160'])['seconds']:.2f} | 0 | "
        f"{sum(ref_run['stats'].get(k, 0) for k in KINDS):,} |"
    )
    add("")
    add("RMSE is over all pixels and channels of the linear image. The reference is itself a 64-sample")
    add("estimate, so the RMSE of 16 spp includes some of the reference's own noise.")
    add("")

    # -- 4. workers ----------------------------------------------------------
    add("## 4. Worker processes: workers=2 against workers=1, float64")
    add("")
    add("| config | best s | s per round | CPU s, parent + workers (best round) | time / workers=1 | image identical to workers=1 |")
    add("|---|---:|---|---:|---|---|")
    short = {"f64_640": "workers=1", "b1w1_640": "workers=1, 1 BLAS thread", "f64_1280": "workers=1"}
    pairs = (("f64_640", "f64_640"), ("w2_640", "f64_640"), ("b1w1_640", "b1w1_640"), ("b1w2_640", "b1w1_640"),
             ("f64_1280", "f64_1280"), ("w2_1280", "f64_1280"))
    for name, base in pairs:
        run = best(runs[name])
        same = all(r["image_sha256"] == runs[base][0]["image_sha256"] for r in runs[name])
        add(
            f"| {configs[name]['label']} | {run['seconds']:.2f} | " + ", ".join(f"{r['seconds']:.2f}" for r in runs[name])
            + f" | {run['cpu_seconds_self']:.2f} + {run['cpu_seconds_children']:.2f} | "
            + ("1" if name == base else f"{ratio_cell(data, name, base)} (vs {short[base]})")
            + f" | {'yes' if same else 'NO'} |"
        )
    add("")
    add("The first two rows are the library defaults. '1 BLAS thread' rows set OPENBLAS_NUM_THREADS,")
    add("OMP_NUM_THREADS and MKL_NUM_THREADS to 1 in the render's process (its workers inherit them).")
    add("workers=2 is this process and one worker process, both rendering (`tracer/renderer.py`); its times")
    add("include starting the worker and sending it the scene, which overlap the parent's first tiles.")
    add("")

    # -- 5. diagnostics ------------------------------------------------------
    add("## 5. Diagnostics: where CPU time goes besides the tracer's arithmetic")
    add("")
    add("User and system CPU seconds and minor page faults of the render (render process plus workers),")
    add("best round. 'malloc keeps memory' raises glibc's mmap and trim thresholds (GLIBC_TUNABLES) so")
    add("that freed temporaries of up to 32 MiB stay in the heap instead of being unmapped and")
    add("page-faulted in again by the next allocation. 'Other load' is the CPU time the rest of the")
    add("machine used while the render ran (machine-wide busy time minus the render's own): rounds with")
    add("much of it are the noisy ones.")
    add("")
    add("| config | best s | s per round | user s | sys s | CPU s / wall s | minor faults | other load CPU s | time / default |")
    add("|---|---:|---|---:|---:|---:|---:|---:|---|")
    for name in ("f64_640", "b1w1_640", "b1m_640", "f32_640", "w2_640", "b1w2_640", "f64_1280"):
        run = best(runs[name])
        u = run["usage"]
        user = u["self"]["user"] + u["children"]["user"]
        system = u["self"]["sys"] + u["children"]["sys"]
        faults = u["self"]["minflt"] + u["children"]["minflt"]
        add(
            f"| {configs[name]['label']} | {run['seconds']:.2f} | " + ", ".join(f"{r['seconds']:.2f}" for r in runs[name])
            + f" | {user:.2f} | {system:.2f} | {(user + system) / run['seconds']:.2f} | {faults:,} | "
            + ("-" if run["other_cpu_seconds"] is None else f"{run['other_cpu_seconds']:.2f}")
            + " | "
            + (f"{ratio_cell(data, name, 'f64_640')}" if name in ("b1w1_640", "b1m_640") else "")
            + " |"
        )
    add("")

    # -- 6. tile size --------------------------------------------------------
    add("## 6. Tile size: samples per tile, 640x480 float64")
    add("")
    add(f"`TILE_SAMPLES` (`tracer/renderer.py`, today {TILE_SAMPLES:,}) is how many primary samples go through the")
    add("wavefront together: small tiles keep a generation's temporaries (rays x primitives) in the cache, large")
    add("ones spread the per-call overhead of NumPy over more rays.")
    add("")
    add(f"| samples per tile | tiles | best s | s per round | time / {TILE_SAMPLES:,} | image identical |")
    add("|---:|---:|---:|---|---|---|")
    tile_base = f"tile{TILE_SAMPLES}_640" if TILE_SAMPLES in TILE_SIZES else "f64_640"
    for size in TILE_SIZES:
        name = f"tile{size}_640"
        run = best(runs[name])
        tiles = len(tiling(640, 480, 1, size))
        same = all(r["image_sha256"] == runs["f64_640"][0]["image_sha256"] for r in runs[name])
        add(
            f"| {size:,} | {tiles} | {run['seconds']:.2f} | " + ", ".join(f"{r['seconds']:.2f}" for r in runs[name])
            + f" | {ratio_cell(data, name, tile_base)} | {'yes' if same else 'NO'} |"
        )
    add("")

    # -- 7. memory at 4K -------------------------------------------------------
    add("## 7. Peak memory of a 3840x2160 render, depth 5 (run once, not timed against anything)")
    add("")
    add("`maxrss` of the render's own process and of its largest worker process (`RUSAGE_CHILDREN`), each a")
    add("fresh process; the image (3 float64 per pixel) is part of the parent's. The tiles' working set does not")
    add("grow with the frame: only the image does.")
    add("")
    add("| config | wall s | parent maxrss MiB | largest worker maxrss MiB | parent + workers MiB | image MiB |")
    add("|---|---:|---:|---:|---:|---:|")
    for name in (n for n in configs if n.startswith("mem4k_")):
        run = runs[name][0]
        parent, worker = run["maxrss_kib"] * 1024, run["maxrss_kib_children"] * 1024
        workers = configs[name]["workers"]
        together = parent + (workers - 1) * worker
        add(
            f"| {configs[name]['label']} | {run['seconds']:.1f} | {mib(parent)} | "
            + (f"{mib(worker)} | {mib(together)}" if workers > 1 else f"- | {mib(together)}")
            + f" | {mib(run['image_nbytes'])} |"
        )
    add("")

    # -- checks and oddities -------------------------------------------------
    for name, config_runs in runs.items():
        if len(config_runs) > 1 and not deterministic(config_runs):
            notes.append(f"{configs[name]['label']}: the image differed between rounds.")
        for r in config_runs:
            for warning in r["warnings"]:
                notes.append(f"{configs[name]['label']}: render warning: {warning}")
        counts = {tuple(r["stats"].get(k, 0) for k in KINDS) for r in config_runs}
        if len(counts) > 1:
            notes.append(f"{configs[name]['label']}: ray counts differed between rounds.")
    for name in ("w2_640", "w2_1280"):
        run = best(runs[name])
        own = run["cpu_seconds_self"] + run["cpu_seconds_children"]
        if run["other_cpu_seconds"] is not None and run["other_cpu_seconds"] > 0.2 * own:
            notes.append(
                f"{configs[name]['label']}: other processes used {run['other_cpu_seconds']:.1f} CPU s beside the render's "
                f"{own:.1f}: the cores were not free, so its time against workers=1 says little (with Linux's autogroup "
                "scheduling the render's processes share one session's part of the CPU however many they are)."
            )
    cpu_ratio = (f64["cpu_seconds_self"] + f64["cpu_seconds_children"]) / f64["seconds"]
    if cpu_ratio > 1.3:
        notes.append(
            f"workers=1 at 640x480 used {cpu_ratio:.2f} CPU seconds per wall-clock second: a library thread pool "
            f"(BLAS) is busy beside the single render process; compare the '1 BLAS thread' rows."
        )
    if len(data["sources"]) > 1:
        seen = {}
        for rs in runs.values():
            for r in rs:
                seen.setdefault(r["source"], []).append(r["step"])
        where = "; ".join(f"{fp}: runs {', '.join(map(str, sorted(steps)))}" for fp, steps in seen.items())
        notes.append(
            f"The tracer's source changed while the benchmark ran ({len(data['sources'])} versions seen; {where}): "
            "some configurations measured different code. Rerun."
        )
    others = [
        (r["other_cpu_seconds"], configs[name]["label"], i + 1)
        for name, rs in runs.items()
        for i, r in enumerate(rs)
        if r["other_cpu_seconds"] is not None
    ]
    add("## Checks")
    add("")
    if others:
        worst = max(others)
        add(
            f"- Other load on the machine during the renders: {sum(o[0] for o in others):.1f} CPU s in all; "
            f"at most {worst[0]:.2f} CPU s during one render ({worst[1]}, round {worst[2]})."
        )
    add(
        f"- Tracer source the same in every render process: {'yes' if len(data['sources']) == 1 else 'NO'} "
        f"(fingerprint {runs['f64_640'][0]['source']})."
    )
    add(f"- Images identical across rounds for every configuration: {'yes' if not any('differed between rounds' in n for n in notes) else 'no'}.")
    add(f"- workers=2 image bit-identical to workers=1: {'yes' if all_identical else 'NO'}.")
    for note in notes:
        add(f"- {note}")
    add("")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--output", help="markdown file to write (default: print to stdout)")
    parser.add_argument("--repeats", type=int, default=3, help="rounds of the timed configurations (default 3)")
    parser.add_argument("--run-one", metavar="CONFIG_JSON", help=argparse.SUPPRESS)
    parser.add_argument("--launcher", action="store_true", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)

    if args.run_one:
        print(json.dumps(run_one(json.loads(args.run_one))))
        return 0
    if args.launcher:
        return launcher_loop()
    if args.repeats < 1:
        parser.error("--repeats must be >= 1")
    launcher = Launcher()  # first, while this process is still small
    try:
        with tempfile.TemporaryDirectory(prefix="whitted-bench-") as workdir:
            data = execute(args.repeats, workdir, launcher)
            env = environment()
            text = report(data, env)
    finally:
        launcher.close()
    if args.output:
        with open(args.output, "w", encoding="utf-8") as handle:
            handle.write(text)
        _log(f"wrote {args.output} ({data['elapsed']:.0f} s of rendering)")
    else:
        print(text)
    return 0


if __name__ == "__main__":
    sys.exit(main())
