"""The Monte Carlo map: the same numbers locally, in a process pool and on a real Dask
cluster (a LocalCluster with two worker processes over TCP on loopback)."""

from __future__ import annotations

import argparse
import sys

import cloudpickle
import numpy as np
import pytest

from learnfly.parallel import add_executor_args, dask_executor, executor_from_args, run_map
from tests.dask_kit import local_cluster

cloudpickle.register_pickle_by_value(sys.modules[__name__])  # workers need not import tests


def seeded_draw(seed: int) -> float:
    """One 'run': its result depends on its own seed only."""
    return float(np.random.default_rng(seed).standard_normal(1000).mean())


def test_local_and_process_pool_agree():
    seeds = list(range(8))
    assert run_map(seeded_draw, seeds, workers=1) == run_map(seeded_draw, seeds, workers=2)


@pytest.mark.timeout(120)
def test_dask_cluster_gives_identical_results():
    pytest.importorskip("distributed")
    seeds = list(range(16))
    local = run_map(seeded_draw, seeds, workers=1)
    with local_cluster(2) as cluster:
        p = argparse.ArgumentParser()
        add_executor_args(p)
        a = p.parse_args(["--scheduler", cluster.scheduler_address])
        assert a.scheduler.startswith("tcp://127.0.0.1:")
        with executor_from_args(a) as ex:
            remote = run_map(seeded_draw, seeds, executor=ex)
            where = ex._client.run(lambda: __import__("os").getpid())  # noqa: SLF001
    assert remote == local
    assert len(set(where.values())) == 2  # two real worker processes


def test_no_scheduler_there_is_a_clear_error():
    pytest.importorskip("distributed")
    with pytest.raises(RuntimeError, match="no Dask scheduler at 'tcp://127.0.0.1:9'"):
        with dask_executor("tcp://127.0.0.1:9", timeout=2.0):
            pass
