"""Global track matrices: element matrices -> COO triplets -> CSR (paper section 2.2).

``assemble(track, n_units)`` returns :class:`TrackMatrices` with M, C, K and the per-component
stiffness and damping matrices (rail, sleeper, pad, ballast, end dampers) that the receptance
uses for loss-factor damping. Track self-weight is not applied: displacements are measured from
the track at rest under its own weight (the system is linear, so that is a pure offset).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import scipy.sparse as sp

from ..elements import sleeper_beam, supports, timoshenko_rail
from ..params import TrackParams
from .layout import TrackLayout, sleeper_node_y

__all__ = ["TrackMatrices", "assemble", "end_damping", "ballast_springs"]


class _Coo:
    """Triplet accumulator for one sparse matrix."""

    def __init__(self):
        self.rows, self.cols, self.vals = [], [], []

    def add(self, dofs, mat):
        dofs = np.asarray(dofs)
        self.rows.append(np.repeat(dofs, dofs.size))
        self.cols.append(np.tile(dofs, dofs.size))
        self.vals.append(np.asarray(mat, dtype=float).ravel())

    def tocsr(self, n):
        if not self.rows:
            return sp.csr_matrix((n, n))
        return sp.coo_matrix((np.concatenate(self.vals),
                              (np.concatenate(self.rows), np.concatenate(self.cols))),
                             shape=(n, n)).tocsr()


@dataclass(frozen=True)
class TrackMatrices:
    layout: TrackLayout
    M: sp.csr_matrix
    K: sp.csr_matrix
    C: sp.csr_matrix
    parts_K: dict
    parts_C: dict
    element_length: float
    spacing: float


def end_damping(track: TrackParams) -> float:
    """Rail-end damper (N s/m): given, or the shear-wave impedance sqrt(T G A rho A)."""
    if track.end_damping_n_s_per_m is not None:
        return track.end_damping_n_s_per_m
    r = track.rail
    return float(np.sqrt(r.shear_coefficient * r.shear_modulus_pa * r.area_m2
                         * r.density_kg_per_m3 * r.area_m2))


def ballast_springs(track: TrackParams) -> tuple[np.ndarray, np.ndarray]:
    """Stiffness and damping of the 7 ballast springs of one sleeper (N/m, N s/m)."""
    k_tot, c_tot = track.ballast.per_sleeper()
    y = sleeper_node_y(track.sleeper.length_m, track.rail_centre_distance_m)
    if track.ballast.distribution == "equal":
        share = np.full(7, 1 / 7)
    else:
        edges = np.concatenate([[y[0]], 0.5 * (y[1:] + y[:-1]), [y[-1]]])
        share = np.diff(edges) / track.sleeper.length_m
    return k_tot * share, c_tot * share


def assemble(track: TrackParams, n_units: int) -> TrackMatrices:
    """Assemble the window of ``n_units`` units."""
    n_e = track.elements_per_bay
    lay = TrackLayout(n_units, n_e)
    n = lay.n_dof
    a = track.sleeper.spacing_m
    h = a / n_e
    r = track.rail
    parts = {name: _Coo() for name in ("M", "K_rail", "K_sleeper", "K_pad", "K_ballast",
                                       "C_pad", "C_ballast", "C_end")}

    # rails: elements_per_bay elements a unit (the paper's 4), eqs. 5-6
    ke = timoshenko_rail.stiffness(h, r.youngs_modulus_pa, r.shear_modulus_pa, r.area_m2,
                                   r.second_moment_m4, r.shear_coefficient)
    me = timoshenko_rail.mass(h, r.density_kg_per_m3, r.area_m2, r.second_moment_m4)
    for rail in (0, 1):
        for e in range(n_e * n_units):
            dofs = lay.element_dofs(rail, e)
            parts["K_rail"].add(dofs, ke)
            parts["M"].add(dofs, me)

    # sleepers: 6 Euler-Bernoulli elements, rigid-rotation inertia at the seats
    sl = track.sleeper
    y = sleeper_node_y(sl.length_m, track.rail_centre_distance_m)
    m_per_len = sl.mass_kg / sl.length_m
    j_psi = 0.5 * sl.mass_kg * (sl.width_m**2 + sl.depth_m**2) / 12
    kb, cb = ballast_springs(track)
    rot = sl.width_m**2 / 12  # ballast under the sleeper width resists psi
    for u in range(n_units):
        for k in range(6):
            L = y[k + 1] - y[k]
            dofs = np.concatenate([lay.sleeper[u, k], lay.sleeper[u, k + 1]])
            parts["K_sleeper"].add(dofs, sleeper_beam.stiffness(
                L, sl.effective_bending_stiffness_n_m2))
            parts["M"].add(dofs, sleeper_beam.mass(L, m_per_len))
        for k in range(7):
            parts["K_ballast"].add([lay.sleeper[u, k, 0]], [[kb[k]]])
            parts["C_ballast"].add([lay.sleeper[u, k, 0]], [[cb[k]]])
        for side in (0, 1):
            seat = lay.seat_nodes[side]
            parts["M"].add([lay.psi[u, side]], [[j_psi]])
            parts["K_ballast"].add([lay.psi[u, side]], [[kb[seat] * rot]])
            parts["C_ballast"].add([lay.psi[u, side]], [[cb[seat] * rot]])

    # pads between rail and rail seat, eqs. 5 and 7 (foundation terms)
    pad = track.pad
    c_pad = pad.effective_damping_n_s_per_m
    reach = max(1, math.ceil(pad.length_m / 2 / h - 1e-9))  # elements each side the pad covers
    for u in range(n_units):
        node_s = lay.sleeper_node(u)
        for rail in (0, 1):
            seat_dofs = [lay.seat_w(u, rail), lay.psi[u, rail]]
            if pad.model == "point":
                dofs = np.concatenate([lay.element_dofs(rail, node_s), seat_dofs])
                parts["K_pad"].add(dofs, supports.point_pad(h, 0.0, pad.stiffness_n_per_m))
                parts["C_pad"].add(dofs, supports.point_pad(h, 0.0, c_pad))
                continue
            kf = pad.stiffness_n_per_m / pad.length_m
            cf = c_pad / pad.length_m
            half = pad.length_m / 2
            for e in range(node_s - reach, node_s + reach):  # the sleeper at local x_s
                x_s = (node_s - e) * h
                xa, xb = max(0.0, x_s - half), min(h, x_s + half)
                dofs = np.concatenate([lay.element_dofs(rail, e), seat_dofs])
                parts["K_pad"].add(dofs, supports.distributed_pad(h, xa, xb, x_s, kf))
                parts["C_pad"].add(dofs, supports.distributed_pad(h, xa, xb, x_s, cf))

    # viscous dampers on the vertical DOF at both rail ends (Fig. 4)
    c_end = end_damping(track)
    for rail in (0, 1):
        for node in (0, lay.n_nodes - 1):
            parts["C_end"].add([lay.rail[rail, node, 0]], [[c_end]])

    mats = {name: coo.tocsr(n) for name, coo in parts.items()}
    parts_K = {k[2:]: v for k, v in mats.items() if k.startswith("K_")}
    parts_C = {k[2:]: v for k, v in mats.items() if k.startswith("C_")}
    K = sum(parts_K.values())
    C = sum(parts_C.values())
    K, C = 0.5 * (K + K.T), 0.5 * (C + C.T)  # exact symmetry for the banded Cholesky
    mats["M"] = 0.5 * (mats["M"] + mats["M"].T)
    return TrackMatrices(layout=lay, M=mats["M"], K=K.tocsr(), C=C.tocsr(), parts_K=parts_K,
                         parts_C=parts_C, element_length=h, spacing=a)
