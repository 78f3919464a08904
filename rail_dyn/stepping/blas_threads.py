"""BLAS held to one thread while the kernels step.

The modal kernel's block products are small (tens of rows by a few thousand modes): OpenBLAS
threads only add their start-up and synchronisation to them. Measured on this 2-core
machine, `rail-dyn run unit_train_100` with the default BLAS threads ran at 195 % CPU for
12:23 wall, with one thread here 4:49 (docs/performance.md). OpenBLAS's blocking, so the
products' round-off, also depends on its threads (1e-10 of a peak after a 7 m run at 1
against 2 threads): with one thread a run's numbers do not depend on the machine's core
count or the process's environment. threadpoolctl sets it where installed (a dependency);
without it BLAS keeps the process's setting.
"""

from __future__ import annotations

import contextlib

__all__ = ["one_blas_thread"]

_CONTROLLER = []  # the threadpoolctl controller, found once (it scans the loaded libraries)


def one_blas_thread():
    """A context in which BLAS runs on one thread (a no-op without threadpoolctl)."""
    if not _CONTROLLER:
        try:
            from threadpoolctl import ThreadpoolController
        except ImportError:
            _CONTROLLER.append(None)
        else:
            _CONTROLLER.append(ThreadpoolController())
    ctl = _CONTROLLER[0]
    if ctl is None:
        return contextlib.nullcontext()
    return ctl.limit(limits=1, user_api="blas")
