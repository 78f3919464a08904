"""The ``modal`` kernel in blocks: the same modal step as ``kernels/modal.py``, reorganised
so that most of the work over the modes is two matrix products per block of steps.

While the wheels stay on the same rail elements the rows of P they read and load are fixed,
and over a block of L <= N steps the modal recursion eta <- lam eta + mu (b_n + b_n+1) unrolls
(exactly, it is linear) into three parts:

* the free response of the block's starting state at the wheel DOFs, every step of the block:
  its modal factors X_l = pred lam^l zeta (N x modes, elementwise), then one product
  X @ P_rows^T (N x modes) @ (modes x rows);
* the response inside the block to the block's own loads: a short convolution with the
  Markov parameters H_l = Re(P diag(g_l) P^T) of the wheel rows (12 x 12 per lag, cheap);
* the state at the block's end: the block's loads in modal coordinates, one product
  B = F @ P_rows (N x rows) @ (rows x modes), then eta = lam^(L-1) zeta + sum_l w_l B_l with
  the weights w_l = mu (lam^l + lam^(l-1)) of each load in the block, and b = B_0.

Per step that is about the arithmetic of the per-step kernel, but in BLAS level 3 instead of
bandwidth-bound passes over the modes; the elementwise work is (L + rows) x modes a block,
not rows x modes a block and pass (a block ends at each output step that records the modal
state, every 5-6 steps at 10 kHz: measured 0.73-0.77x the kernel's time a step of a train's
group with its sensors recorded, against reducing over the modes row by row).
The contact and the vehicle are stepped as there.

Two mode groups ("parts") are stepped side by side: with the mirror symmetry the symmetric
and the antisymmetric modes (inputs q_left + q_right and q_left - q_right on the left rail's
rows of both axles; outputs left = y0 + y1, right = y0 - y1), otherwise two halves of the
modes with all four wheels' rows (inputs q, outputs y0 + y1).

Derivation (b_j = P^T F_j, zeta = lam eta_0 + mu b_0, step t = 1..L of the block):
  eta_t = lam^(t-1) zeta + sum_{j=1..t} w_(t-j) b_j,  w_0 = mu, w_l = mu (lam^l + lam^(l-1))
  y_t = Re(P c_(t-1)), c = pred eta + pred_b b
      = Re(P (pred eta_0 + pred_b b_0))                              (t = 1)
      = Re(P pred lam^(t-2) zeta) + sum_{j<t} H_(t-1-j) F_j            (t >= 2)
  with g_0 = pred mu + pred_b, g_l = pred w_l.
"""

import numpy as np
from numba import njit

from .common import first_element, record_forces, record_modal, record_row, vehicle_step
from .modal import _contacts, _residual, _wheel_rows

# The loops over the modes are compiled without fastmath. LLVM vectorises a storing loop
# behind a run-time check that its arrays do not overlap and keeps a scalar copy for when they
# might; under fastmath (reassociation, fused multiply-add) the two copies round differently,
# so results hung on where the arrays happened to lie in memory (measured: bags of two
# identical runs differed from a few thousand steps on). None of these loops reduces over
# the modes (the sums over modes are BLAS products, whose order does not depend on where the
# arrays lie), so without fastmath both copies give the same bits and the loops still
# vectorise. Per block they touch (L + rows) x modes numbers once; the block's products over
# the wheel rows (L x rows x modes) are BLAS level 3. _push12 keeps fastmath: repeatable
# with it (measured), and it is the inner loop of the convolution.


@njit(cache=True, fastmath=False)
def _gather_rows(k0, k1, Pr, Pi, brow, Pg, Ph):
    """The part's modes [k0, k1) of the wheel rows ``brow`` of P, contiguous:
    Pg = [Re P, -Im P] (for Re(P x)) and Ph = [Re P, Im P] (for P^T F), rows x 2 modes."""
    mp = k1 - k0
    for r in range(brow.shape[0]):
        q = brow[r]
        for kk in range(mp):
            pr, pi = Pr[q, k0 + kk], Pi[q, k0 + kk]
            Pg[r, kk] = pr
            Pg[r, mp + kk] = -pi
            Ph[r, kk] = pr
            Ph[r, mp + kk] = pi


@njit(cache=True, fastmath=False)
def _start_part(k0, k1, L, er, ei, br, bi, lam_r, lam_i, mu_r, mu_i, pred_r, pred_i,
                predb_r, predb_i, E, zr, zi, c0, X):
    """zeta = lam eta + mu b (kept in zr, zi); c0 = [Re, Im](pred eta + pred_b b);
    X[l] = [Re, Im](pred lam^l zeta), l < L - 1: the free response's modal factors over the
    part's modes [k0, k1) (Re(P c0) and X @ Pg^T give it at the wheel rows)."""
    mp = k1 - k0
    for k in range(k0, k1):
        kk = k - k0
        xr, xi, yr, yi = er[k], ei[k], br[k], bi[k]
        zr[k] = lam_r[k] * xr - lam_i[k] * xi + mu_r[k] * yr - mu_i[k] * yi
        zi[k] = lam_r[k] * xi + lam_i[k] * xr + mu_r[k] * yi + mu_i[k] * yr
        c0[kk] = pred_r[k] * xr - pred_i[k] * xi + predb_r[k] * yr - predb_i[k] * yi
        c0[mp + kk] = pred_r[k] * xi + pred_i[k] * xr + predb_r[k] * yi + predb_i[k] * yr
    for ll in range(L - 1):
        for kk in range(mp):
            a, b = E[ll, kk], E[ll, mp + kk]
            xr, xi = zr[k0 + kk], zi[k0 + kk]
            X[ll, kk] = a * xr - b * xi
            X[ll, mp + kk] = a * xi + b * xr


@njit(cache=True, fastmath=False)
def _end_part(k0, k1, L, er, ei, br, bi, zr, zi, pow_r, pow_i, W, B, dr, di):
    """eta = lam^(L-1) zeta + sum_l w_l B_l and b = B_0 over the part's modes, where
    B_l = P^T F_l (B = F @ Ph, the block's loads in modal coordinates, row l: step L - l)."""
    mp = k1 - k0
    for kk in range(mp):
        dr[k0 + kk] = 0.0
        di[k0 + kk] = 0.0
    for ll in range(L):
        for kk in range(mp):
            wr, wi = W[ll, kk], W[ll, mp + kk]
            xr, xi = B[ll, kk], B[ll, mp + kk]
            dr[k0 + kk] += wr * xr - wi * xi
            di[k0 + kk] += wr * xi + wi * xr
    for k in range(k0, k1):
        kk = k - k0
        ar, ai = pow_r[L - 1, k], pow_i[L - 1, k]
        er[k] = ar * zr[k] - ai * zi[k] + dr[k]
        ei[k] = ar * zi[k] + ai * zr[k] + di[k]
        br[k] = B[0, kk]
        bi[k] = B[0, mp + kk]


@njit(cache=True, fastmath=True)
def _push12(Ht, f, r0, base, cnt, acc):
    """acc[base + i] += sum_j Ht[r0 + j, i] f[r0 + j], j < 12, i < cnt (one pass)."""
    f0, f1, f2, f3, f4, f5 = f[r0], f[r0 + 1], f[r0 + 2], f[r0 + 3], f[r0 + 4], f[r0 + 5]
    f6, f7, f8, f9, f10, f11 = (f[r0 + 6], f[r0 + 7], f[r0 + 8], f[r0 + 9], f[r0 + 10],
                                f[r0 + 11])
    h0, h1, h2, h3, h4, h5 = Ht[r0], Ht[r0 + 1], Ht[r0 + 2], Ht[r0 + 3], Ht[r0 + 4], Ht[r0 + 5]
    h6, h7, h8, h9, h10, h11 = (Ht[r0 + 6], Ht[r0 + 7], Ht[r0 + 8], Ht[r0 + 9], Ht[r0 + 10],
                                Ht[r0 + 11])
    for i in range(cnt):
        acc[base + i] += (h0[i] * f0 + h1[i] * f1 + h2[i] * f2 + h3[i] * f3 + h4[i] * f4
                          + h5[i] * f5 + h6[i] * f6 + h7[i] * f7 + h8[i] * f8 + h9[i] * f9
                          + h10[i] * f10 + h11[i] * f11)


@njit(cache=True, fastmath=True)
def run_steps_block(k_steps, step0, er, ei, br, bi, Pr, Pi, row_of, paired, k_mid,
                    lam_r, lam_i, mu_r, mu_i, pred_r, pred_i, predb_r, predb_i,
                    pow_r, pow_i, E0, E1, W0, W1, H0, H1, HbT, last_brow,
                    zone_of, Rz, use_residual, prev_dof, prev_val, prev_n, uv, vv, av, veh_inv,
                    veh_M, veh_C, gravity, G, s, circle_gap, offsets, slot, elem_u,
                    rail_of_wheel, pow_h, x0, x_offset, x_start, h, V, dt, k_spring, nm,
                    predict, centre, peak, minf, last_force, last_overlap,
                    rec_ctl, rec_step, rec_out, rec_state):
    """``k_steps`` steps from ``step0``; same arguments and state as ``run_steps_modal`` plus
    the block tables (``ModalStepper._block_tables``): pow = lam^l (N + 1, m), E_p and W_p
    (N, 2 m_p), H_p (N, rows, rows) for the two parts [0, k_mid), [k_mid, m), and the Markov
    parameters of the last block's rows ``HbT`` (2, R, N R) with those rows ``last_brow``
    (kept between calls: gathered again only when the wheels reach other elements). Outputs
    are recorded at the output steps of ``rec_ctl`` (``record_row``); where the modal state
    is recorded too (``rec_ctl[3]``) a block ends at each output step, since the state exists
    only at block ends (``record_modal``)."""
    m = er.shape[0]
    N = W0.shape[0]
    n_el = elem_u.shape[1]
    nw, nv = G.shape[0], uv.shape[0]
    R = 3 * nw if paired else 6 * nw   # rows read and loaded: 6 a wheel (or a paired axle)
    n_row_wheels = nw // 2 if paired else nw
    m0, m1 = k_mid, m - k_mid
    zr = np.empty(m)
    zi = np.empty(m)
    dr = np.empty(m)
    di = np.empty(m)
    c00 = np.empty(2 * m0)
    c01 = np.empty(2 * m1)
    X0 = np.empty((N, 2 * m0))   # the free response's modal factors, row l: step l + 2
    X1 = np.empty((N, 2 * m1))
    B0 = np.empty((N, 2 * m0))   # the block's loads in modal coordinates, row L - t: step t
    B1 = np.empty((N, 2 * m1))
    Pg0 = np.empty((R, 2 * m0))  # the block's wheel rows of P (gathered when they change)
    Pg1 = np.empty((R, 2 * m1))
    Ph0 = np.empty((R, 2 * m0))
    Ph1 = np.empty((R, 2 * m1))
    gathered = False
    Y0 = np.empty((N, R))      # free response, row l: step t = l + 2 of the block
    Y1 = np.empty((N, R))
    F0 = np.zeros((N, R))      # the block's loads, row L - t: step t
    F1 = np.zeros((N, R))
    acc = np.zeros((2, (N + 1) * R))  # the block's loads' response: [p, t R + out]
    y = np.zeros((2, R))
    y1 = np.zeros((2, R))
    f = np.zeros((2, R))
    brow = np.zeros(R, dtype=np.int64)
    force = np.zeros(nw)
    work = np.zeros((4, 2, 4))
    ef = np.zeros(nw, dtype=np.int64)
    dofs = np.full((nw, 6), -1, dtype=np.int64)
    rows = np.zeros((nw, 6), dtype=np.int64)
    vals = np.zeros((nw, 6))
    q = np.zeros((nw, 6))
    fv = np.empty(nv)
    rv = np.empty(nv)
    it = 0
    while it < k_steps:
        # the block: steps with the same elements under the wheels (at most N)
        _wheel_rows(elem_u, rail_of_wheel, row_of, x0, V * (step0 + it + 1) * dt, x_offset,
                    s[0], x_start, h, n_el, paired, ef, dofs, rows)
        L = 1
        while L < N and it + L < k_steps and (rec_ctl[3] == 0 or step0 + it + L != rec_ctl[0]):
            travel_next = V * (step0 + it + L + 1) * dt
            same = True
            for w in range(nw):
                if paired and w % 2 == 1:
                    continue
                if first_element(x0 + travel_next + x_offset[w], s[0], x_start, h,
                                 n_el) != ef[w]:
                    same = False
            if not same:
                break
            L += 1
        for ww in range(n_row_wheels):
            w = 2 * ww if paired else ww
            for jj in range(6):
                brow[6 * ww + jj] = rows[w, jj]
        changed = False
        for r in range(R):
            if brow[r] != last_brow[r]:
                changed = True
        if changed or not gathered:
            _gather_rows(0, k_mid, Pr, Pi, brow, Pg0, Ph0)
            _gather_rows(k_mid, m, Pr, Pi, brow, Pg1, Ph1)
            gathered = True
        if changed:
            for rr in range(R):
                for ll in range(N):
                    for r in range(R):
                        HbT[0, rr, ll * R + r] = H0[ll, brow[r], brow[rr]]
                        HbT[1, rr, ll * R + r] = H1[ll, brow[r], brow[rr]]
            last_brow[:] = brow
        # free response of the starting state over the block
        _start_part(0, k_mid, L, er, ei, br, bi, lam_r, lam_i, mu_r, mu_i, pred_r, pred_i,
                    predb_r, predb_i, E0, zr, zi, c00, X0)
        _start_part(k_mid, m, L, er, ei, br, bi, lam_r, lam_i, mu_r, mu_i, pred_r, pred_i,
                    predb_r, predb_i, E1, zr, zi, c01, X1)
        np.dot(Pg0, c00, y1[0])   # y1 = Re(P c_0)
        np.dot(Pg1, c01, y1[1])
        if L > 1:  # products over the steps of this block only
            np.dot(X0[:L - 1], Pg0.T, Y0[:L - 1])
            np.dot(X1[:L - 1], Pg1.T, Y1[:L - 1])
        acc[:, :(L + 1) * R] = 0.0
        for t in range(1, L + 1):
            step = step0 + it + t
            travel = V * step * dt
            for r in range(R):
                if t == 1:
                    y[0, r] = y1[0, r]
                    y[1, r] = y1[1, r]
                else:
                    y[0, r] = Y0[t - 2, r] + acc[0, t * R + r]
                    y[1, r] = Y1[t - 2, r] + acc[1, t * R + r]
            if paired:
                for ax in range(nw // 2):
                    for jj in range(6):
                        a, b = y[0, 6 * ax + jj], y[1, 6 * ax + jj]
                        vals[2 * ax, jj] = a + b
                        vals[2 * ax + 1, jj] = a - b
            else:
                for w in range(nw):
                    for jj in range(6):
                        vals[w, jj] = y[0, 6 * w + jj] + y[1, 6 * w + jj]
            if use_residual:
                _residual(vals, dofs, zone_of, Rz, prev_dof, prev_val, prev_n)
            _contacts(vals, dofs, ef, uv, vv, av, G, dt, predict, x0 + travel, x_offset,
                      offsets, it + t - 1, slot, circle_gap, s, x_start, h, pow_h, k_spring,
                      centre, work, q, force, last_overlap, prev_dof, prev_val, prev_n)
            # the parts' inputs, stored for the block's end, and pushed to the later steps
            if paired:
                for ax in range(nw // 2):
                    for jj in range(6):
                        a, b = q[2 * ax, jj], q[2 * ax + 1, jj]
                        f[0, 6 * ax + jj] = a + b
                        f[1, 6 * ax + jj] = a - b
            else:
                for w in range(nw):
                    for jj in range(6):
                        f[0, 6 * w + jj] = q[w, jj]
                        f[1, 6 * w + jj] = q[w, jj]
            for r in range(R):
                F0[L - t, r] = f[0, r]
                F1[L - t, r] = f[1, r]
            # acc[t'] += H_(t'-1-t) f_t for the later steps t' of the block
            base, cnt = (t + 1) * R, (L - t) * R
            for p in range(2):
                for rr in range(0, R, 12):
                    _push12(HbT[p], f[p], rr, base, cnt, acc[p])
            vehicle_step(uv, vv, av, force, gravity, G, veh_inv, veh_M, veh_C, nm, fv, rv)
            record_forces(force, last_force, peak, minf)
            if rec_ctl[3] == 0:  # outputs without the track state: any step of a block
                record_row(step, rec_ctl, rec_step, rec_out, force, last_overlap, uv, vv, av)
        # the state at the block's end
        np.dot(F0[:L], Ph0, B0[:L])
        np.dot(F1[:L], Ph1, B1[:L])
        _end_part(0, k_mid, L, er, ei, br, bi, zr, zi, pow_r, pow_i, W0, B0, dr, di)
        _end_part(k_mid, m, L, er, ei, br, bi, zr, zi, pow_r, pow_i, W1, B1, dr, di)
        it += L
        if rec_ctl[3] != 0:
            r = record_row(step0 + it, rec_ctl, rec_step, rec_out, force, last_overlap, uv,
                           vv, av)
            if r >= 0:
                record_modal(r, rec_state, er, ei, br, bi, prev_dof, prev_val, prev_n)
