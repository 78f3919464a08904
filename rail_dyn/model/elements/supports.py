"""Massless supports: rail pad (rail to rail seat) and ballast (sleeper to rigid subgrade).

The distributed pad is the foundation term of eqs. 5 and 7 (``k_f``, ``c_r`` per unit length)
with its other end on the rail seat: the seat moves as ``w + (x - x_s) psi``, ``w`` the seat's
vertical DOF and ``psi`` the sleeper's rigid rotation in the longitudinal-vertical plane at that
seat. The energy 1/2 int k_f (u - w - (x - x_s) psi)^2 dx gives one 10x10 matrix over
``[8 rail element DOFs, w, psi]``.
"""

from __future__ import annotations

import numpy as np

from .timoshenko_rail import GAUSS4, alpha

__all__ = ["distributed_pad", "point_pad"]


def distributed_pad(h, x_a, x_b, x_s, per_length):
    """10x10 pad matrix of a rail element for the pad covering local x in [x_a, x_b].

    ``h`` element length, ``x_s`` the sleeper's local position, ``per_length`` the pad's
    stiffness (or damping) per metre of rail. Used for both K (k_f) and C (c_r).
    """
    if x_b <= x_a:
        return np.zeros((10, 10))
    gx, gw = GAUSS4
    x = 0.5 * (x_a + x_b) + 0.5 * (x_b - x_a) * gx
    w = 0.5 * (x_b - x_a) * gw
    a, _ = alpha(2 * x / h - 1, h)
    n = np.vstack([a, -np.ones_like(x), -(x - x_s)])
    return per_length * (n * w) @ n.T


def point_pad(h, x_s, value):
    """10x10 matrix of a point pad at local x_s of a rail element (no psi coupling)."""
    a, _ = alpha(np.array([2 * x_s / h - 1]), h)
    n = np.concatenate([a[:, 0], [-1.0, 0.0]])
    return value * np.outer(n, n)
