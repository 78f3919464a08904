"""The ``modal`` stepping kernel: the track in complex modal coordinates (``modal_track.py``),
the contact and the vehicle as in the reference step, many steps in one numba loop.

Per step: the predicted rail displacement at the u-DOFs of the elements under each wheel is
sum_k Re(P[d, k] c_k) with c = pred * eta + pred_b * b_n (the Newmark predictor in modal form)
plus the residual static response to the last loads; the contact gives the new loads F_n+1 on
those DOFs, b_n+1 = P^T F_n+1, and every mode steps by eta <- lam eta + mu (b_n + b_n+1). The
work is a few dot products and one update over the modes: no solve, no sequential recursion,
so it vectorises. ``P`` holds only the rows of the DOFs the wheels can load (``zone``).

``modal_block.py`` is the same recursion in blocks of steps (the default); this one is kept
for tracks whose block tables would be too large (a long fixed track) and as its check.
"""

import numpy as np
from numba import njit

from .common import (first_element, predicted_wheel, record_forces, record_modal,
                     record_row, vehicle_step, wheel_contact)


@njit(cache=True, fastmath=True)
def _dots6(Pr, Pi, z, cr, ci, k0, k1, out):
    """out[j] = sum_{k0 <= k < k1} Re(P[z_j, k] c_k) for the 6 rows z (one pass)."""
    z0, z1, z2, z3, z4, z5 = z[0], z[1], z[2], z[3], z[4], z[5]
    p0 = p1 = p2 = p3 = p4 = p5 = 0.0
    for k in range(k0, k1):
        x, y = cr[k], ci[k]
        p0 += Pr[z0, k] * x - Pi[z0, k] * y
        p1 += Pr[z1, k] * x - Pi[z1, k] * y
        p2 += Pr[z2, k] * x - Pi[z2, k] * y
        p3 += Pr[z3, k] * x - Pi[z3, k] * y
        p4 += Pr[z4, k] * x - Pi[z4, k] * y
        p5 += Pr[z5, k] * x - Pi[z5, k] * y
    out[0], out[1], out[2], out[3], out[4], out[5] = p0, p1, p2, p3, p4, p5


@njit(cache=True, fastmath=True)
def _axpy6(Pr, Pi, z, q, k0, k1, nr, ni):
    """n_k += sum_j q_j P[z_j, k] for k0 <= k < k1 (one pass)."""
    z0, z1, z2, z3, z4, z5 = z[0], z[1], z[2], z[3], z[4], z[5]
    q0, q1, q2, q3, q4, q5 = q[0], q[1], q[2], q[3], q[4], q[5]
    for k in range(k0, k1):
        nr[k] += q0 * Pr[z0, k] + q1 * Pr[z1, k] + q2 * Pr[z2, k] + q3 * Pr[z3, k] \
            + q4 * Pr[z4, k] + q5 * Pr[z5, k]
        ni[k] += q0 * Pi[z0, k] + q1 * Pi[z1, k] + q2 * Pi[z2, k] + q3 * Pi[z3, k] \
            + q4 * Pi[z4, k] + q5 * Pi[z5, k]


@njit(cache=True, fastmath=True)
def _six_dofs(elem_u, r, e, dof6):
    """The 3 nodes' u-DOFs (6) of rail elements e and e + 1 (their middle node shared)."""
    for jj in range(4):
        dof6[jj] = elem_u[r, e, jj]
    dof6[4] = elem_u[r, e + 1, 2]
    dof6[5] = elem_u[r, e + 1, 3]


@njit(cache=True, fastmath=True)
def _six_loads(loads, q):
    """Consistent loads of the two elements on their 6 DOFs."""
    q[0], q[1] = loads[0, 0], loads[0, 1]
    q[2], q[3] = loads[0, 2] + loads[1, 0], loads[0, 3] + loads[1, 1]
    q[4], q[5] = loads[1, 2], loads[1, 3]


@njit(cache=True, fastmath=True)
def _update(er, ei, br, bi, nr, ni, lam_r, lam_i, mu_r, mu_i, pred_r, pred_i, predb_r, predb_i,
            cr, ci, advance):
    """advance: eta <- lam eta + mu (b_n + b_n+1), b_n <- b_n+1 (held in n); then, for the next
    step, c = pred eta + pred_b b_n and n = 0. One pass over the modes."""
    for k in range(er.shape[0]):
        xr, xi, yr, yi = er[k], ei[k], br[k], bi[k]
        if advance:
            sr = yr + nr[k]
            si = yi + ni[k]
            yr, yi = nr[k], ni[k]
            xr, xi = (lam_r[k] * xr - lam_i[k] * xi + mu_r[k] * sr - mu_i[k] * si,
                      lam_r[k] * xi + lam_i[k] * xr + mu_r[k] * si + mu_i[k] * sr)
            er[k], ei[k], br[k], bi[k] = xr, xi, yr, yi
        cr[k] = pred_r[k] * xr - pred_i[k] * xi + predb_r[k] * yr - predb_i[k] * yi
        ci[k] = pred_r[k] * xi + pred_i[k] * xr + predb_r[k] * yi + predb_i[k] * yr
        nr[k] = 0.0
        ni[k] = 0.0


@njit(cache=True, fastmath=True)
def _wheel_rows(elem_u, rail_of_wheel, row_of, x0, travel, x_offset, s0, x_start, h, n_el,
                paired, ef, dofs, rows):
    """The first element ``ef`` under each wheel at ``travel``, its 6 u-DOFs and their rows in
    P. The contact must use this ``ef``, and with ``paired`` the right wheel of an axle its
    left wheel's: a recomputation may round differently when a sub-spring sits exactly on an
    element boundary (it did, at x/h = 44.0: the rows then belonged to another element than
    the contact's)."""
    for w in range(ef.shape[0]):
        if paired and w % 2 == 1:
            e_first = ef[w - 1]
        else:
            e_first = first_element(x0 + travel + x_offset[w], s0, x_start, h, n_el)
        ef[w] = e_first
        _six_dofs(elem_u, rail_of_wheel[w], e_first, dofs[w])
        for jj in range(6):
            rows[w, jj] = row_of[dofs[w, jj]]


@njit(cache=True, fastmath=True)
def _read(Pr, Pi, rows, cr, ci, paired, n_sym, vals, anti):
    """vals[w, j]: the modal part of the predicted rail displacement at wheel w's DOF j."""
    m = cr.shape[0]
    nw = rows.shape[0]
    if paired:
        for ax in range(nw // 2):
            wl, wr = 2 * ax, 2 * ax + 1
            _dots6(Pr, Pi, rows[wl], cr, ci, 0, n_sym, vals[wl])
            _dots6(Pr, Pi, rows[wl], cr, ci, n_sym, m, anti)
            for jj in range(6):
                vals[wr, jj] = vals[wl, jj] - anti[jj]
                vals[wl, jj] += anti[jj]
    else:
        for w in range(nw):
            _dots6(Pr, Pi, rows[w], cr, ci, 0, m, vals[w])


@njit(cache=True, fastmath=True)
def _residual(vals, dofs, zone_of, Rz, prev_dof, prev_val, prev_n):
    """vals += the static response of the truncated modes to the last step's loads."""
    for w in range(vals.shape[0]):
        for jj in range(6):
            zj = zone_of[dofs[w, jj]]
            acc = 0.0
            for ll in range(prev_n[0]):
                acc += Rz[zj, zone_of[prev_dof[ll]]] * prev_val[ll]
            vals[w, jj] += acc


@njit(cache=True, fastmath=True)
def _contacts(vals, dofs, ef, uv, vv, av, G, dt, predict, x_travel, x_offset, offsets, it,
              slot, circle_gap, s, x_start, h, pow_h, k_spring, centre, work, q, force,
              last_overlap, prev_dof, prev_val, prev_n):
    """The wheels' contacts on the predicted rail values ``vals`` (their elements' 6
    u-DOFs): forces, their consistent loads q, and those loads as (prev_dof, prev_val, prev_n)
    for the next step. ``work``: (4, 2, 4) scratch (nodal values, coefficients, moments,
    loads)."""
    nodal, coef, mom, loads = work[0], work[1], work[2], work[3]
    nl = 0
    nw = force.shape[0]
    for w in range(nw):
        uw = predicted_wheel(G, w, uv, vv, av, dt, predict)
        for jj in range(4):
            nodal[0, jj] = vals[w, jj]
            nodal[1, jj] = vals[w, jj + 2]
        gap = offsets[it, slot[w]] if slot[w] >= 0 else circle_gap
        fw, ov_c = wheel_contact(nodal, uw, x_travel + x_offset[w], ef[w], s, gap, x_start, h,
                                 pow_h, k_spring[w], centre, coef, mom, loads)
        force[w] = fw
        last_overlap[w] = ov_c
        _six_loads(loads, q[w])
    for w in range(nw):
        if force[w] != 0.0:
            for jj in range(6):
                prev_dof[nl] = dofs[w, jj]
                prev_val[nl] = q[w, jj]
                nl += 1
    prev_n[0] = nl


@njit(cache=True, fastmath=True)
def run_steps_modal(k_steps, step0, er, ei, br, bi, Pr, Pi, row_of, paired, n_sym,
                    lam_r, lam_i, mu_r, mu_i, pred_r, pred_i, predb_r, predb_i, zone_of, Rz,
                    use_residual, prev_dof, prev_val, prev_n, uv, vv, av, veh_inv, veh_M,
                    veh_C, gravity, G, s, circle_gap, offsets, slot, elem_u,
                    rail_of_wheel, pow_h, x0, x_offset, x_start, h, V, dt, k_spring, nm,
                    predict, centre, peak, minf, last_force, last_overlap,
                    rec_ctl, rec_step, rec_out, rec_state):
    """Output steps (``rec_ctl``, see ``record_row``) record the modal state
    (``record_modal``).

    ``paired``: a mirror-symmetric track, modes [0, n_sym) symmetric; the two wheels of an
    axle (0, 1 and 2, 3) stand at the same x, so one pass over the left rail's rows reads both
    rails (right = symmetric part - antisymmetric part) and loads both."""
    m = er.shape[0]
    n_el = elem_u.shape[1]
    nw, nv = G.shape[0], uv.shape[0]
    cr = np.empty(m)
    ci = np.empty(m)
    nr = np.empty(m)
    ni = np.empty(m)
    force = np.zeros(nw)
    work = np.zeros((4, 2, 4))
    ef = np.zeros(nw, dtype=np.int64)
    dofs = np.full((nw, 6), -1, dtype=np.int64)
    rows = np.zeros((nw, 6), dtype=np.int64)
    old_rows = np.zeros((nw, 6), dtype=np.int64)
    vals = np.zeros((nw, 6))
    anti = np.zeros(6)
    q = np.zeros((nw, 6))
    fv = np.empty(nv)
    rv = np.empty(nv)
    # the first step's c = pred eta + pred_b b_n and its predicted displacements
    _update(er, ei, br, bi, nr, ni, lam_r, lam_i, mu_r, mu_i, pred_r, pred_i, predb_r,
            predb_i, cr, ci, False)
    _wheel_rows(elem_u, rail_of_wheel, row_of, x0, V * (step0 + 1) * dt, x_offset, s[0],
                x_start, h, n_el, paired, ef, dofs, rows)
    _read(Pr, Pi, rows, cr, ci, paired, n_sym, vals, anti)
    for it in range(k_steps):
        step = step0 + it + 1
        travel = V * step * dt
        if use_residual:
            _residual(vals, dofs, zone_of, Rz, prev_dof, prev_val, prev_n)
        _contacts(vals, dofs, ef, uv, vv, av, G, dt, predict, x0 + travel, x_offset, offsets,
                  it, slot, circle_gap, s, x_start, h, pow_h, k_spring, centre, work, q, force,
                  last_overlap, prev_dof, prev_val, prev_n)
        # b_n+1 = P^T F_n+1, eta <- lam eta + mu (b_n + b_n+1), then the next step's reading
        old_rows[:, :] = rows
        _wheel_rows(elem_u, rail_of_wheel, row_of, x0, V * (step + 1) * dt, x_offset,
                    s[0], x_start, h, n_el, paired, ef, dofs, rows)
        if paired:
            for ax in range(nw // 2):
                wl, wr = 2 * ax, 2 * ax + 1
                for jj in range(6):
                    anti[jj] = q[wl, jj] + q[wr, jj]
                _axpy6(Pr, Pi, old_rows[wl], anti, 0, n_sym, nr, ni)
                for jj in range(6):
                    anti[jj] = q[wl, jj] - q[wr, jj]
                _axpy6(Pr, Pi, old_rows[wl], anti, n_sym, m, nr, ni)
        else:
            for w in range(nw):
                if force[w] != 0.0:
                    _axpy6(Pr, Pi, old_rows[w], q[w], 0, m, nr, ni)
        _update(er, ei, br, bi, nr, ni, lam_r, lam_i, mu_r, mu_i, pred_r, pred_i, predb_r,
                predb_i, cr, ci, True)
        _read(Pr, Pi, rows, cr, ci, paired, n_sym, vals, anti)
        vehicle_step(uv, vv, av, force, gravity, G, veh_inv, veh_M, veh_C, nm, fv, rv)
        record_forces(force, last_force, peak, minf)
        r = record_row(step, rec_ctl, rec_step, rec_out, force, last_overlap, uv, vv, av)
        if r >= 0 and rec_ctl[3] != 0:
            record_modal(r, rec_state, er, ei, br, bi, prev_dof, prev_val, prev_n)
