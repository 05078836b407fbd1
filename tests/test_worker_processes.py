"""whitted's own Dask workers keep image-sized arrays in the heap (whitted.core.worker_processes)."""

import os

from whitted.core.worker_processes import MMAP_THRESHOLD, worker_environment


def _malloc_settings():
    return {key: os.environ.get(key) for key in ("MALLOC_MMAP_THRESHOLD_", "MALLOC_TRIM_THRESHOLD_")}


def test_workers_start_with_a_fixed_mmap_threshold_beside_dasks_own_settings():
    import dask
    from dask.distributed import Client, LocalCluster

    dasks_own = dict(dask.config.get("distributed.nanny.pre-spawn-environ"))
    with worker_environment(), LocalCluster(n_workers=1, threads_per_worker=1, processes=True, host="127.0.0.1",
                                            dashboard_address=None) as cluster, Client(cluster) as client:
        (settings,) = client.run(_malloc_settings).values()
    assert settings["MALLOC_MMAP_THRESHOLD_"] == str(MMAP_THRESHOLD)
    assert settings["MALLOC_TRIM_THRESHOLD_"] == str(dasks_own["MALLOC_TRIM_THRESHOLD_"])  # Dask's own setting kept
    assert dict(dask.config.get("distributed.nanny.pre-spawn-environ")) == dasks_own  # only within the block
