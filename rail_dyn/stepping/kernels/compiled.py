"""The reference step of ``Simulation.step`` as one numba-compiled loop over many steps.

Same algorithm: Newmark-predicted contact (Horner on the two rail elements under each wheel,
sub-spring forces, consistent nodal loads from force moments), the track's Newmark step with
the banded Cholesky factor of K_eff (symmetric banded matvecs for M and C in upper LAPACK
storage), the vehicle's Newmark step. Surface geometry (wheel gap and rail depth at every
sub-spring) does not depend on the state, so the caller precomputes it for the chunk, for the
wheels near a defect (``offsets[:, slot[w]]``; slot -1: the round-wheel gap). Cutting and
merging stays in Python between chunks.
"""

import numpy as np
from numba import njit

from .common import (first_element, predicted_wheel, record_forces, record_row,
                     vehicle_step, wheel_contact)


@njit(cache=True, fastmath=True)
def run_steps(k_steps, step0, u, v, a, uv, vv, av, Ut, indptr, indices, mvals, cvals, b,
              veh_inv, veh_M, veh_C, gravity, G, s, circle_gap, offsets, slot,
              elem_u, rail_of_wheel, pow_h, x0, x_offset, x_start, h, V, dt, k_spring,
              nm, predict, centre, peak, minf, last_force, last_overlap,
              rec_ctl, rec_step, rec_out, rec_state, rec_dofs):
    """``k_steps`` steps from ``step0``. At the output steps of ``rec_ctl`` (``record_row``)
    the outputs are recorded, with u, v, a at ``rec_dofs`` as the track state."""
    n = u.shape[0]
    nd = rec_dofs.shape[0]
    n_el = elem_u.shape[1]
    a0, a1, a2, a3, a4, a5 = nm[0], nm[1], nm[2], nm[3], nm[4], nm[5]
    half = 0.5 * dt * dt
    p = np.empty(n)
    q = np.empty(n)
    rhs = np.empty(n)
    z = np.empty(n)
    nw, nv = G.shape[0], uv.shape[0]
    force = np.zeros(nw)
    load_dof = np.zeros(8 * nw, dtype=np.int64)
    load_val = np.zeros(8 * nw)
    coef = np.zeros((2, 4))
    mom = np.zeros((2, 4))
    nodal = np.zeros((2, 4))
    loads = np.zeros((2, 4))
    fv = np.empty(nv)
    rv = np.empty(nv)
    for it in range(k_steps):
        step = step0 + it + 1
        travel = V * step * dt
        nl = 0
        for w in range(nw):
            r = rail_of_wheel[w]
            uw = predicted_wheel(G, w, uv, vv, av, dt, predict)
            xw = x0 + travel + x_offset[w]
            e_first = first_element(xw, s[0], x_start, h, n_el)
            for qq in range(2):
                for jj in range(4):
                    d = elem_u[r, e_first + qq, jj]
                    nodal[qq, jj] = u[d] + dt * v[d] + half * a[d] if predict else u[d]
            gap = offsets[it, slot[w]] if slot[w] >= 0 else circle_gap
            fw, ov_c = wheel_contact(nodal, uw, xw, e_first, s, gap, x_start, h, pow_h,
                                     k_spring[w], centre, coef, mom, loads)
            force[w] = fw
            last_overlap[w] = ov_c
            for qq in range(2):
                for jj in range(4):
                    load_dof[nl] = elem_u[r, e_first + qq, jj]
                    load_val[nl] = loads[qq, jj]
                    nl += 1
        # track: rhs = F + M (a0 u + a2 v + a3 a) + C (a1 u + a4 v + a5 a)
        for i in range(n):
            p[i] = a0 * u[i] + a2 * v[i] + a3 * a[i]
            q[i] = a1 * u[i] + a4 * v[i] + a5 * a[i]
            rhs[i] = 0.0
        for jj in range(nl):
            rhs[load_dof[jj]] += load_val[jj]
        # M p + C q on the union sparsity pattern of M and C (CSR, full storage): a tenth of
        # the band's entries are nonzero
        for i in range(n):
            acc = rhs[i]
            for kk in range(indptr[i], indptr[i + 1]):
                j = indices[kk]
                acc += mvals[kk] * p[j] + cvals[kk] * q[j]
            rhs[i] = acc
        # banded Cholesky solve U^T U x = rhs with U[i, j] = Ut[j, b + i - j]
        for j in range(n):
            acc = rhs[j]
            i0 = j - b if j - b > 0 else 0
            for i in range(i0, j):
                acc -= Ut[j, b + i - j] * z[i]
            z[j] = acc / Ut[j, b]
        for j in range(n - 1, -1, -1):  # column-oriented back substitution
            xj = z[j] / Ut[j, b]
            rhs[j] = xj
            i0 = j - b if j - b > 0 else 0
            for i in range(i0, j):
                z[i] -= Ut[j, b + i - j] * xj
        for i in range(n):
            an = a0 * (rhs[i] - u[i]) - a2 * v[i] - a3 * a[i]
            v[i] += nm[6] * a[i] + nm[7] * an
            u[i] = rhs[i]
            a[i] = an
        vehicle_step(uv, vv, av, force, gravity, G, veh_inv, veh_M, veh_C, nm, fv, rv)
        record_forces(force, last_force, peak, minf)
        r = record_row(step, rec_ctl, rec_step, rec_out, force, last_overlap, uv, vv, av)
        if r >= 0:
            for i in range(nd):
                d = rec_dofs[i]
                rec_state[r, i] = u[d]
                rec_state[r, nd + i] = v[d]
                rec_state[r, 2 * nd + i] = a[d]
