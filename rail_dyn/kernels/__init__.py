"""Stepping kernels: the reference NumPy/SciPy step lives in ``simulation.py``; ``compiled``
is the same algorithm (same equations, same order of operations up to round-off) in one
numba-compiled loop, used where numba imports (``integrator.kernel: auto``)."""

import importlib.util

__all__ = ["have_numba"]


def have_numba() -> bool:
    return importlib.util.find_spec("numba") is not None
