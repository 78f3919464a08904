"""Two-node Timoshenko rail element with four DOFs a node (paper eqs. 2-8, Fig. 3).

Node DOFs, in the order of eq. 2: ``u`` (vertical displacement, positive down), ``Phi``
(cross-section rotation), ``du/dx`` and ``dPhi/dx``. ``u`` and ``Phi`` are interpolated
independently by the Hermite cubics of eq. 4 on xi in [-1, 1]; the integrals of eqs. 5-8 are
evaluated with 4-point Gauss quadrature, exact for these polynomial degrees.
"""

from __future__ import annotations

import numpy as np

__all__ = ["GAUSS4", "hermite", "alpha", "beta", "stiffness", "mass", "rail_point_vector"]

_g = np.sqrt(3 / 7 + 2 / 7 * np.sqrt(6 / 5))
_s = np.sqrt(3 / 7 - 2 / 7 * np.sqrt(6 / 5))
#: 4-point Gauss-Legendre rule on [-1, 1]: points, weights.
GAUSS4 = (np.array([-_g, -_s, _s, _g]),
          np.array([(18 - np.sqrt(30)) / 36, (18 + np.sqrt(30)) / 36,
                    (18 + np.sqrt(30)) / 36, (18 - np.sqrt(30)) / 36]))


def hermite(xi, h):
    """Hermite cubics of eq. 4 and their xi-derivatives: arrays (4, npts).

    Rows: value at node n, slope at node n, value at node n+1, slope at node n+1
    (the slope rows carry the factor h/2 that maps d/dxi to d/dx).
    """
    xi = np.asarray(xi, dtype=float)
    n = np.stack([(2 - 3 * xi + xi**3) / 4,
                  h * (1 - xi) * (1 - xi**2) / 8,
                  (2 + 3 * xi - xi**3) / 4,
                  -h * (1 + xi) * (1 - xi**2) / 8])
    dn = np.stack([(-3 + 3 * xi**2) / 4,
                   h * (-1 - 2 * xi + 3 * xi**2) / 8,
                   (3 - 3 * xi**2) / 4,
                   -h * (1 - 2 * xi - 3 * xi**2) / 8])
    return n, dn


def alpha(xi, h):
    """alpha_i of eq. 4 (interpolates u), shape (8, npts), and d alpha / d xi."""
    n, dn = hermite(xi, h)
    a = np.zeros((8,) + n.shape[1:])
    da = np.zeros_like(a)
    a[[0, 2, 4, 6]] = n
    da[[0, 2, 4, 6]] = dn
    return a, da


def beta(xi, h):
    """beta_i of eq. 4 (interpolates Phi), shape (8, npts), and d beta / d xi."""
    n, dn = hermite(xi, h)
    b = np.zeros((8,) + n.shape[1:])
    db = np.zeros_like(b)
    b[[1, 3, 5, 7]] = n
    db[[1, 3, 5, 7]] = dn
    return b, db


def stiffness(h, E, G, A, I, T):
    """Element stiffness of eq. 5 without the foundation term (added by the pad element)."""
    xi, w = GAUSS4
    a, da = alpha(xi, h)
    b, db = beta(xi, h)
    shear = (4 / h**2) * (da * w) @ da.T + (b * w) @ b.T \
        - (2 / h) * (b * w) @ da.T - (2 / h) * (da * w) @ b.T
    return T * G * A * h / 2 * shear + 2 * E * I / h * (db * w) @ db.T


def mass(h, rho, A, I):
    """Consistent mass of eq. 6: translational rho A and rotary rho I inertia."""
    xi, w = GAUSS4
    a, _ = alpha(xi, h)
    b, _ = beta(xi, h)
    return rho * h / 2 * (A * (a * w) @ a.T + I * (b * w) @ b.T)


def rail_point_vector(xi, h):
    """Eq. 8 for point loads: the element force vector of a unit load at xi is alpha(xi)."""
    a, _ = alpha(np.atleast_1d(xi), h)
    return a
