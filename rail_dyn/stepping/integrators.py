"""Newmark time integration (average acceleration by default) for M a + C v + K u = F.

One class per storage of the effective matrix: :class:`BandedNewmark` factorises the track's
K_eff = K + a0 M + a1 C once as a banded Cholesky (the track window's matrices do not change
with cutting and merging), :class:`DenseNewmark` inverts the vehicle's 10x10 once. Both update
``(u, v, a)`` in place given the load at the end of the step.

Constants (Bathe, 'Finite element procedures', 9.2.4): a0 = 1/(beta dt^2), a1 = gamma/(beta
dt), a2 = 1/(beta dt), a3 = 1/(2 beta) - 1, a4 = gamma/beta - 1, a5 = dt/2 (gamma/beta - 2).
beta = 1/4, gamma = 1/2 is unconditionally stable and has no numerical damping.
"""

from __future__ import annotations

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp

__all__ = ["NewmarkConstants", "BandedNewmark", "DenseNewmark", "to_upper_banded"]


class NewmarkConstants:
    def __init__(self, dt: float, beta: float = 0.25, gamma: float = 0.5):
        self.dt, self.beta, self.gamma = dt, beta, gamma
        self.a0 = 1 / (beta * dt**2)
        self.a1 = gamma / (beta * dt)
        self.a2 = 1 / (beta * dt)
        self.a3 = 1 / (2 * beta) - 1
        self.a4 = gamma / beta - 1
        self.a5 = dt / 2 * (gamma / beta - 2)
        self.a6 = dt * (1 - gamma)
        self.a7 = dt * gamma


def to_upper_banded(A: sp.spmatrix) -> tuple[np.ndarray, int]:
    """Symmetric sparse matrix -> (ab, half bandwidth) in LAPACK upper banded form."""
    A = sp.coo_matrix(A)
    keep = A.col >= A.row
    r, c, v = A.row[keep], A.col[keep], A.data[keep]
    b = int((c - r).max())
    ab = np.zeros((b + 1, A.shape[0]))
    np.add.at(ab, (b + r - c, c), v)
    return ab, b


class BandedNewmark:
    """Newmark for a large banded symmetric system with constant matrices."""

    def __init__(self, M, C, K, nm: NewmarkConstants):
        self.nm = nm
        self.M = sp.csr_matrix(M)
        self.C = sp.csr_matrix(C)
        self.K = sp.csr_matrix(K)
        ab, self.bandwidth = to_upper_banded(K + nm.a0 * M + nm.a1 * C)
        self.chol = sla.cholesky_banded(ab, lower=False, check_finite=False)

    def initial_acceleration(self, u, v, F):
        """a0 from the equation of motion (M a = F - C v - K u)."""
        import scipy.sparse.linalg as spla
        return spla.spsolve(self.M.tocsc(), F - self.C @ v - self.K @ u)

    def step(self, u, v, a, F):
        nm = self.nm
        rhs = F + self.M @ (nm.a0 * u + nm.a2 * v + nm.a3 * a) \
            + self.C @ (nm.a1 * u + nm.a4 * v + nm.a5 * a)
        u_new = sla.cho_solve_banded((self.chol, False), rhs, check_finite=False)
        a_new = nm.a0 * (u_new - u) - nm.a2 * v - nm.a3 * a
        v += nm.a6 * a + nm.a7 * a_new
        u[:] = u_new
        a[:] = a_new


class DenseNewmark:
    """Newmark for a small dense system (the 10-DOF vehicle)."""

    def __init__(self, M, C, K, nm: NewmarkConstants):
        self.nm = nm
        self.M, self.C, self.K = (np.asarray(x, dtype=float) for x in (M, C, K))
        self.inv = np.linalg.inv(self.K + nm.a0 * self.M + nm.a1 * self.C)

    def step(self, u, v, a, F):
        nm = self.nm
        rhs = F + self.M @ (nm.a0 * u + nm.a2 * v + nm.a3 * a) \
            + self.C @ (nm.a1 * u + nm.a4 * v + nm.a5 * a)
        u_new = self.inv @ rhs
        a_new = nm.a0 * (u_new - u) - nm.a2 * v - nm.a3 * a
        v += nm.a6 * a + nm.a7 * a_new
        u[:] = u_new
        a[:] = a_new
