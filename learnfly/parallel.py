"""Monte Carlo as a map of one pure function over independent runs (docs/architecture.md).

Any ``concurrent.futures.Executor`` works. By default a process pool on this machine, or a
plain loop when ``workers == 1``; on a cluster, Dask distributed
(``distributed.Client(address).get_executor()``, the optional extra ``learnfly[cluster]``).
A study offers the choice on its command line with :func:`add_executor_args` and
:func:`executor_from_args`::

    p = argparse.ArgumentParser(); add_executor_args(p); a = p.parse_args()
    with executor_from_args(a) as ex:
        results = run_map(fn, items, workers=a.workers, executor=ex)

The results do not depend on where they were computed: every item carries its own seed.
"""

from __future__ import annotations

import argparse
import os
from collections.abc import Callable, Iterable, Iterator
from concurrent.futures import Executor, ProcessPoolExecutor
from contextlib import contextmanager
from typing import Any, TypeVar

T = TypeVar("T")


def run_map(
    fn: Callable[..., T],
    items: Iterable[Any],
    *,
    workers: int | None = None,
    executor: Executor | None = None,
    chunksize: int = 1,
) -> list[T]:
    """Return ``[fn(item) for item in items]``, computed in parallel.

    ``workers=None`` uses every core; ``workers=1`` runs in this process (easy to debug and
    what tests use). ``fn`` must be picklable (a module-level function). With ``executor``
    (a process pool, a Dask executor, ...) the map runs there and ``workers`` is ignored.
    """
    items = list(items)
    if executor is not None:
        return list(executor.map(fn, items, chunksize=chunksize))
    workers = workers or os.cpu_count() or 1
    if workers == 1 or len(items) <= 1:
        return [fn(item) for item in items]
    with ProcessPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(fn, items, chunksize=chunksize))


@contextmanager
def dask_executor(scheduler: str, timeout: float = 30.0) -> Iterator[Executor]:
    """A ``concurrent.futures`` executor on the Dask cluster whose scheduler listens at
    ``scheduler`` (e.g. ``tcp://127.0.0.1:8786``); the client is closed on leaving."""
    try:
        from distributed import Client
    except ImportError as exc:  # the optional extra is not installed
        raise RuntimeError("--scheduler needs Dask distributed: pip install "
                           "'learnfly[cluster]'") from exc
    try:
        client = Client(scheduler, timeout=timeout, set_as_default=False)
    except OSError as exc:
        raise RuntimeError(f"no Dask scheduler at {scheduler!r} within {timeout:g} s: {exc}"
                           ) from exc
    try:
        yield client.get_executor()
    finally:
        client.close()


def add_executor_args(p: argparse.ArgumentParser, workers: int | None = None) -> None:
    """``--workers N`` (local processes) and ``--scheduler ADDRESS`` (a Dask cluster)."""
    default = "all cores" if workers is None else str(workers)
    p.add_argument("--workers", type=int, default=workers,
                   help=f"local worker processes (default: {default}; 1 runs in-process)")
    p.add_argument("--scheduler", default=None, metavar="ADDRESS",
                   help="run the map on the Dask cluster at ADDRESS, e.g. "
                        "tcp://127.0.0.1:8786 (needs learnfly[cluster]); --workers is then "
                        "ignored")


@contextmanager
def executor_from_args(a: argparse.Namespace) -> Iterator[Executor | None]:
    """The executor :func:`add_executor_args` asked for (None: local, see ``--workers``)."""
    if getattr(a, "scheduler", None):
        with dask_executor(a.scheduler) as ex:
            yield ex
    else:
        yield None
