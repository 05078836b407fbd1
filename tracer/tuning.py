"""Process tuning for fast renders: one BLAS thread, glibc keeping freed memory.

Both settings belong to the whole process. A render always runs with one BLAS
thread for its duration (:func:`one_blas_thread`, restored on return: it is
3 to 4 times faster); the permanent malloc setting is applied only when asked
(``render(..., tune_process=True)``), in the worker processes that a render
starts for itself, and in the ``whitted`` command's own process. Their effect
is measured in ``make bench``.

* **One BLAS thread.** The bounded-plane test uses ``(N, 3) @ (3, P)``
  products; OpenBLAS's own thread pool gains nothing on them and, with
  several render workers, oversubscribes the cores.
* **glibc keeps freed blocks.** A wavefront allocates and frees large
  temporaries every generation; by default glibc returns each one to the
  system and the next allocation page-faults it back (about 40% of a render).
  Raising the mmap and trim thresholds keeps up to 256 MiB of freed memory in
  the process instead. This is permanent for the process (glibc cannot be
  asked for the previous thresholds); it is a no-op where the C library is
  not glibc.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util

from threadpoolctl import threadpool_limits

_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
_MMAP_THRESHOLD_BYTES = 32 * 1024 * 1024
_TRIM_THRESHOLD_BYTES = 256 * 1024 * 1024
_kept = False


def keep_freed_memory() -> bool:
    """Ask glibc's malloc to keep freed blocks (once per process, for good); return whether it did."""
    global _kept
    if _kept:
        return True
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name) if name else None
        mallopt = libc.mallopt if libc is not None else None
    except (OSError, AttributeError):
        return False
    if mallopt is None:
        return False
    ok = mallopt(_M_MMAP_THRESHOLD, _MMAP_THRESHOLD_BYTES) == 1 and mallopt(_M_TRIM_THRESHOLD, _TRIM_THRESHOLD_BYTES) == 1
    _kept = ok
    return ok


def freed_memory_kept() -> bool:
    """Whether :func:`keep_freed_memory` has changed this process's malloc settings."""
    return _kept


def one_blas_thread():
    """A context in which BLAS uses one thread; the previous limits come back after it."""
    return threadpool_limits(limits=1, user_api="blas")


@contextlib.contextmanager
def tuned_process():
    """One BLAS thread while the block runs (restored after it), and glibc keeping freed memory for good."""
    keep_freed_memory()
    with one_blas_thread():
        yield


def tune_this_process() -> None:
    """Both settings for the rest of the process's life: for processes whitted owns.

    Those are the worker processes a render starts and the ``whitted``
    command's own process, never a library caller's.
    """
    keep_freed_memory()
    threadpool_limits(limits=1, user_api="blas")
