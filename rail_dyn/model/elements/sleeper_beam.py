"""Euler-Bernoulli sleeper element in the vertical/cross-track plane (paper section 2.2).

Node DOFs: vertical displacement ``w`` (positive down) and bending angle ``theta``.
Standard cubic Hermite element: exact stiffness and consistent mass.
"""

from __future__ import annotations

import numpy as np

__all__ = ["stiffness", "mass"]


def stiffness(L, EI):
    """4x4 bending stiffness of an element of length L."""
    return EI / L**3 * np.array([[12, 6 * L, -12, 6 * L],
                                 [6 * L, 4 * L**2, -6 * L, 2 * L**2],
                                 [-12, -6 * L, 12, -6 * L],
                                 [6 * L, 2 * L**2, -6 * L, 4 * L**2]])


def mass(L, m_per_length):
    """4x4 consistent mass of an element of length L."""
    return m_per_length * L / 420 * np.array([[156, 22 * L, 54, -13 * L],
                                              [22 * L, 4 * L**2, 13 * L, -3 * L**2],
                                              [54, 13 * L, 156, -22 * L],
                                              [-13 * L, -3 * L**2, -22 * L, 4 * L**2]])
