"""Monte Carlo as a map of one pure function over independent runs (docs/architecture.md).

Any ``concurrent.futures.Executor`` works; on a cluster, Dask's
(``distributed.Client(...).get_executor()``). By default a process pool on this machine, or a
plain loop when ``workers == 1``.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from concurrent.futures import Executor, ProcessPoolExecutor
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
    what tests use). ``fn`` must be picklable (a module-level function).
    """
    items = list(items)
    if executor is not None:
        return list(executor.map(fn, items, chunksize=chunksize))
    workers = workers or os.cpu_count() or 1
    if workers == 1 or len(items) <= 1:
        return [fn(item) for item in items]
    with ProcessPoolExecutor(max_workers=workers) as pool:
        return list(pool.map(fn, items, chunksize=chunksize))
