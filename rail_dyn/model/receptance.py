"""Point receptance of the track from the same FE matrices (frequency domain).

H(f) = u / F at a rail point for a harmonic unit force there: solve
``(K* + i w C - w^2 M) x = e`` at each frequency, with K* = K (viscous damping, the matrices the
time stepping uses) or, with ``damping="loss_factor"``, K* = K_rail + K_sleeper +
K_pad (1 + i eta_pad) + K_ballast (1 + i eta_ballast) and only the rail-end dampers viscous.
"""

from __future__ import annotations

from typing import Mapping, Optional

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from .errors import ScenarioError
from .scenario import Scenario
from .track import assemble

__all__ = ["receptance", "DEFAULT_LOSS_FACTORS"]

#: typical loss factors (Thompson, 'Railway noise and vibration', 2009: pads 0.1-0.3,
#: ballast ~1.0)
DEFAULT_LOSS_FACTORS = {"pad": 0.25, "ballast": 1.0}


def receptance(scenario: Scenario, frequencies, position: str = "midspan", rail: str = "left",
               n_sleepers: Optional[int] = None, damping: str = "viscous",
               loss_factors: Optional[Mapping[str, float]] = None) -> np.ndarray:
    """Complex point receptance (m/N) at ``frequencies`` (Hz).

    Args:
        scenario: its track parameters are used.
        frequencies: array of frequencies, Hz, > 0.
        position: "midspan" (between the two middle sleepers) or "sleeper" (above the middle
            sleeper) of the track.
        rail: "left" or "right": force and response on that rail; "both": equal in-phase forces
            on both rails, response of the left.
        n_sleepers: track length in sleepers (default: the scenario's window); ends carry the
            rail-end dampers.
        damping: "viscous" or "loss_factor".
        loss_factors: {"pad": eta, "ballast": eta} for ``damping="loss_factor"``.

    Raises:
        ScenarioError: a bad choice or frequency.
    """
    f = np.atleast_1d(np.asarray(frequencies, dtype=float))
    if not np.all(np.isfinite(f)) or np.any(f <= 0):
        raise ScenarioError("frequencies: expected finite values > 0 Hz")
    for name, val, allowed in (("position", position, ("midspan", "sleeper")),
                               ("rail", rail, ("left", "right", "both")),
                               ("damping", damping, ("viscous", "loss_factor"))):
        if val not in allowed:
            raise ScenarioError(f"{name}: got {val!r}; allowed: {', '.join(allowed)}")
    n = n_sleepers or scenario.track.window_sleepers
    if n < 4:
        raise ScenarioError(f"n_sleepers: got {n}; allowed: >= 4")
    tm = assemble(scenario.track, n)
    lay = tm.layout
    mid = n // 2
    node = lay.sleeper_node(mid) if position == "sleeper" else lay.sleeper_node(mid) - \
        lay.elements_per_bay // 2
    rails = (0, 1) if rail == "both" else ((0,) if rail == "left" else (1,))
    e = np.zeros(lay.n_dof)
    for r in rails:
        e[lay.rail[r, node, 0]] = 1.0
    out_dof = lay.rail[rails[0], node, 0]
    if damping == "viscous":
        Kc, C = tm.K.astype(complex), tm.C
    else:
        eta = dict(DEFAULT_LOSS_FACTORS, **(loss_factors or {}))
        pk = tm.parts_K
        Kc = (pk["rail"] + pk["sleeper"] + (1 + 1j * eta["pad"]) * pk["pad"]
              + (1 + 1j * eta["ballast"]) * pk["ballast"])
        C = tm.parts_C["end"]
    out = np.empty(f.size, dtype=complex)
    for i, fi in enumerate(f):
        w = 2 * np.pi * fi
        A = sp.csc_matrix(Kc + 1j * w * C - w**2 * tm.M)
        out[i] = spla.spsolve(A, e)[out_dof]
    return out
