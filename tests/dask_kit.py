"""A Dask ``LocalCluster`` for tests: worker processes over TCP on loopback, every port
OS-assigned. The scheduler's HTTP server too: with ``dashboard_address=None`` distributed
still binds it to the fixed port 8787, so two clusters of one suite collided (a warning,
then another port)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager


@contextmanager
def local_cluster(n_workers: int) -> Iterator:
    """A running ``distributed.LocalCluster`` of ``n_workers`` one-thread processes."""
    import distributed

    with distributed.LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True,
                                  host="127.0.0.1", scheduler_port=0,
                                  dashboard_address="127.0.0.1:0") as cluster:
        yield cluster
