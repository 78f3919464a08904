"""The ``modal`` kernel in blocks: the same modal step as ``kernels/modal.py``, reorganised
so that most of the work over the modes is two matrix products per block of steps.

While the wheels stay on the same rail elements the rows of P they read and load are fixed,
and over a block of L <= N steps the modal recursion eta <- lam eta + mu (b_n + b_n+1) unrolls
(exactly, it is linear) into three parts:

* the free response of the block's starting state at the wheel DOFs, every step of the block:
  one product (rows x modes) @ (modes x N) with E[k, l] = pred_k lam_k^l;
* the response inside the block to the block's own loads: a short convolution with the
  Markov parameters H_l = Re(P diag(g_l) P^T) of the wheel rows (12 x 12 per lag, cheap);
* the state at the block's end: one product (rows x N) @ (N x modes) with the weights
  w_l = mu (lam^l + lam^(l-1)) of each load in the block.

Per step that is about the arithmetic of the per-step kernel, but in BLAS level 3 instead of
bandwidth-bound passes over the modes. The contact and the vehicle are stepped as there.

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

# The loops over the modes that store (_start_part, _end_part) are compiled without fastmath.
# LLVM vectorises a storing loop behind a run-time check that its arrays do not overlap and
# keeps a scalar copy for when they might; under fastmath (reassociation, fused multiply-add)
# the two copies round differently, so the results hung on where the arrays happened to lie in
# memory (measured: bags of two identical runs differed from a few thousand steps on, and a
# kernel compiled in the process gave other numbers than the same kernel from numba's
# cache). Without fastmath _start_part's sums are not vectorised: 5 % on the block kernel's
# time a step (measured), where splitting them into a read-only loop cost 19 %. _push12 kept
# fastmath: repeatable with it (measured), and it is the inner loop of the convolution.


@njit(cache=True, fastmath=False)
def _start_part(k0, k1, er, ei, br, bi, lam_r, lam_i, mu_r, mu_i, pred_r, pred_i, predb_r,
                predb_i, Pr, Pi, brow, zr, zi, c0r, c0i, Zt, y1):
    """zeta = lam eta + mu b (kept in zr, zi); y1 = Re(P c_0); Zt = [Re(P zeta), -Im(P zeta)]
    over the part's modes [k0, k1), rows ``brow`` (six rows a pass)."""
    mp = k1 - k0
    for k in range(k0, k1):
        xr, xi, yr, yi = er[k], ei[k], br[k], bi[k]
        zr[k] = lam_r[k] * xr - lam_i[k] * xi + mu_r[k] * yr - mu_i[k] * yi
        zi[k] = lam_r[k] * xi + lam_i[k] * xr + mu_r[k] * yi + mu_i[k] * yr
        c0r[k] = pred_r[k] * xr - pred_i[k] * xi + predb_r[k] * yr - predb_i[k] * yi
        c0i[k] = pred_r[k] * xi + pred_i[k] * xr + predb_r[k] * yi + predb_i[k] * yr
    for g in range(0, brow.shape[0], 6):
        q0, q1, q2, q3, q4, q5 = brow[g], brow[g + 1], brow[g + 2], brow[g + 3], \
            brow[g + 4], brow[g + 5]
        a0 = a1 = a2 = a3 = a4 = a5 = 0.0
        for k in range(k0, k1):
            kk = k - k0
            cr, ci, xr, xi = c0r[k], c0i[k], zr[k], zi[k]
            pr, pi = Pr[q0, k], Pi[q0, k]
            a0 += pr * cr - pi * ci
            Zt[g, kk] = pr * xr - pi * xi
            Zt[g, mp + kk] = -(pr * xi + pi * xr)
            pr, pi = Pr[q1, k], Pi[q1, k]
            a1 += pr * cr - pi * ci
            Zt[g + 1, kk] = pr * xr - pi * xi
            Zt[g + 1, mp + kk] = -(pr * xi + pi * xr)
            pr, pi = Pr[q2, k], Pi[q2, k]
            a2 += pr * cr - pi * ci
            Zt[g + 2, kk] = pr * xr - pi * xi
            Zt[g + 2, mp + kk] = -(pr * xi + pi * xr)
            pr, pi = Pr[q3, k], Pi[q3, k]
            a3 += pr * cr - pi * ci
            Zt[g + 3, kk] = pr * xr - pi * xi
            Zt[g + 3, mp + kk] = -(pr * xi + pi * xr)
            pr, pi = Pr[q4, k], Pi[q4, k]
            a4 += pr * cr - pi * ci
            Zt[g + 4, kk] = pr * xr - pi * xi
            Zt[g + 4, mp + kk] = -(pr * xi + pi * xr)
            pr, pi = Pr[q5, k], Pi[q5, k]
            a5 += pr * cr - pi * ci
            Zt[g + 5, kk] = pr * xr - pi * xi
            Zt[g + 5, mp + kk] = -(pr * xi + pi * xr)
        y1[g], y1[g + 1], y1[g + 2], y1[g + 3], y1[g + 4], y1[g + 5] = a0, a1, a2, a3, a4, a5


@njit(cache=True, fastmath=False)
def _end_part(k0, k1, L, er, ei, br, bi, zr, zi, pow_r, pow_i, Pr, Pi, brow, G, f_last,
              dr, di):
    """eta = lam^(L-1) zeta + sum_r P[r] G[r] (G = F @ W, the block's loads weighted),
    b = P^T F_L: the part's state at the block's end (six rows a pass)."""
    mp = k1 - k0
    for g in range(0, brow.shape[0], 6):
        q0, q1, q2, q3, q4, q5 = brow[g], brow[g + 1], brow[g + 2], brow[g + 3], \
            brow[g + 4], brow[g + 5]
        f0, f1, f2, f3, f4, f5 = f_last[g], f_last[g + 1], f_last[g + 2], f_last[g + 3], \
            f_last[g + 4], f_last[g + 5]
        first = g == 0
        for k in range(k0, k1):
            kk = k - k0
            p0r, p0i, p1r, p1i = Pr[q0, k], Pi[q0, k], Pr[q1, k], Pi[q1, k]
            p2r, p2i, p3r, p3i = Pr[q2, k], Pi[q2, k], Pr[q3, k], Pi[q3, k]
            p4r, p4i, p5r, p5i = Pr[q4, k], Pi[q4, k], Pr[q5, k], Pi[q5, k]
            g0r, g1r, g2r = G[g, kk], G[g + 1, kk], G[g + 2, kk]
            g3r, g4r, g5r = G[g + 3, kk], G[g + 4, kk], G[g + 5, kk]
            g0i, g1i, g2i = G[g, mp + kk], G[g + 1, mp + kk], G[g + 2, mp + kk]
            g3i, g4i, g5i = G[g + 3, mp + kk], G[g + 4, mp + kk], G[g + 5, mp + kk]
            sr = (p0r * g0r - p0i * g0i + p1r * g1r - p1i * g1i + p2r * g2r - p2i * g2i
                  + p3r * g3r - p3i * g3i + p4r * g4r - p4i * g4i + p5r * g5r - p5i * g5i)
            si = (p0r * g0i + p0i * g0r + p1r * g1i + p1i * g1r + p2r * g2i + p2i * g2r
                  + p3r * g3i + p3i * g3r + p4r * g4i + p4i * g4r + p5r * g5i + p5i * g5r)
            tr = p0r * f0 + p1r * f1 + p2r * f2 + p3r * f3 + p4r * f4 + p5r * f5
            ti = p0i * f0 + p1i * f1 + p2i * f2 + p3i * f3 + p4i * f4 + p5i * f5
            if first:
                dr[k], di[k], br[k], bi[k] = sr, si, tr, ti
            else:
                dr[k] += sr
                di[k] += si
                br[k] += tr
                bi[k] += ti
    for k in range(k0, k1):
        ar, ai = pow_r[L - 1, k], pow_i[L - 1, k]
        er[k] = ar * zr[k] - ai * zi[k] + dr[k]
        ei[k] = ar * zi[k] + ai * zr[k] + di[k]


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
    c0r = np.empty(m)
    c0i = np.empty(m)
    dr = np.empty(m)
    di = np.empty(m)
    Zt0 = np.empty((R, 2 * m0))
    Zt1 = np.empty((R, 2 * m1))
    G0 = np.empty((R, 2 * m0))
    G1 = np.empty((R, 2 * m1))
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
        if changed:
            for rr in range(R):
                for ll in range(N):
                    for r in range(R):
                        HbT[0, rr, ll * R + r] = H0[ll, brow[r], brow[rr]]
                        HbT[1, rr, ll * R + r] = H1[ll, brow[r], brow[rr]]
            last_brow[:] = brow
        # free response of the starting state over the block
        _start_part(0, k_mid, er, ei, br, bi, lam_r, lam_i, mu_r, mu_i, pred_r, pred_i,
                    predb_r, predb_i, Pr, Pi, brow, zr, zi, c0r, c0i, Zt0, y1[0])
        _start_part(k_mid, m, er, ei, br, bi, lam_r, lam_i, mu_r, mu_i, pred_r, pred_i,
                    predb_r, predb_i, Pr, Pi, brow, zr, zi, c0r, c0i, Zt1, y1[1])
        if L > 1:  # products over the steps of this block only
            np.dot(E0[:L - 1], Zt0.T, Y0[:L - 1])
            np.dot(E1[:L - 1], Zt1.T, Y1[:L - 1])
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
        np.dot(F0[:L].T, W0[:L], G0)
        np.dot(F1[:L].T, W1[:L], G1)
        _end_part(0, k_mid, L, er, ei, br, bi, zr, zi, pow_r, pow_i, Pr, Pi, brow, G0, f[0],
                  dr, di)
        _end_part(k_mid, m, L, er, ei, br, bi, zr, zi, pow_r, pow_i, Pr, Pi, brow, G1, f[1],
                  dr, di)
        it += L
        if rec_ctl[3] != 0:
            r = record_row(step0 + it, rec_ctl, rec_step, rec_out, force, last_overlap, uv,
                           vv, av)
            if r >= 0:
                record_modal(r, rec_state, er, ei, br, bi, prev_dof, prev_val, prev_n)
