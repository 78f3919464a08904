"""Element matrices against closed forms (rigid-body modes, mass, cantilever deflection)."""

import numpy as np
import pytest

from rail_dyn.model.elements import sleeper_beam, supports, timoshenko_rail as tr

E, G, A, I, T, RHO = 207e9, 207e9 / 2.6, 85.9e-4, 3.95e-5, 0.34, 7850.0


def test_rail_element_rigid_body_modes_have_no_energy():
    h = 0.15
    K = tr.stiffness(h, E, G, A, I, T)
    # translation: u = 1; rotation about node n: u = x, Phi = 1, du/dx = 1
    trans = np.array([1, 0, 0, 0, 1, 0, 0, 0.0])
    rot = np.array([0, 1, 1, 0, h, 1, 1, 0.0])
    for mode in (trans, rot):
        assert np.abs(K @ mode).max() < 1e-6 * np.abs(K).max()
    assert np.allclose(K, K.T)
    assert np.linalg.eigvalsh(K).min() > -1e-6 * np.abs(K).max()


def test_rail_element_mass_is_rho_a_h():
    h = 0.15
    M = tr.mass(h, RHO, A, I)
    ones = np.array([1, 0, 0, 0, 1, 0, 0, 0.0])
    assert ones @ M @ ones == pytest.approx(RHO * A * h, rel=1e-12)


def test_timoshenko_cantilever_tip_deflection():
    """Cantilever with tip load: PL^3/(3EI) + PL/(T G A) (bending + shear), 8 elements."""
    n, L, P = 8, 1.2, 1e4
    h = L / n
    K = np.zeros((4 * (n + 1), 4 * (n + 1)))
    ke = tr.stiffness(h, E, G, A, I, T)
    for e in range(n):
        K[4 * e:4 * e + 8, 4 * e:4 * e + 8] += ke
    free = np.arange(4, 4 * (n + 1))  # clamp u, Phi, du/dx, dPhi/dx at the root
    keep = [i for i in free]
    f = np.zeros(4 * (n + 1))
    f[4 * n] = P
    # clamped root: u = Phi = 0 and du/dx = 0 is over-constrained for Timoshenko; clamp u, Phi
    fixed = [0, 1]
    keep = [i for i in range(4 * (n + 1)) if i not in fixed]
    u = np.linalg.solve(K[np.ix_(keep, keep)], f[keep])
    tip = u[keep.index(4 * n)]
    ref = P * L**3 / (3 * E * I) + P * L / (T * G * A)
    assert tip == pytest.approx(ref, rel=2e-3)


def test_sleeper_element_cantilever_is_exact():
    L, EI, P = 0.4, 1.3e6, 1e3
    K = sleeper_beam.stiffness(L, EI)
    u = np.linalg.solve(K[2:, 2:], np.array([P, 0.0]))
    assert u[0] == pytest.approx(P * L**3 / (3 * EI), rel=1e-12)
    M = sleeper_beam.mass(L, 76.0)
    assert np.array([1, 0, 1, 0]) @ M @ np.array([1, 0, 1, 0]) == pytest.approx(76.0 * L)


def test_pad_energy_is_zero_when_rail_follows_seat():
    """A rail moving with the seat (u = w + x psi) compresses no pad."""
    h, xs, w, psi = 0.15, 0.15, 1e-3, 2e-3
    Kp = supports.distributed_pad(h, 0.04, 0.15, xs, 1e9)
    # rail element DOFs for u(x) = w + (x - xs) psi: u_n, Phi_n, u'_n, Phi'_n ...
    rail = np.array([w - xs * psi, 0, psi, 0, w + (h - xs) * psi, 0, psi, 0])
    q = np.concatenate([rail, [w, psi]])
    assert np.abs(Kp @ q).max() < 1e-9 * 1e9
    # and the total stiffness of a uniform rail displacement is k_f x length
    q = np.concatenate([[1, 0, 0, 0, 1, 0, 0, 0], [0, 0]])
    assert q @ Kp @ q == pytest.approx(1e9 * 0.11, rel=1e-12)
