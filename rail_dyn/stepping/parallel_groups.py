"""A train's groups of trucks run in worker processes: each group is its own simulation (the
track is linear, the site sums the groups), so they are independent; only the order in which
their samples are summed and emitted couples them, and that stays in the parent
(``Passage.stream``). A worker returns a whole group's recorded blocks and its truths; at most
``workers + 1`` groups are in flight, so memory holds a few groups' samples, as one process
does.

Workers are spawned (no fork of a process that may hold DDS or BLAS threads), with one BLAS
thread each; each plans nothing of its own: it is sent the passage's plan once and keeps it,
its modal bases and channel tables for every group it runs.
"""

from __future__ import annotations

import os
from collections import deque
from typing import Iterator, Optional

__all__ = ["group_results"]

_PLAN = None  # the worker's passage (sent once, at its start)


def _init(plan) -> None:
    global _PLAN
    for k in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        os.environ[k] = "1"
    _PLAN = plan


def _run(index: int, keys: Optional[set]) -> list:
    g = _PLAN.groups[index]
    return list(_PLAN.local_run(g, keys=keys))


def group_results(passage, todo: list, keys: Optional[set], workers: int) -> Iterator[list]:
    """The ``local_run`` items (blocks, then its end) of each group in ``todo`` (indices, in
    group order), computed in ``workers`` processes."""
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor
    ctx = mp.get_context("spawn")
    n = len(todo)
    if n == 0:
        return
    pool = ProcessPoolExecutor(max_workers=min(workers, n), mp_context=ctx, initializer=_init,
                               initargs=(passage.plan(),))
    pending: deque = deque()
    nxt = 0
    try:
        for _ in range(n):
            while nxt < n and len(pending) < workers + 1:
                pending.append(pool.submit(_run, todo[nxt], keys))
                nxt += 1
            yield pending.popleft().result()
    finally:  # done, or the consumer stopped (Ctrl-C): do not wait for groups in flight
        pool.shutdown(wait=False, cancel_futures=True)
