"""Joining an existing Dask cluster: the connection timeout, and the check that every worker runs the same whitted.

The commands that take ``--scheduler`` (golden, grade, render) wait
``--connect-timeout`` seconds (default 30) for the scheduler, then compare
each worker's versions of whitted and of what its outputs depend on with
their own, and refuse a cluster with a worker that differs (naming it) unless
``--no-version-check``. The version tests run an in-process LocalCluster whose
worker is made to report other versions.
"""

from __future__ import annotations

import json
import socket
import subprocess
import sys
import time

import pytest

from whitted import __version__
from whitted.batch.scheduler import (
    CHECKED_PACKAGES, CONNECT_TIMEOUT, ClusterError, connect, installed_versions, version_differences, worker_versions,
)
from whitted.cli import build_parser, main

from conftest import ROOT
from test_golden import tiny_assignment


def free_port() -> int:
    """A port of 127.0.0.1 that nothing listens on (bound, then let go)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@pytest.mark.parametrize("command", ["golden", "grade", "render"])
def test_a_scheduler_nothing_listens_on_fails_within_the_connect_timeout_with_one_line(command, tmp_path):
    folder = tiny_assignment(tmp_path / "a", cases=1)
    address = f"tcp://127.0.0.1:{free_port()}"
    arguments = {
        "golden": [str(folder), "-o", str(tmp_path / "g")],
        "grade": ["--golden", str(_golden(tmp_path)), "--submissions", str(tmp_path), "-o", str(tmp_path / "r")],
        "render": [str(ROOT / "scenes" / "shadows.usda"), str(ROOT / "scenes" / "refraction.usda"), "-o", str(tmp_path / "i")],
    }[command]
    started = time.perf_counter()
    done = subprocess.run(
        [sys.executable, "-m", "whitted.cli", command, *arguments, "--scheduler", address, "--connect-timeout", "1", "--quiet"],
        capture_output=True, text=True, cwd=tmp_path, timeout=120,
    )
    seconds = time.perf_counter() - started
    assert done.returncode == 2, done.stderr
    assert done.stderr.startswith(f"error: cannot reach the Dask scheduler at {address} within 1 s; is it running")
    assert done.stderr.count("\n") == 1, done.stderr
    assert seconds < 20, seconds  # the wait is the option's second plus start-up, never Dask's 30 s


def _golden(tmp_path):
    """A golden folder the grader can read (one case without probes), written by hand."""
    import numpy as np

    from whitted.core.image_io import write_image

    folder = tmp_path / "golden"
    folder.mkdir(exist_ok=True)
    write_image(folder / "c.exr", np.full((4, 4, 3), 0.5, np.float32))
    manifest = {"format": "whitted-golden", "version": 1, "rubric": {},
                "cases": [{"name": "c", "points": 1, "probes": [], "outputs": {"exr": "c.exr", "trees": {}}, "status": "ok"}]}
    (folder / "manifest.json").write_text(json.dumps(manifest))
    return folder


def test_the_cluster_options_default_to_30_s_and_a_check_and_need_a_scheduler(tmp_path, capsys):
    from whitted.cli.common import cluster_settings

    for command in (["golden", "A", "-o", "G"], ["grade"], ["render", "a.usda", "b.usda"]):
        args = build_parser().parse_args([*command, "--scheduler", "tcp://h:8786"])
        assert cluster_settings(args) == {"connect_timeout": CONNECT_TIMEOUT, "check_versions": True} and CONNECT_TIMEOUT == 30
        args = build_parser().parse_args([*command, "--scheduler", "tcp://h:8786", "--connect-timeout", "2.5", "--no-version-check"])
        assert cluster_settings(args) == {"connect_timeout": 2.5, "check_versions": False}
    folder = tiny_assignment(tmp_path / "a", cases=1)
    for extra in (["--connect-timeout", "5"], ["--no-version-check"]):
        assert main(["golden", str(folder), "-o", str(tmp_path / "g"), *extra]) == 2
        assert f"error: {extra[0]} needs --scheduler" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        build_parser().parse_args(["golden", "A", "-o", "G", "--scheduler", "tcp://h:1", "--connect-timeout", "0"])
    assert "must be a number > 0" in capsys.readouterr().err


def test_a_service_that_accepts_but_is_no_scheduler_is_given_up_on_in_time():
    """Dask does not bound its handshake: a port that accepts and never answers would keep the client for ever."""
    with socket.socket() as server:
        server.bind(("127.0.0.1", 0))
        server.listen()  # the kernel accepts connections; nothing ever replies
        address = f"tcp://127.0.0.1:{server.getsockname()[1]}"
        started = time.perf_counter()
        with pytest.raises(ClusterError, match="accepted the connection but no Dask scheduler answered within 1 s"):
            connect(address, connect_timeout=1)
        assert time.perf_counter() - started < 10


def test_a_tls_address_without_certificates_a_bad_address_and_tcp_when_encryption_is_required_are_one_line():
    with pytest.raises(ClusterError, match="Dask has no TLS certificates for this client; set distributed.comm.tls.ca-file"):
        connect(f"tls://127.0.0.1:{free_port()}", connect_timeout=1)
    with pytest.raises(ClusterError, match="unknown address scheme 'http'"):
        connect("http://127.0.0.1:1", connect_timeout=1)
    import dask

    with dask.config.set({"distributed.comm.require-encryption": True}), pytest.raises(
        ClusterError, match="encryption required by Dask configuration, refusing communication"
    ):
        connect(f"tcp://127.0.0.1:{free_port()}", connect_timeout=1)


def test_version_differences_name_each_package_and_a_missing_one():
    mine = {"whitted": "0.1.0", "numpy": "2.4.6"}
    workers = {"tcp://b:2": {"whitted": "0.1.0", "numpy": "2.4.6"}, "tcp://a:1": {"whitted": None, "numpy": "2.3.0"}}
    assert version_differences(mine, workers) == {"tcp://a:1": ["whitted not installed (here 0.1.0)", "numpy 2.3.0 (here 2.4.6)"]}


@pytest.fixture
def cluster():
    """Two in-process workers on 127.0.0.1 (threads of this process: their version reports can be changed)."""
    from dask.distributed import LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False, protocol="tcp://", host="127.0.0.1",
                      dashboard_address=None) as cluster:
        yield cluster


def report_other_versions(worker, **versions):
    """Make ``worker`` report ``versions`` for some packages, as a worker with another installation would."""
    real = worker.handlers["versions"]

    def versions_handler(packages=None):
        reported = real(packages=packages)
        reported["packages"].update(versions)
        return reported

    worker.handlers["versions"] = versions_handler


def test_workers_with_the_same_versions_are_accepted(cluster):
    client = connect(cluster.scheduler_address, connect_timeout=5)
    try:
        reported = worker_versions(client)
        assert sorted(reported) == sorted(w.address for w in cluster.workers.values())
        assert all(versions == installed_versions() for versions in reported.values())
        assert set(installed_versions()) == set(CHECKED_PACKAGES) and installed_versions()["whitted"] == __version__
    finally:
        client.close()


def test_a_worker_with_another_whitted_is_refused_by_name(cluster, tmp_path, capsys):
    """Refused when joining, before any task is sent (nothing runs on these in-process workers)."""
    other, same = list(cluster.workers.values())
    report_other_versions(other, whitted="0.0.9", **{"usd-core": None})
    folder = tiny_assignment(tmp_path / "a", cases=2)
    out = tmp_path / "g"
    assert main(["golden", str(folder), "-o", str(out), "--scheduler", cluster.scheduler_address, "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith(f"error: a worker of the cluster differs from this whitted: {other.address} has whitted 0.0.9 "
                          f"(here {__version__}), usd-core not installed (here ")
    assert "--no-version-check" in err and same.address not in err and err.count("\n") == 1
    assert not (out / "manifest.json").exists()

    golden = _golden(tmp_path)
    (tmp_path / "class" / "alice").mkdir(parents=True)
    assert main(["grade", "--golden", str(golden), "--submissions", str(tmp_path / "class"), "-o", str(tmp_path / "r"),
                 "--scheduler", cluster.scheduler_address, "--quiet"]) == 2
    assert f"{other.address} has whitted 0.0.9" in capsys.readouterr().err
    assert not (tmp_path / "r" / "grades.csv").exists()

    client = connect(cluster.scheduler_address, connect_timeout=5, check_versions=False)  # what --no-version-check asks
    client.close()


def test_no_version_check_uses_a_cluster_whose_workers_differ(tmp_path, monkeypatch, capsys):
    """Worker processes that differ from this process (whose own versions are made to differ here)."""
    from whitted.batch import scheduler
    from whitted.batch.scheduler import dask_client

    real = scheduler.installed_versions
    monkeypatch.setattr(scheduler, "installed_versions", lambda packages=CHECKED_PACKAGES: {**real(packages), "numpy": "9.9"})
    folder = tiny_assignment(tmp_path / "a", cases=2)
    out = tmp_path / "g"
    with dask_client(workers=2) as client:  # an existing cluster of worker processes
        address = client.scheduler.address
        assert main(["golden", str(folder), "-o", str(out), "--scheduler", address, "--quiet"]) == 2
        err = capsys.readouterr().err
        assert err.startswith("error: 2 of the cluster's workers differ from this whitted: ") and "numpy" in err
        assert all(f"{worker} has numpy " in err for worker in client.scheduler_info()["workers"])
        assert main(["golden", str(folder), "-o", str(out), "--scheduler", address, "--quiet", "--no-version-check"]) == 0
    assert [case["status"] for case in json.loads((out / "manifest.json").read_text())["cases"]] == ["ok", "ok"]


def test_every_differing_worker_is_counted(cluster):
    for worker in cluster.workers.values():
        report_other_versions(worker, numpy="1.26.4")
    with pytest.raises(ClusterError) as caught:
        connect(cluster.scheduler_address, connect_timeout=5)
    message = str(caught.value)
    assert message.startswith("2 of the cluster's workers differ from this whitted: ")
    assert all(f"{w.address} has numpy 1.26.4" in message for w in cluster.workers.values())
