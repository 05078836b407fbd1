"""The Dask cluster a batch runs on: a local one of worker processes, or an existing one by address.

Joining an existing cluster, the client waits at most ``connect_timeout``
seconds for its scheduler, then checks that every worker runs the same
whitted, and the same versions of the packages its outputs depend on
(:data:`CHECKED_PACKAGES`), as this process: a worker that differs would
render goldens or grade students otherwise than the machine that asked.
"""

from __future__ import annotations

import contextlib
import importlib.metadata
import logging
import os

CONNECT_TIMEOUT = 30.0
"""Seconds to wait for the scheduler of an existing cluster (Dask's own default, ``distributed.comm.timeouts.connect``)."""

CHECKED_PACKAGES = ("whitted", "numpy", "usd-core", "OpenImageIO", "colour-science", "flip-evaluator")
"""What must be the same on every worker: whitted, and what its images, trees and grades are computed with."""


class ClusterError(Exception):
    """An existing cluster that cannot be used: its scheduler does not answer, or a worker differs. One line."""


def usable_cores() -> int:
    """The cores this process may run on (its CPU affinity), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not Linux
        return max(1, os.cpu_count() or 1)


@contextlib.contextmanager
def dask_client(
    workers: int | None = None, address: str | None = None, *, connect_timeout: float | None = None,
    check_versions: bool = True,
):
    """A ``dask.distributed.Client``, closed (with its cluster) on exit.

    With ``address`` (``tcp://HOST:PORT`` or ``tls://HOST:PORT``), the client
    joins that scheduler's cluster (started by ``dask scheduler`` and ``dask
    worker``, dask-jobqueue or dask-kubernetes) and ``workers`` is ignored: see
    :func:`connect` for ``connect_timeout`` and ``check_versions``. TLS
    certificates come from Dask's configuration (``distributed.comm.tls``).
    Otherwise a ``LocalCluster`` of ``workers`` processes (default
    :func:`usable_cores`), one thread each, listening on 127.0.0.1 only,
    without a dashboard.
    """
    from dask.distributed import Client, LocalCluster

    if address:
        client = connect(address, connect_timeout=connect_timeout, check_versions=check_versions)
        try:
            yield client
        finally:
            client.close()
        return
    from whitted.core.worker_processes import worker_environment

    with worker_environment(), LocalCluster(
        n_workers=workers or usable_cores(), threads_per_worker=1, processes=True, host="127.0.0.1",
        # A task that fails reports its error to the batch, which says it in one line; the worker's own
        # "Compute Failed" log with its traceback would only repeat it.
        dashboard_address=None, silence_logs=logging.CRITICAL,
    ) as cluster, Client(cluster) as client:
        yield client


def connect(address: str, *, connect_timeout: float | None = None, check_versions: bool = True):
    """A client of the scheduler at ``address``, or :class:`ClusterError` with one line saying why not.

    Waits at most ``connect_timeout`` seconds for the scheduler (default
    :data:`CONNECT_TIMEOUT`). With
    ``check_versions`` (the default), every worker connected by then must
    report the versions of :data:`CHECKED_PACKAGES` that this process has
    (:func:`check_worker_versions`); the client is closed before the error.
    """
    connect_timeout = CONNECT_TIMEOUT if connect_timeout is None else connect_timeout
    try:
        client = _within(connect_timeout + HANDSHAKE_GRACE, _new_client, address, connect_timeout)
    except _Unanswered:
        raise ClusterError(
            f"something at {address} accepted the connection but no Dask scheduler answered within {connect_timeout:g} s; "
            "is it another service on that port (the dashboard is 8787 by default, the scheduler 8786)?"
        ) from None
    except (OSError, TimeoutError) as exc:
        detail = "" if str(exc).startswith("Timed out") else f" ({_one_line(exc)})"  # Dask's says what ours says
        raise ClusterError(
            f"cannot reach the Dask scheduler at {address} within {connect_timeout:g} s{detail}; "
            "is it running, and are the address and the protocol (tcp:// or tls://) right? "
            "--connect-timeout sets the wait"
        ) from None
    except (ValueError, TypeError, RuntimeError, ImportError) as exc:  # an address Dask cannot parse, TLS without
        # certificates, tcp:// when Dask's configuration requires encryption, a scheduler refusing this client's Dask
        if address.startswith("tls://") and "ssl_context" in str(exc):
            raise ClusterError(
                f"cannot connect to the Dask scheduler at {address}: Dask has no TLS certificates for this client; "
                "set distributed.comm.tls.ca-file, distributed.comm.tls.client.cert and distributed.comm.tls.client.key "
                "in Dask's configuration (or the DASK_DISTRIBUTED__COMM__TLS__... variables)"
            ) from None
        raise ClusterError(f"cannot connect to the Dask scheduler at {address}: {_one_line(exc)}") from None
    except MemoryError:  # a frame length read from a service that is not a scheduler
        raise ClusterError(
            f"what answers at {address} is not a Dask scheduler (its reply could not be read); "
            "is it another service on that port, such as the dashboard (8787 by default)?"
        ) from None
    if check_versions:
        try:
            check_worker_versions(client)
        except BaseException:
            client.close()
            raise
    return client


HANDSHAKE_GRACE = 2.0
"""Seconds beyond the connect timeout for Dask's handshake, which Dask itself does not bound: a service that is not a
scheduler but accepts connections (a web server) would otherwise keep the client waiting for ever."""


class _Unanswered(Exception):
    pass


def _new_client(address: str, timeout: float):
    """``Client(address, timeout=timeout)``, closed at once when it fails.

    A client whose start failed is otherwise closed by the garbage collector,
    at any later moment and in any thread: when that moment falls inside the
    start of another cluster or client (the collector runs where memory is
    allocated), Dask's loop runner waits for a lock its own thread holds, and
    the process hangs. Closed here, the failed client leaves nothing behind.
    """
    from dask.distributed import Client

    client = Client.__new__(Client)
    try:
        client.__init__(address, timeout=timeout)
    except BaseException:
        with contextlib.suppress(Exception):
            client.close(timeout=HANDSHAKE_GRACE)
        raise
    return client


def _within(seconds: float, make, *args, **kwargs):
    """``make(*args, **kwargs)`` in a daemon thread, or :class:`_Unanswered` when it has not returned in ``seconds``."""
    import threading

    outcome: dict = {}

    def attempt():
        try:
            outcome["value"] = make(*args, **kwargs)
        except BaseException as exc:  # noqa: BLE001 - raised again in the caller's thread
            outcome["error"] = exc

    thread = threading.Thread(target=attempt, name="whitted-connect", daemon=True)
    thread.start()
    thread.join(seconds)
    if thread.is_alive():
        raise _Unanswered()
    if "error" in outcome:
        raise outcome["error"]
    return outcome["value"]


def installed_versions(packages=CHECKED_PACKAGES) -> dict[str, str | None]:
    """This process's version of each package, ``None`` for one that is not installed."""
    versions = {}
    for name in packages:
        try:
            versions[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            versions[name] = None
    return versions


def worker_versions(client, packages=CHECKED_PACKAGES) -> dict[str, dict[str, str | None]]:
    """``{worker address: {package: version or None}}`` for the workers connected now, as Dask reports them."""
    reported = client.get_versions(packages=list(packages))
    workers = {}
    for address, info in (reported.get("workers") or {}).items():
        found = (info or {}).get("packages") or {}
        workers[address] = {name: found.get(name) for name in packages}
    return workers


def version_differences(mine: dict[str, str | None], workers: dict[str, dict[str, str | None]]) -> dict[str, list[str]]:
    """Per worker that differs from ``mine``: its differences, as ``"numpy 2.3.1 (here 2.4.6)"``."""
    differences = {}
    for address in sorted(workers):
        found = workers[address]
        lines = [
            f"{name} {found.get(name) or 'not installed'} (here {version or 'not installed'})"
            for name, version in mine.items() if found.get(name) != version
        ]
        if lines:
            differences[address] = lines
    return differences


def check_worker_versions(client, packages=CHECKED_PACKAGES) -> None:
    """Raise :class:`ClusterError` naming the workers whose versions of ``packages`` differ from this process's."""
    differences = version_differences(installed_versions(packages), worker_versions(client, packages))
    if not differences:
        return
    shown = [f"{address} has {', '.join(lines)}" for address, lines in list(differences.items())[:3]]
    more = len(differences) - len(shown)
    count = f"{len(differences)} of the cluster's workers differ" if len(differences) > 1 else "a worker of the cluster differs"
    raise ClusterError(
        f"{count} from this whitted: {'; '.join(shown)}{f'; and {more} more' if more > 0 else ''}; "
        "install the same versions on every worker (or pass --no-version-check to use them anyway)"
    )


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split())
    return text or type(exc).__name__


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
