"""Pieces of a step shared by the numba kernels: the wheel/rail contact of one wheel and the
vehicle's Newmark step. Same equations and order of operations as ``contact.py`` and
``integrators.DenseNewmark`` (the reference path)."""

import numpy as np
from numba import njit


@njit(cache=True, fastmath=True)
def first_element(xw, s0, x_start, h, n_el):
    """The first of the (at most two) rail elements under the sub-springs of a wheel at xw."""
    e = int(np.floor((xw + s0 - x_start) / h))
    if e < 0:
        e = 0
    if e > n_el - 2:
        e = n_el - 2
    return e


@njit(cache=True, fastmath=True)
def wheel_contact(nodal, uw, xw, e_first, s, gap, x_start, h, pow_h, k_spring, centre,
                  coef, mom, loads):
    """Sub-spring contact of one wheel (section 2.3, Fig. 5).

    ``nodal`` (2, 4): predicted rail u-DOF values of elements e_first, e_first + 1; ``gap`` (ns,)
    the wheel gap plus rail depth at each sub-spring. Returns (force, overlap at the centre line)
    and fills ``loads`` (2, 4) with the consistent nodal loads on those DOFs. The sub-spring
    loop is branch-free (selects, not jumps) so that it vectorises.
    """
    ns = s.shape[0]
    for qq in range(2):
        for pp in range(4):
            c = 0.0
            for jj in range(4):
                c += pow_h[pp, jj] * nodal[qq, jj]
            coef[qq, pp] = c
    c00, c01, c02, c03 = coef[0, 0], coef[0, 1], coef[0, 2], coef[0, 3]
    c10, c11, c12, c13 = coef[1, 0], coef[1, 1], coef[1, 2], coef[1, 3]
    split = e_first + 1.0
    m00 = m01 = m02 = m03 = m10 = m11 = m12 = m13 = 0.0
    fw = 0.0
    for si in range(ns):
        loc = (xw + s[si] - x_start) / h
        second = loc >= split
        xi = 2.0 * (loc - (split if second else split - 1.0)) - 1.0
        d0 = c10 if second else c00
        d1 = c11 if second else c01
        d2 = c12 if second else c02
        d3 = c13 if second else c03
        ur = ((d3 * xi + d2) * xi + d1) * xi + d0
        f = k_spring * max(uw - ur - gap[si], 0.0)
        fw += f
        f0 = 0.0 if second else f
        f1 = f - f0
        x2 = xi * xi
        m00 += f0
        m01 += f0 * xi
        m02 += f0 * x2
        m03 += f0 * x2 * xi
        m10 += f1
        m11 += f1 * xi
        m12 += f1 * x2
        m13 += f1 * x2 * xi
    mom[0, 0], mom[0, 1], mom[0, 2], mom[0, 3] = m00, m01, m02, m03
    mom[1, 0], mom[1, 1], mom[1, 2], mom[1, 3] = m10, m11, m12, m13
    for qq in range(2):
        for jj in range(4):
            val = 0.0
            for pp in range(4):
                val += mom[qq, pp] * pow_h[pp, jj]
            loads[qq, jj] = val
    # the overlap at the centre line (a diagnostic output)
    loc = (xw + s[centre] - x_start) / h
    qq = 1 if loc >= split else 0
    xi = 2.0 * (loc - (e_first + qq)) - 1.0
    ur = ((coef[qq, 3] * xi + coef[qq, 2]) * xi + coef[qq, 1]) * xi + coef[qq, 0]
    return fw, uw - ur - gap[centre]


@njit(cache=True, fastmath=True)
def vehicle_step(uv, vv, av, force, gravity, G, veh_inv, veh_M, veh_C, nm, fv, rv):
    """Newmark step of the vehicles (10 DOFs a truck) under gravity less the contact forces."""
    a0, a1, a2, a3, a4, a5, a6, a7 = nm[0], nm[1], nm[2], nm[3], nm[4], nm[5], nm[6], nm[7]
    nv, nw = uv.shape[0], force.shape[0]
    for j in range(nv):
        g = gravity[j]
        for w in range(nw):
            g -= G[w, j] * force[w]
        fv[j] = g
    for i in range(nv):
        acc = fv[i]
        for j in range(nv):
            acc += veh_M[i, j] * (a0 * uv[j] + a2 * vv[j] + a3 * av[j]) \
                + veh_C[i, j] * (a1 * uv[j] + a4 * vv[j] + a5 * av[j])
        rv[i] = acc
    for i in range(nv):
        un = 0.0
        for j in range(nv):
            un += veh_inv[i, j] * rv[j]
        an = a0 * (un - uv[i]) - a2 * vv[i] - a3 * av[i]
        vv[i] += a6 * av[i] + a7 * an
        uv[i] = un
        av[i] = an


@njit(cache=True, fastmath=True)
def predicted_wheel(G, w, uv, vv, av, dt, predict):
    """Contact-point displacement of wheel w at the Newmark-predicted vehicle state."""
    half = 0.5 * dt * dt
    uw = 0.0
    for j in range(uv.shape[0]):
        x = uv[j] + dt * vv[j] + half * av[j] if predict else uv[j]
        uw += G[w, j] * x
    return uw


@njit(cache=True, fastmath=True)
def record_forces(force, last_force, peak, minf):
    """The step's contact forces: last, running peak and minimum per wheel."""
    for w in range(force.shape[0]):
        last_force[w] = force[w]
        if force[w] > peak[w]:
            peak[w] = force[w]
        if force[w] < minf[w]:
            minf[w] = force[w]


@njit(cache=True, fastmath=True)
def record_row(step, rec_ctl, rec_step, rec_out, force, overlap, uv, vv, av):
    """At an output step (``step == rec_ctl[0]``): the contact and vehicle outputs into the
    next row of ``rec_out`` (force w, overlap w, uv, vv, av: 10 a truck each), the step into
    ``rec_step``; advances ``rec_ctl`` = (next output step, interval, rows filled, whether the
    track state is recorded too). Returns the row written, -1 where this is not an output
    step. The caller copies its track state."""
    if step != rec_ctl[0]:
        return -1
    r = rec_ctl[2]
    rec_step[r] = step
    nw, nv = force.shape[0], uv.shape[0]
    for w in range(nw):
        rec_out[r, w] = force[w]
        rec_out[r, nw + w] = overlap[w]
    o = 2 * nw
    for j in range(nv):
        rec_out[r, o + j] = uv[j]
        rec_out[r, o + nv + j] = vv[j]
        rec_out[r, o + 2 * nv + j] = av[j]
    rec_ctl[2] = r + 1
    rec_ctl[0] = step + rec_ctl[1]
    return r


@njit(cache=True, fastmath=True)
def record_modal(r, rec_state, er, ei, br, bi, prev_dof, prev_val, prev_n):
    """The modal track state of output row r: eta, b (real and imaginary parts) and the loads
    (count, DOFs, values) that the residual flexibility needs."""
    m = er.shape[0]
    for k in range(m):
        rec_state[r, k] = er[k]
        rec_state[r, m + k] = ei[k]
        rec_state[r, 2 * m + k] = br[k]
        rec_state[r, 3 * m + k] = bi[k]
    o = 4 * m
    nl = prev_n[0]
    nmax = prev_dof.shape[0]
    rec_state[r, o] = nl
    for j in range(nmax):
        rec_state[r, o + 1 + j] = prev_dof[j] if j < nl else -1.0
        rec_state[r, o + 1 + nmax + j] = prev_val[j] if j < nl else 0.0
