"""The Dask cluster a batch runs on: a local one of worker processes, or an existing one by address."""

from __future__ import annotations

import contextlib
import logging
import os


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


@contextlib.contextmanager
def dask_client(workers: int | None = None, address: str | None = None):
    """A ``dask.distributed.Client``, closed (with its cluster) on exit.

    With ``address`` (``tcp://HOST:PORT``), the client joins that scheduler's
    cluster (started by ``dask scheduler`` and ``dask worker``, dask-jobqueue or
    dask-kubernetes) and ``workers`` is ignored. Otherwise a ``LocalCluster``
    of ``workers`` processes (default :func:`usable_cores`), one thread each,
    listening on 127.0.0.1 only, without a dashboard.
    """
    from dask.distributed import Client, LocalCluster

    if address:
        client = Client(address, timeout="30s")
        try:
            yield client
        finally:
            client.close()
        return
    with LocalCluster(
        n_workers=workers or usable_cores(), threads_per_worker=1, processes=True, host="127.0.0.1",
        # A task that fails reports its error to the batch, which says it in one line; the worker's own
        # "Compute Failed" log with its traceback would only repeat it.
        dashboard_address=None, silence_logs=logging.CRITICAL,
    ) as cluster, Client(cluster) as client:
        yield client


def finished(futures: list, items: dict, *, desc: str, unit: str, progress: bool):
    """Yield ``(item, result, error)`` for each future as it finishes, under one progress bar.

    ``items`` maps each future's key to what it computes (a case, a scene);
    a future that raised gives ``result = None`` and its exception as
    ``error``, so one failure is its own row and the batch goes on.
    """
    import sys

    from dask.distributed import as_completed
    from tqdm import tqdm

    bar = tqdm(total=len(futures), desc=desc, unit=unit, disable=None if progress else True, file=sys.stderr)
    try:
        for future in as_completed(futures):
            try:
                result, error = future.result(), None
            except Exception as exc:  # noqa: BLE001 - reported by the caller in the item's own row
                result, error = None, exc
            yield items[future.key], result, error
            bar.update()
    finally:
        bar.close()
