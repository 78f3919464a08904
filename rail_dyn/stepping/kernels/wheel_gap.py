"""The wheel gap of ``model.contact.ContactModel.wheel_gap_many`` in one numba loop: the radius
deviation of ``defects.WheelSurface.deviation`` and the fixed point on the polar ray, point by
point instead of a dozen array passes. The numba kernels' geometry (``Simulation._geometry``)
uses it; an out-of-round wheel needs it at every step (24 % of a train's stepping
was these passes). Same equations and order of operations as the NumPy code, which stays the
reference (and the path without numba); a test holds the two to 1e-13 m."""

import math

import numpy as np
from numba import njit

__all__ = ["compiled_wheel_gap"]


def compiled_wheel_gap(contact, i: int, thetas: np.ndarray) -> np.ndarray:
    """``contact.wheel_gap_many(i, thetas)`` (a ``ContactModel``), compiled: (len(thetas), n)."""
    local, table = contact.wheels[i].packed()
    th = np.ascontiguousarray(thetas, dtype=float)
    out = np.empty((th.size, contact.s.size))
    wheel_gap_many(th, contact.s, float(contact.R), local, table, float(contact.profile_factor),
                   contact.round_gap, out)
    return out


# _taper and _deviation are inlined into the loop over points (numba's inline="always": the
# same operations in the same order, so the same numbers): an out-of-round wheel's gap at
# 343 sub-springs (a train's window, sized by its longest flat) went from 58.6 to 38.0 us a
# step (measured), the call with its five array arguments having cost a third of it.

#: packed local defects, a row each: (kind, centre angle rad, a, b, c)
#: flat: kind 0 fresh / 1 rounded, a = phi_f (half angle), b = depth (rounded);
#: shelling: kind 2, a = length m, b = depth m, c = edge fraction
FRESH, ROUNDED, SHELLING = 0.0, 1.0, 2.0


@njit(cache=True, fastmath=False, inline="always")
def _taper(u, edge):
    a = abs(u)
    out = 1.0 if a <= 0.5 else 0.0
    if edge > 0 and a > 0.5 - edge and a <= 0.5:
        out = 0.5 * (1 + math.cos(math.pi * (a - 0.5 + edge) / edge))
    return out


@njit(cache=True, fastmath=False, inline="always")
def _deviation(th_wrapped, psi, R, local, rel0, near, table):
    """dr (m) at material angle th + psi: ``WheelSurface.deviation`` for one point, with the
    defects' angles from the wheel's roll ``rel0`` (wrapped to [-pi, pi)) and the roll
    wrapped to [0, 2 pi) worked out once a step: a defect not ``near`` the contact window
    contributes nothing, and near one rel0 + psi needs no wrapping."""
    out = 0.0
    for j in range(local.shape[0]):
        if not near[j]:
            continue
        kind = local[j, 0]
        rel = rel0[j] + psi
        if kind == FRESH:
            if abs(rel) < local[j, 2]:  # eq. 9: r = R cos(phi_f) / cos(phi)
                out += R * math.cos(local[j, 2]) / math.cos(rel) - R
        elif kind == ROUNDED:
            if abs(rel) < local[j, 2]:
                out += -0.5 * local[j, 3] * (1 + math.cos(math.pi * rel / local[j, 2]))
        else:
            out -= local[j, 3] * _taper(rel * R / local[j, 2], local[j, 4] * 1.0)
    if table.shape[0] > 0:
        n = table.shape[0] - 1
        pos = (th_wrapped + psi) * (n / (2 * math.pi))
        if pos >= n:
            pos -= n
        elif pos < 0:
            pos += n
        i = min(np.int64(pos), n - 1)
        f = pos - i
        out += table[i] * (1 - f) + table[i + 1] * f
    return out


@njit(cache=True, fastmath=False)
def wheel_gap_many(thetas, s, R, local, table, profile_factor, round_gap, out):
    """out[k, j]: the gap at sub-spring s[j] of the wheel rolled by thetas[k]."""
    two_pi = 2 * math.pi
    ns, nl = s.shape[0], local.shape[0]
    psi0 = np.empty(ns)
    circle = np.empty(ns)
    for j in range(ns):
        psi0[j] = math.asin(s[j] / R)
        circle[j] = R - math.sqrt(max(R * R - s[j] * s[j], 0.0))
    # a defect is near when its edge is within the window's angle (+ margin for the ray)
    reach = np.empty(nl)
    for j in range(nl):
        half = local[j, 2] if local[j, 0] != SHELLING else 0.5 * local[j, 2] / R
        reach[j] = half + 2 * abs(psi0[0]) + 0.01
    rel0 = np.empty(nl)
    near = np.zeros(nl, dtype=np.bool_)
    for k in range(thetas.shape[0]):
        th = thetas[k]
        th_w = th % two_pi
        any_near = table.shape[0] > 0
        for j in range(nl):
            rel0[j] = (th - local[j, 1] + math.pi) % two_pi - math.pi
            near[j] = abs(rel0[j]) < reach[j]
            any_near = any_near or near[j]
        for j in range(ns):
            gap = circle[j]
            if any_near:
                dev = _deviation(th_w, psi0[j], R, local, rel0, near, table)
                if dev != 0.0:  # a point where the surface is round stays on its ray
                    sj = s[j]
                    r = R + dev
                    for _ in range(2):  # fixed point on the polar ray: s = r(phi) sin(psi)
                        psi = math.asin(min(max(sj / r, -1.0), 1.0))
                        r = R + _deviation(th_w, psi, R, local, rel0, near, table)
                    gap = R - math.sqrt(max(r * r - sj * sj, 0.0))
            if profile_factor != 1.0:
                gap += (profile_factor - 1.0) * round_gap[j]
            out[k, j] = gap
