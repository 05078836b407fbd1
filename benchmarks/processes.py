"""Timing whole processes side by side: the helpers the start-up and POV-Ray benchmarks share.

A measured command is a fresh process started from the repository root; its
wall time is taken around it with ``time.perf_counter``, its CPU time (user +
system, all threads) from ``os.wait4``, and the CPU time the rest of the
machine used meanwhile from ``/proc/stat`` (:func:`bench_render.machine_busy_seconds`).
Comparisons are medians of per-round ratios, each round running both sides of
a ratio seconds apart under the same load.
"""

from __future__ import annotations

import contextlib
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_render import machine_busy_seconds  # noqa: E402

ROOT = Path(__file__).resolve().parent.parent
"""The repository root: every measured process runs there."""

UNSET_IN_CHILDREN = ("PYTHONDONTWRITEBYTECODE", "OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS")


class TimedOut(Exception):
    """A measured process ran past its time limit and was killed; ``seconds`` is the limit."""

    def __init__(self, command: list[str], seconds: float):
        super().__init__(f"{' '.join(command)} timed out after {seconds:g} s")
        self.seconds = seconds


def whitted_script() -> str:
    """The ``whitted`` command beside the running interpreter (the project's virtualenv)."""
    script = Path(sys.executable).parent / "whitted"
    if not script.is_file():
        sys.exit(f"no whitted script beside {sys.executable}: run `make setup` first")
    return str(script)


def child_environment() -> dict:
    """The environment of the measured processes: ours, without :data:`UNSET_IN_CHILDREN`.

    ``PYTHONDONTWRITEBYTECODE`` would make every run compile the project's
    modules from source again (about 30 ms), which no installed copy does; the
    BLAS thread variables are left to each command (the library defaults, or
    what whitted's CLI sets), as on a machine where nobody set them.
    """
    return {k: v for k, v in os.environ.items() if k not in UNSET_IN_CHILDREN}


def povray_executable() -> str | None:
    """The ``povray`` on PATH (Debian's package), or None."""
    return shutil.which("povray")


def povray_version() -> str:
    proc = subprocess.run(["povray", "--version"], capture_output=True, text=True)
    for line in (proc.stdout + proc.stderr).splitlines():
        if line.startswith("POV-Ray ") or "Ray Tracer Version" in line:
            return line.split("Version", 1)[-1].replace("POV-Ray", "").strip().split(" ")[0]
    return "installed (version unknown)"


def _kill_group(pid: int) -> None:
    with contextlib.suppress(ProcessLookupError):
        os.killpg(pid, signal.SIGKILL)


def run_process(command: list[str], env: dict, timeout: float | None = None) -> dict:
    """Run ``command`` to the end; its wall seconds, CPU seconds and the machine's other load.

    A failing command stops the benchmark with its error output. With
    ``timeout`` (seconds) a command still running then is killed with its process group (SIGKILL)
    and :class:`TimedOut` raised.
    """
    busy_before = machine_busy_seconds()
    with tempfile.TemporaryFile() as errors:
        start = time.perf_counter()
        # A session of its own, so that a timeout kills the command's worker processes with it.
        process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=errors, env=env, cwd=ROOT, start_new_session=True)
        # The timer kills the group while this thread blocks in wait4 (Popen.wait would reap the child and lose its usage).
        timer = threading.Timer(timeout, _kill_group, (process.pid,)) if timeout else None
        if timer:
            timer.start()
        try:
            _, status, usage = os.wait4(process.pid, 0)
        finally:
            if timer:
                timer.cancel()
        wall = time.perf_counter() - start
        process.returncode = os.waitstatus_to_exitcode(status)
        if timeout and wall >= timeout and process.returncode == -signal.SIGKILL:
            raise TimedOut(command, timeout)
        if process.returncode != 0:
            errors.seek(0)
            sys.exit(f"{' '.join(command)} failed ({process.returncode}):\n{errors.read().decode(errors='replace')[-2000:]}")
    busy_after = machine_busy_seconds()
    cpu = usage.ru_utime + usage.ru_stime
    other = None if busy_before is None or busy_after is None else max(0.0, busy_after - busy_before - cpu)
    return {"wall": wall, "cpu": cpu, "user": usage.ru_utime, "sys": usage.ru_stime, "other": other}


def median_of(runs: list[dict], key: str) -> float:
    return statistics.median(r[key] for r in runs)


def paired_ratios(numerators: list[dict], denominators: list[dict], key: str = "wall") -> list[float]:
    """The per-round ratios of two commands measured in the same rounds."""
    return [a[key] / b[key] for a, b in zip(numerators, denominators)]


def ratio_text(ratios: list[float]) -> str:
    """A ratio cell: **median** (lowest-highest of the per-round ratios)."""
    return f"**{statistics.median(ratios):.2f}** ({min(ratios):.2f}-{max(ratios):.2f})"
