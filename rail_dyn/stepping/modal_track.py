"""The track window in complex modal coordinates: the state of the ``modal`` stepping kernel.

The track is linear and time-invariant between cuts (the window's M, C, K never change), and
the contact loads it at a few DOFs. So instead of a banded solve of all n DOFs a step:

1. undamped modes of (K, M), M-normalised; keep those up to ``cutoff_hz`` (all by default);
2. Galerkin-project C (non-proportional: pads and ballast) and diagonalise the kept first-order
   system [q, q']' = [[0, I], [-Omega^2, -C_q]] [q, q'] + [0, Phi^T F]. It is a symmetric
   quadratic eigenproblem, so left and right eigenvectors coincide: with x_k scaled so that
   x_k^T (2 s_k I + C_q) x_k = 1, eta_k' = s_k eta_k + x_k^T Phi^T F and q = sum_k x_k eta_k.
   ``P = Phi X`` (n x modes) is then both the output and the input map of a DOF;
3. Newmark average acceleration is the trapezoidal rule on (u, v) (Newmark 1959; Bathe 9.2.4),
   and the trapezoidal rule commutes with the diagonalisation: per mode
   eta <- lam eta + mu (b_n + b_n+1), lam = (1 + s dt/2) / (1 - s dt/2), mu = dt/2 / (1 - s dt/2).
   With all modes kept this is the reference path's step exactly (up to round-off);
4. truncated modes are replaced by their static response (residual flexibility,
   R = K^-1 - Phi_N Omega_N^-2 Phi_N^T) on the DOFs the wheels can load.

Complex modes come in conjugate pairs; one of each is kept with weight 2 (u = sum w Re(P eta)),
real (overdamped) modes with weight 1. Pure NumPy/SciPy; the per-step loop is in
``kernels/modal.py``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Optional

import numpy as np
import scipy.linalg as sla
import scipy.sparse as sp
import scipy.sparse.linalg as spla

__all__ = ["ModalBasis", "modal_basis", "DiscreteModal"]


@dataclass
class _Family:
    """Modes of one invariant subspace u = T y (all DOFs, or the symmetric or antisymmetric
    half of a left/right mirror-symmetric track)."""
    T: sp.csr_matrix      # (n, n_f) orthonormal columns
    Phi: np.ndarray       # (n_f, N) undamped modes kept, M_f-normalised
    Xt: np.ndarray        # (N, m) complex: scaled eigenvectors in the undamped basis
    Cq: np.ndarray        # (N, N) Phi^T C_f Phi
    s: np.ndarray         # (m,) eigenvalues kept (one of each conjugate pair)
    real: np.ndarray      # (m,) bool: a real (overdamped) mode
    w2: np.ndarray        # (N,) undamped omega^2 kept
    M: sp.csr_matrix
    Q: np.ndarray         # (n_f, m) complex: Phi Xt, the family's P in its own coordinates

    def to_modal(self, u, v):
        """eta = X^T (C_q q + q') + s X^T q, (q, q') = Phi^T M_f T^T (u, v): one pass over
        each dense matrix (two columns)."""
        qq = self.Phi.T @ (self.M @ (self.T.T @ np.stack([u, v], 1)))
        x = self.Xt.T @ np.stack([self.Cq @ qq[:, 0] + qq[:, 1], qq[:, 0]], 1)
        return x[:, 0] + self.s * x[:, 1]


@dataclass
class ModalBasis:
    """P (n x m complex: u = sum_k w_k Re(P[:, k] eta_k), b = P^T F) is held per family as
    T_f Q_f (with the mirror halves each DOF's row is a row of one Q_f, +-1/sqrt 2): rows
    are built on demand (``rows``), the whole state in one pass (``physical``)."""
    s: np.ndarray         # (m,) complex eigenvalues kept (one of each conjugate pair), 1/s
    weight: np.ndarray    # (m,) 2 for a conjugate pair, 1 for a real mode
    families: list
    n_sym: Optional[int]  # mirror-symmetric track: modes [0, n_sym) symmetric, rest antisym.
    zone: np.ndarray      # DOFs with residual flexibility (where the wheels load the rail)
    R: Optional[np.ndarray]  # (n, len(zone)) residual flexibility columns, None if all kept
    n_undamped: int
    cutoff_hz: Optional[float]

    @property
    def n_modes(self) -> int:
        return self.s.size

    def rows(self, dofs: np.ndarray) -> np.ndarray:
        """P[dofs] (len(dofs), m)."""
        dofs = np.asarray(dofs, dtype=np.int64)
        return np.hstack([(f.T[dofs] @ f.Q) for f in self.families])

    @property
    def P(self) -> np.ndarray:
        """The whole (n, m) P (tests and small windows; the kernels use ``rows``)."""
        return self.rows(np.arange(self.families[0].T.shape[0]))

    def physical(self, eta: np.ndarray, cols: np.ndarray) -> np.ndarray:
        """Re(P (cols * eta)) for each column of ``cols`` (m, c): (n, c), one pass over Q."""
        out, k0 = 0.0, 0
        for f in self.families:
            k1 = k0 + f.s.size
            out = out + f.T @ (f.Q @ (cols[k0:k1] * eta[k0:k1, None])).real
            k0 = k1
        return out

    # ---- physical <-> modal (used at cuts, at the start and for outputs)
    def to_modal(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """eta of the track state (u, v) projected on the kept modes (eta = X^T A_s y)."""
        return np.concatenate([f.to_modal(u, v) for f in self.families])

    def input(self, dofs: np.ndarray, values: np.ndarray) -> np.ndarray:
        """Modal input b = P^T F of loads at ``dofs``."""
        return values @ self.rows(dofs) if len(dofs) else np.zeros(self.n_modes, complex)


def mirror_subspaces(M, C, K, perm, sign, rtol: float = 1e-12):
    """(T_sym, T_anti) if M, C and K are invariant under the mirror (perm, sign), else None."""
    n = M.shape[0]
    S = sp.csr_matrix((sign, (perm, np.arange(n))), shape=(n, n))
    for A in (M, C, K):
        D = S.T @ A @ S - A
        if D.nnz and abs(D).max() > rtol * abs(A).max():
            return None
    d = np.arange(n)
    pair = d < perm
    self_sym = (perm == d) & (sign > 0)
    self_anti = (perm == d) & (sign < 0)
    r2 = 1 / np.sqrt(2)

    def basis(sgn, selfs):
        pd = d[pair]
        cols_p = np.arange(pd.size)
        cols_s = pd.size + np.arange(np.count_nonzero(selfs))
        rows = np.concatenate([pd, perm[pd], d[selfs]])
        cols = np.concatenate([cols_p, cols_p, cols_s])
        vals = np.concatenate([np.full(pd.size, r2), sgn * sign[pd] * r2,
                               np.ones(cols_s.size)])
        return sp.csr_matrix((vals, (rows, cols)), shape=(n, pd.size + cols_s.size))
    return basis(1.0, self_sym), basis(-1.0, self_anti)


def _family(T, M, C, K, cutoff_hz) -> _Family:
    Mf, Cf, Kf = (sp.csr_matrix(T.T @ A @ T) for A in (M, C, K))
    w2, Phi = sla.eigh(Kf.toarray(), Mf.toarray(), check_finite=False)
    if cutoff_hz is not None:
        keep = w2 <= (2 * np.pi * cutoff_hz) ** 2
        Phi, w2 = Phi[:, keep], w2[keep]
    N = w2.size
    Cq = Phi.T @ (Cf @ Phi)
    Cq = 0.5 * (Cq + Cq.T)
    A = np.block([[np.zeros((N, N)), np.eye(N)], [-np.diag(w2), -Cq]])
    s_all, V = sla.eig(A, check_finite=False)
    X = V[:N]
    # one of each conjugate pair (Im s > 0) and every real mode
    tol = 1e-9 * np.abs(s_all)
    real = np.abs(s_all.imag) <= tol
    pick = (s_all.imag > tol) | real
    if 2 * np.count_nonzero(pick & ~real) + np.count_nonzero(real) != 2 * N:
        raise RuntimeError("modal basis: eigenvalues do not pair up; the track's damping "
                           "makes a defective eigenproblem")
    s, X, real = s_all[pick], X[:, pick], real[pick]
    X[:, real] = X[:, real].real
    s[real] = s[real].real
    Xt = _normalise(X, s, Cq)
    return _Family(T=sp.csr_matrix(T), Phi=Phi, Xt=Xt, Cq=Cq, s=s, real=real, w2=w2, M=Mf,
                   Q=Phi @ Xt)


def _normalise(X, s, Cq, rtol: float = 1e-8):
    """Scale eigenvectors to x^T (2 s I + C_q) x = 1. Eigenvalues repeated to ``rtol`` (the
    window's two ends carry identical local modes) get eigenvectors that the solver need not
    make orthogonal in x_j^T (C_q + (s_j + s_k) I) x_k: such a cluster is re-diagonalised
    with a complex-orthogonal basis (Gram matrix G = U D U^T, U^T U = I) first."""
    X = X.copy()
    order = np.argsort(s.real, kind="stable")
    i = 0
    while i < order.size:
        j = i + 1
        while j < order.size and abs(s[order[j]] - s[order[i]]) <= rtol * abs(s[order[i]]):
            j += 1
        if j - i > 1:
            c = order[i:j]
            Xc = X[:, c]
            G = Xc.T @ (Cq @ Xc + 2 * s[c].mean() * Xc)
            _, U = np.linalg.eig(0.5 * (G + G.T))
            U = U / np.sqrt(np.einsum("ik,ik->k", U, U))
            X[:, c] = Xc @ U
        i = j
    norm = np.einsum("ik,ik->k", X, 2 * s * X + Cq @ X)
    return X / np.sqrt(norm)


def modal_basis(M, C, K, cutoff_hz: Optional[float] = None,
                zone: Optional[np.ndarray] = None, mirror=None) -> ModalBasis:
    """Decompose the track window (dense eigensolvers: O(n^3) once per window size). With
    ``mirror = (perm, sign)`` of a left/right symmetric track, the symmetric and antisymmetric
    halves are decomposed separately (a quarter of the work; exact mode symmetry, which the
    kernel uses to read both rails from one rail's rows)."""
    M, C, K = (sp.csr_matrix(x) for x in (M, C, K))
    n = M.shape[0]
    halves = mirror_subspaces(M, C, K, *mirror) if mirror is not None else None
    Ts = list(halves) if halves is not None else [sp.identity(n, format="csr")]
    fams = [_family(T, M, C, K, cutoff_hz) for T in Ts]
    s = np.concatenate([f.s for f in fams])
    weight = np.concatenate([np.where(f.real, 1.0, 2.0) for f in fams])
    zone = np.arange(n) if zone is None else np.unique(np.asarray(zone, dtype=np.int64))
    N = sum(f.w2.size for f in fams)
    R = None
    if cutoff_hz is not None and N < n:
        E = np.zeros((n, zone.size))
        E[zone, np.arange(zone.size)] = 1.0
        R = spla.splu(K.tocsc()).solve(E)
        for f in fams:
            TPhi = f.T @ f.Phi
            R -= TPhi @ (TPhi[zone].T / f.w2[:, None])
    return ModalBasis(s=s, weight=weight, families=fams,
                      n_sym=fams[0].s.size if halves is not None else None, zone=zone, R=R,
                      n_undamped=N, cutoff_hz=cutoff_hz)


@dataclass
class DiscreteModal:
    """Per-mode coefficients of one time step dt (Newmark average acceleration = trapezoid)."""
    lam: np.ndarray     # eta_n+1 = lam eta_n + mu (b_n + b_n+1)
    mu: np.ndarray
    pred: np.ndarray    # predicted u_n+1 = u + dt v + dt^2/2 a: sum w Re(P (pred eta + rb b))
    pred_b: np.ndarray

    @classmethod
    def of(cls, basis: ModalBasis, dt: float, predict: bool = True) -> "DiscreteModal":
        s, w = basis.s, basis.weight
        den = 1 - 0.5 * dt * s
        if predict:
            pred = w * (1 + dt * s + 0.5 * (dt * s) ** 2)
            pred_b = w * 0.5 * dt * dt * s
        else:
            pred, pred_b = w.astype(complex), np.zeros_like(s)
        return cls(lam=(1 + 0.5 * dt * s) / den, mu=0.5 * dt / den, pred=pred, pred_b=pred_b)
