"""How whitted's own Dask worker processes start (the LocalClusters of ``whitted golden`` and ``whitted grade``).

Dask's nanny starts each worker with ``MALLOC_TRIM_THRESHOLD_`` set, so that
freed memory goes back to the operating system. With any of glibc's malloc
settings given, glibc stops raising its mmap threshold as programs free large
blocks: every array over 128 KiB (a 160 x 120 RGB image in float64 is 450
KiB) is then mapped and unmapped again, each of its pages faulted in zeroed.
Grading the demo class (36 students x 12 cases) on two workers spent 38 s of
its 107 s of CPU in the kernel that way. A fixed threshold of 32 MiB keeps the
arrays of an image-sized computation in the heap: 4 s of system time, the
same grades.
"""

from __future__ import annotations

import contextlib

MMAP_THRESHOLD = 32 * 2**20
"""Bytes: allocations below this come from the heap (glibc's ``MALLOC_MMAP_THRESHOLD_``)."""


@contextlib.contextmanager
def worker_environment():
    """Within it, Dask nannies start their workers with :data:`MMAP_THRESHOLD` as well as Dask's own settings."""
    import dask

    environ = dict(dask.config.get("distributed.nanny.pre-spawn-environ", default={}) or {})
    environ["MALLOC_MMAP_THRESHOLD_"] = MMAP_THRESHOLD
    with dask.config.set({"distributed.nanny.pre-spawn-environ": environ}):
        yield
