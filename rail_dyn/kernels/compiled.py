"""The reference step of ``Simulation.step`` as one numba-compiled loop over many steps.

Same algorithm: Newmark-predicted contact (Horner on the two rail elements under each wheel,
sub-spring forces, consistent nodal loads from force moments), the track's Newmark step with
the banded Cholesky factor of K_eff (symmetric banded matvecs for M and C in upper LAPACK
storage), the vehicle's Newmark step. Surface geometry (wheel gap and rail depth at every
sub-spring) does not depend on the state, so the caller precomputes it for the chunk when a
defect is near; otherwise the round-wheel gap is used. Cutting and merging stays in Python
between chunks.
"""

import numpy as np
from numba import njit


@njit(cache=True, fastmath=True)
def run_steps(k_steps, step0, u, v, a, uv, vv, av, Ut, indptr, indices, mvals, cvals, b,
              veh_inv, veh_M, veh_C, gravity, G, s, circle_gap, offsets, use_offsets,
              elem_u, rail_of_wheel, pow_h, x0, x_offset, x_start, h, V, dt, k_spring,
              nm, predict, centre, peak, minf, last_force, last_overlap):
    n = u.shape[0]
    ns = s.shape[0]
    n_el = elem_u.shape[1]
    a0, a1, a2, a3, a4, a5, a6, a7 = nm[0], nm[1], nm[2], nm[3], nm[4], nm[5], nm[6], nm[7]
    half = 0.5 * dt * dt
    p = np.empty(n)
    q = np.empty(n)
    rhs = np.empty(n)
    z = np.empty(n)
    force = np.zeros(4)
    load_dof = np.zeros(32, dtype=np.int64)
    load_val = np.zeros(32)
    coef = np.zeros((2, 4))
    mom = np.zeros((2, 4))
    nodal = np.zeros(4)
    uvp = np.empty(10)
    fv = np.empty(10)
    rv = np.empty(10)
    for it in range(k_steps):
        step = step0 + it + 1
        travel = V * step * dt
        for j in range(10):
            uvp[j] = uv[j] + dt * vv[j] + half * av[j] if predict else uv[j]
        nl = 0
        for w in range(4):
            r = rail_of_wheel[w]
            uw = 0.0
            for j in range(10):
                uw += G[w, j] * uvp[j]
            xw = x0 + travel + x_offset[w]
            e_first = int(np.floor((xw + s[0] - x_start) / h))
            if e_first < 0:
                e_first = 0
            if e_first > n_el - 2:
                e_first = n_el - 2
            for qq in range(2):
                for jj in range(4):
                    d = elem_u[r, e_first + qq, jj]
                    nodal[jj] = u[d] + dt * v[d] + half * a[d] if predict else u[d]
                for pp in range(4):
                    c = 0.0
                    for jj in range(4):
                        c += pow_h[pp, jj] * nodal[jj]
                    coef[qq, pp] = c
                    mom[qq, pp] = 0.0
            fw = 0.0
            for si in range(ns):
                loc = (xw + s[si] - x_start) / h
                e = int(np.floor(loc))
                if e < e_first:
                    e = e_first
                if e > e_first + 1:
                    e = e_first + 1
                xi = 2.0 * (loc - e) - 1.0
                qq = e - e_first
                ur = ((coef[qq, 3] * xi + coef[qq, 2]) * xi + coef[qq, 1]) * xi + coef[qq, 0]
                off = offsets[it, w, si] if use_offsets else circle_gap[si]
                ov = uw - ur - off
                if si == centre:
                    last_overlap[w] = ov
                if ov > 0.0:
                    f = k_spring * ov
                    fw += f
                    mom[qq, 0] += f
                    mom[qq, 1] += f * xi
                    mom[qq, 2] += f * xi * xi
                    mom[qq, 3] += f * xi * xi * xi
            force[w] = fw
            for qq in range(2):
                for jj in range(4):
                    val = 0.0
                    for pp in range(4):
                        val += mom[qq, pp] * pow_h[pp, jj]
                    load_dof[nl] = elem_u[r, e_first + qq, jj]
                    load_val[nl] = val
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
            v[i] += a6 * a[i] + a7 * an
            u[i] = rhs[i]
            a[i] = an
        # vehicle
        for j in range(10):
            g = gravity[j]
            for w in range(4):
                g -= G[w, j] * force[w]
            fv[j] = g
        for i in range(10):
            acc = fv[i]
            for j in range(10):
                acc += veh_M[i, j] * (a0 * uv[j] + a2 * vv[j] + a3 * av[j]) \
                    + veh_C[i, j] * (a1 * uv[j] + a4 * vv[j] + a5 * av[j])
            rv[i] = acc
        for i in range(10):
            un = 0.0
            for j in range(10):
                un += veh_inv[i, j] * rv[j]
            an = a0 * (un - uv[i]) - a2 * vv[i] - a3 * av[i]
            vv[i] += a6 * av[i] + a7 * an
            uv[i] = un
            av[i] = an
        for w in range(4):
            last_force[w] = force[w]
            if force[w] > peak[w]:
                peak[w] = force[w]
            if force[w] < minf[w]:
                minf[w] = force[w]
