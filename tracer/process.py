"""Process-wide settings that make the wavefront fast, measured in ``make bench``.

* **One BLAS thread.** The bounded-plane test uses ``(N, 3) @ (3, P)``
  products; OpenBLAS's own thread pool gains nothing on them and, with
  several render workers, oversubscribes the cores.
* **glibc keeps freed blocks.** A wavefront allocates and frees large
  temporaries every generation; by default glibc returns each one to the
  system and the next allocation page-faults it back (about 40% of a render).
  Raising the mmap and trim thresholds keeps up to 256 MiB of freed memory in
  the process instead. This is process-wide and permanent; it is a no-op where
  the C library is not glibc.
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util

from threadpoolctl import threadpool_limits

_M_TRIM_THRESHOLD = -1
_M_MMAP_THRESHOLD = -3
_tuned = False


def keep_freed_memory() -> bool:
    """Ask glibc's malloc to keep freed blocks (once per process); return whether it did."""
    global _tuned
    if _tuned:
        return True
    name = ctypes.util.find_library("c")
    try:
        libc = ctypes.CDLL(name) if name else None
        mallopt = libc.mallopt if libc is not None else None
    except (OSError, AttributeError):
        return False
    if mallopt is None:
        return False
    ok = mallopt(_M_MMAP_THRESHOLD, 32 * 1024 * 1024) == 1 and mallopt(_M_TRIM_THRESHOLD, 256 * 1024 * 1024) == 1
    _tuned = ok
    return ok


@contextlib.contextmanager
def render_settings():
    """The settings above, for the duration of a render (BLAS) and for good (malloc)."""
    keep_freed_memory()
    with threadpool_limits(limits=1, user_api="blas"):
        yield
