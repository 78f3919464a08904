"""What the wayside sensors read of wheels outside a group's simulated stretch: the
quasi-static reading of their static loads rolling past a track at rest.

A train's groups of trucks are simulated only near the site (``model/passage_plan.py``:
``LEAD_M`` before its first sensor, ``TAIL_M`` beyond its last). Before and after, a group's
wheels still bend the rail under the site: a rail-seat load cell reads the static basin (its
uplift reaches about 4 m from a wheel), a displacement its deflection. This module gives that
reading, so that a sensor's sum over the groups does not step where a group starts or ends.

Quasi-static means the track's static response to the moving static loads: with
u(t) = K^-1 sum_w P_w b(x_w(t)) (b(x): the consistent load vector of a unit point load at x,
eq. 8; K: the track's stiffness) a channel's reading ``Ou u + Ov u' + Oa u''`` is, with
u' = V du/dx and u'' = V^2 d2u/dx2 at the constant speed V,

    reading(t) = sum_w P_w I(x_w(t)),  I(x) = z_u.b(x) + V (z_v.b)'(x) + V^2 (z_a.b)''(x)

and by reciprocity (K symmetric) z = K^-1 O^T: one factorisation of one long fixed track
under the site and one solve a channel give every channel's influence line I on both rails,
tabulated here every ``DX_M`` and read by linear interpolation.

What it leaves out: the group's own dynamics (its wheels' P2 oscillation, a defect's impact)
while outside its stretch, and the window's truncation (the simulated group reads its endless
window, this the long track): at a group's start both are static, and the step between them
measured there is below 1e-4 of a load cell's peak (test_site_statics).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import scipy.sparse.linalg as spla

from ..model.elements.timoshenko_rail import alpha
from ..model.passage_plan import site_extent
from ..model.system import CoupledSystem
from .recording import split_fields, track_channels

__all__ = ["SiteInfluence", "long_track", "REACH_M", "DX_M"]

#: the influence lines are tabulated this far beyond the site's first and last sensor and
#: zero beyond: a load cell's reading of a wheel 8 m away is below 1e-5 of its peak
#: (measured on the paper's track, test_site_statics)
REACH_M = 8.0
#: spacing of the tabulated influence lines (m): their curvature is that of a rail element's
#: cubics, so linear interpolation is exact to ~1e-7 of the peak at 1 mm
DX_M = 1e-3


def long_track(scenario, reach_m: float = REACH_M) -> CoupledSystem:
    """The scenario's track as one fixed track from ``reach_m`` before the site's first sensor
    to ``reach_m`` beyond its last (plus its ``fixed_margin_sleepers``). Its vehicle is only
    there because a CoupledSystem carries one: its wheels are not used."""
    lo, hi = site_extent(scenario)
    lo, hi = lo - reach_m, hi + reach_m
    wb = scenario.vehicle.truck_wheelbase_m
    return CoupledSystem(replace(scenario, track=replace(scenario.track, mode="fixed"),
                                 defects=(), train=None, vehicle_start_m=lo + wb,
                                 distance_m=hi - lo - wb))


@dataclass
class SiteInfluence:
    """Influence lines of the scenario's sensor channels: ``lines[r, i, c]`` the reading of
    channel c per newton of a wheel load on rail r (0 left, 1 right) at ``x0 + i dx``;
    ``fields`` as ``recording.Channels.fields``."""
    x0: float
    dx: float
    lines: np.ndarray
    fields: list

    @classmethod
    def of(cls, scenario, reach_m: float = REACH_M, dx_m: float = DX_M) -> "SiteInfluence":
        """The scenario's sensors on a long fixed track of its own parameters, at its speed."""
        sc = scenario
        sysm = long_track(sc, reach_m)
        lo, hi = site_extent(sc)
        lo, hi = lo - reach_m, hi + reach_m
        j0 = sysm.j0_start
        ch = track_channels(sysm, j0, ("sensors",))
        if ch.missing:
            raise RuntimeError(f"site_statics: sensors outside the long track: {ch.missing}")
        lu = spla.splu(sysm.track.K.tocsc())
        Z = [lu.solve(np.asarray(O.T.todense())) if O.nnz else None
             for O in (ch.Ou, ch.Ov, ch.Oa)]
        n = int(math.floor((hi - lo) / dx_m)) + 1
        x = lo + dx_m * np.arange(n)
        loc = (x - sysm.x_start(j0)) / sysm.h
        e = np.floor(loc).astype(np.int64)
        a, _ = alpha(2 * (loc - e) - 1, sysm.h)          # (8, n): b(x) at the element's DOFs
        V = sc.speed
        lines = np.zeros((2, n, ch.size))
        for r in (0, 1):
            dofs = sysm.elem_dofs[r, e]                   # (n, 8)
            for k, z in enumerate(Z):
                if z is None:
                    continue
                g = np.einsum("jn,njc->nc", a, z[dofs])   # z . b(x)
                for _ in range(k):                        # (V d/dx)^k: u' and u''
                    g = V * np.gradient(g, dx_m, axis=0)
                lines[r] += g
        return cls(lo, dx_m, lines, ch.fields)

    def readings(self, x: np.ndarray, rails: np.ndarray, loads: np.ndarray) -> np.ndarray:
        """(S, C): the channels' reading of wheels at chainages ``x`` (S, W) on ``rails``
        (W,) carrying ``loads`` (W,) N; a wheel beyond the tabulated reach reads nothing."""
        pos = (np.asarray(x, dtype=float) - self.x0) / self.dx
        n = self.lines.shape[1]
        i = np.floor(pos).astype(np.int64)
        inside = (i >= 0) & (i < n - 1)
        f = np.where(inside, pos - i, 0.0)
        i = np.where(inside, i, 0)
        w = np.where(inside, np.asarray(loads, dtype=float)[None, :], 0.0)
        out = np.zeros((pos.shape[0], self.lines.shape[2]))
        for k, r in enumerate(np.asarray(rails)):
            L = self.lines[r]
            out += (w[:, k] * (1 - f[:, k]))[:, None] * L[i[:, k]]
            out += (w[:, k] * f[:, k])[:, None] * L[i[:, k] + 1]
        return out

    def split(self, values: np.ndarray) -> dict:
        """Channel values (S, C) -> {field: (S,) + shape}, as ``Channels.split``."""
        return split_fields(self.fields, values)
