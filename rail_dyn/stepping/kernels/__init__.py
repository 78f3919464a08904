"""Stepping kernels (numba). The reference NumPy/SciPy step lives in ``simulation.py``;
``compiled`` is the same algorithm (same equations, same order of operations up to round-off)
in one numba loop; ``modal_block`` (the default under ``integrator.kernel: auto``) and
``modal`` step the track in modal coordinates (``modal_track.py``), in blocks of steps and
step by step; ``common`` holds the contact and vehicle pieces they share."""

from ...model.params import have_numba

__all__ = ["have_numba"]
