"""mrafsc.cluster: a local Dask cluster listens on loopback only; --workers is bounded by the machine."""

from __future__ import annotations

import psutil
import pytest

from mrafsc.cluster import LOOPBACK, Cluster, check_local_workers, usable_cores
from mrafsc.interrupts import Deferred


def _listening(pid: int) -> list[tuple[str, int]]:
    procs = [psutil.Process(pid), *psutil.Process(pid).children(recursive=True)]
    out = []
    for p in procs:
        for c in p.net_connections(kind="inet"):
            if c.status == psutil.CONN_LISTEN:
                out.append((c.laddr.ip, c.laddr.port))
    return out


def test_a_local_cluster_listens_on_loopback_only():
    """Scheduler, its HTTP server, nannies and workers: every listening socket of this process and
    its children is on 127.0.0.1 (before, the scheduler's HTTP server listened on 0.0.0.0)."""
    import os

    with Deferred() as stop, Cluster(workers=2) as cl:
        cl.start(stop)
        assert cl.n_workers == 2
        ports = _listening(os.getpid())
        assert len(ports) >= 5, ports  # scheduler, its HTTP server, two nannies and two workers at least
        assert {ip for ip, _ in ports} == {LOOPBACK}, ports
        assert cl.client.scheduler.address.startswith(f"tcp://{LOOPBACK}:")


def test_workers_are_bounded_by_the_cores():
    cores = usable_cores()
    assert check_local_workers(cores) == cores
    with pytest.raises(ValueError, match=f"at most {cores}, the cores this process may use"):
        check_local_workers(cores + 1)
    with pytest.raises(ValueError, match="must be an integer >= 1"):
        check_local_workers(0)
    with pytest.raises(TypeError, match="must be an integer"):
        check_local_workers(2.0)
    with pytest.raises(ValueError, match="not both"):
        Cluster(workers=1, scheduler="tcp://127.0.0.1:1")
