"""Static equilibrium of the coupled system with the nonlinear contact (Newton's method).

Unknowns: track displacements and the vehicle DOFs (10 a truck). Residual
``R = [K_t u_t - F_c(u);  K_v u_v - W + G^T P(u)]``, Jacobian ``K + sum k_s g g^T`` over the
sub-springs in contact, ``g`` the difference of the wheel and rail interpolation vectors.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .errors import RailDynError
from .system import CoupledSystem

__all__ = ["StaticState", "solve_static"]


@dataclass
class StaticState:
    u_track: np.ndarray
    u_vehicle: np.ndarray
    contact_force: np.ndarray     # (w,) N (4 a truck)
    rail_deflection: np.ndarray   # (w,) m, positive down, under each wheel centre
    wheel_displacement: np.ndarray  # (w,) m, wheel contact points
    overlap: np.ndarray           # (w,) m at the wheel centre line
    iterations: int


def solve_static(system: CoupledSystem, travel: float = 0.0, j0: int | None = None,
                 tol: float = 1e-9, max_iter: int = 50,
                 guess: StaticState | None = None) -> StaticState:
    """The static state after ``travel`` in the window at ``j0``; Newton's method from
    ``guess`` (a nearby state: fewer iterations) or from the vehicle on rigid springs."""
    j0 = system.j0_start if j0 is None else j0
    nt = system.layout.n_dof
    veh = system.vehicle
    Kt = system.track.K
    G = veh.contact  # (w, 10 k)
    P0 = system.static_load
    d_static = np.broadcast_to(system.contact.static_overlap, system.static_loads.shape)
    k_lin = 1.5 * system.static_loads / d_static  # per wheel
    # start: vehicle on rigid springs k_lin, track at rest -> every wheel overlaps
    if guess is None:
        u_v = np.linalg.solve(veh.K + (G.T * k_lin) @ G, veh.gravity)
        u_t = np.zeros(nt)
    else:
        u_v, u_t = guess.u_vehicle.copy(), guess.u_track.copy()
    k_s = np.broadcast_to(system.contact.k_spring, (G.shape[0],))
    for it in range(1, max_iter + 1):
        cs = system.contact_at(travel, u_v, u_t, j0)
        r_t = Kt @ u_t - cs.rail_load(nt)
        r_v = veh.K @ u_v - veh.gravity + G.T @ cs.force
        res = np.concatenate([r_t, r_v])
        # Jacobian: the sub-springs in contact couple wheel point and rail DOFs, k g g^T with
        # g = [-alpha at the rail DOFs, G_i]; summed block by block (track-track a sub-spring,
        # the vehicle's rows once a wheel: they are the same for all its sub-springs)
        rows, cols, vals = [], [], []
        for i in range(G.shape[0]):
            act = cs.active[i]
            m = int(np.count_nonzero(act))
            gv = np.flatnonzero(G[i])
            if not m:
                # a wheel off the rail leaves its wheelset's DOFs without stiffness: the step
                # is singular (an out-of-round wheel lifted in the start's guess, a wheel over
                # a long flat). A secant spring on its vehicle rows, its static load over the
                # gap at its centre plus the static overlap, makes the step bring it down to
                # about its static overlap (a modified Newton step; at convergence every
                # wheel is in contact and the Jacobian is the exact one)
                gap = max(0.0, -float(cs.overlap_centre[i]))
                k_sec = system.static_loads[i] / (gap + d_static[i])
                rows.append(np.repeat(nt + gv, gv.size))
                cols.append(np.tile(nt + gv, gv.size))
                vals.append((k_sec * np.outer(G[i, gv], G[i, gv])).ravel())
                continue
            dofs, al = cs.point_view(i, act)  # (m, 8) each
            k = k_s[i]
            rows.append(np.repeat(dofs, 8, axis=1).ravel())
            cols.append(np.tile(dofs, (1, 8)).ravel())
            vals.append((k * al[:, :, None] * al[:, None, :]).ravel())
            t = np.bincount(dofs.ravel(), weights=al.ravel(), minlength=nt)
            td = np.flatnonzero(t)
            tv = (-k * np.outer(t[td], G[i, gv])).ravel()
            r, c = np.repeat(td, gv.size), np.tile(nt + gv, td.size)
            rows += [r, c]
            cols += [c, r]
            vals += [tv, tv]
            rows.append(np.repeat(nt + gv, gv.size))
            cols.append(np.tile(nt + gv, gv.size))
            vals.append((k * m * np.outer(G[i, gv], G[i, gv])).ravel())
        J = sp.bmat([[Kt, None], [None, sp.csr_matrix(veh.K)]]).tocsr()
        if rows:
            J = J + sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows),
                                                          np.concatenate(cols))),
                                  shape=J.shape).tocsr()
        du = spla.spsolve(J.tocsc(), -res)
        step = 1.0
        u_t_new, u_v_new = u_t + du[:nt], u_v + du[nt:]
        # damp a step that would lift a wheel off completely (force -> 0, Jacobian singular)
        while step > 1e-3:
            f_try = system.contact_at(travel, u_v_new, u_t_new, j0).force
            if np.all(f_try > 0) or not np.all(cs.force > 0):
                break
            step *= 0.5
            u_t_new, u_v_new = u_t + step * du[:nt], u_v + step * du[nt:]
        u_t, u_v = u_t_new, u_v_new
        if np.abs(du).max() * step < tol * max(1e-3, np.abs(u_v).max()) \
                and np.abs(res).max() < 1e-6 * P0:
            break
    else:
        raise RailDynError(f"static equilibrium did not converge in {max_iter} Newton "
                           f"iterations (residual {np.abs(res).max():.3g} N)")
    cs = system.contact_at(travel, u_v, u_t, j0)
    dofs, al = cs.centre_view(system.contact.centre)
    rail_def = np.einsum("wk,wk->w", al, u_t[dofs])
    return StaticState(u_track=u_t, u_vehicle=u_v, contact_force=cs.force,
                       rail_deflection=rail_def, wheel_displacement=G @ u_v,
                       overlap=cs.overlap_centre, iterations=it)
