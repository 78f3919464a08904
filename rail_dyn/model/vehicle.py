"""The 10-DOF asymmetric vehicle (paper section 2.1, eq. 1, Fig. 1).

DOFs, in the order of eq. 1: ``u_W1, th_W1, u_W2, th_W2, u_B1, th_B1, u_B2, th_B2, u_C, th_C``.
W1/W2: leading/trailing wheelset (bounce, roll); B1/B2: left/right sideframe (bounce, pitch);
C: half car body (bounce, roll). Vertical displacements are positive down; a positive roll
moves the left side down; a positive pitch moves the sideframe's leading end down. Each
suspension is a spring-damper between two points whose displacements are linear in the DOFs,
so K and C are sums of ``k g g^T`` with ``g`` the difference of the two points' vectors.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .params import VehicleParams

__all__ = ["DOF_NAMES", "VehicleMatrices", "vehicle_matrices", "group_matrices", "N_DOF"]

DOF_NAMES = ("u_W1", "th_W1", "u_W2", "th_W2", "u_B1", "th_B1", "u_B2", "th_B2", "u_C", "th_C")
SIDES = (+1.0, -1.0)  # left, right: sign of the lateral arm
N_DOF = len(DOF_NAMES)  # per truck


@dataclass(frozen=True)
class VehicleMatrices:
    M: np.ndarray
    C: np.ndarray
    K: np.ndarray
    gravity: np.ndarray   # (10 k,) weight vector, N (positive down)
    contact: np.ndarray   # (4 k, 10 k): displacement of each wheel's contact point, WHEEL_NAMES
    #                       order truck by truck
    x_offset: np.ndarray  # (4 k,) longitudinal position of each wheel relative to the leading axle

    @property
    def n_trucks(self) -> int:
        return self.contact.shape[0] // 4


def _e(i):
    v = np.zeros(10)
    v[i] = 1.0
    return v


def vehicle_matrices(v: VehicleParams, rail_centre_distance: float) -> VehicleMatrices:
    a = v.truck_wheelbase_m / 2
    bp = v.primary_lateral_spacing_m / 2
    bs = v.secondary_lateral_spacing_m / 2
    bc = rail_centre_distance / 2
    M = np.diag([v.wheelset_mass_kg, v.wheelset_roll_inertia_kg_m2] * 2
                + [v.sideframe_mass_kg, v.sideframe_pitch_inertia_kg_m2] * 2
                + [v.car_body_mass_kg, v.car_body_roll_inertia_kg_m2])
    K = np.zeros((10, 10))
    C = np.zeros((10, 10))

    def spring(g, k, c):
        K[:] += k * np.outer(g, g)
        C[:] += c * np.outer(g, g)

    for w, x_w in ((0, +a), (1, -a)):          # wheelset 1 leads, at +a
        for s, sign in enumerate(SIDES):       # sideframe B1 left, B2 right
            journal = _e(2 * w) + sign * bp * _e(2 * w + 1)
            frame = _e(4 + 2 * s) + x_w * _e(5 + 2 * s)
            spring(journal - frame, v.primary_stiffness_n_per_m, v.primary_damping_n_s_per_m)
    for s, sign in enumerate(SIDES):
        body = _e(8) + sign * bs * _e(9)
        spring(_e(4 + 2 * s) - body, v.secondary_stiffness_n_per_m,
               v.secondary_damping_n_s_per_m)
    g = v.gravity_m_per_s2 * np.array([v.wheelset_mass_kg, 0, v.wheelset_mass_kg, 0,
                                       v.sideframe_mass_kg, 0, v.sideframe_mass_kg, 0,
                                       v.car_body_mass_kg, 0])
    contact = np.array([_e(0) + bc * _e(1), _e(0) - bc * _e(1),
                        _e(2) + bc * _e(3), _e(2) - bc * _e(3)])
    x_offset = np.array([0.0, 0.0, -2 * a, -2 * a])
    return VehicleMatrices(M=M, C=C, K=K, gravity=g, contact=contact, x_offset=x_offset)


def group_matrices(parts) -> VehicleMatrices:
    """Trucks that share the track window, each its own 10-DOF vehicle (block diagonal:
    they interact only through the rails). ``parts``: (VehicleMatrices, offset_m) pairs,
    offset_m the truck's leading axle relative to the group's (<= 0), leading truck first."""
    parts = list(parts)
    if len(parts) == 1 and parts[0][1] == 0.0:
        return parts[0][0]
    k = len(parts)
    n = N_DOF * k
    M, C, K = (np.zeros((n, n)) for _ in range(3))
    G = np.zeros((4 * k, n))
    for i, (vm, _) in enumerate(parts):
        sl = slice(N_DOF * i, N_DOF * (i + 1))
        M[sl, sl], C[sl, sl], K[sl, sl] = vm.M, vm.C, vm.K
        G[4 * i:4 * i + 4, sl] = vm.contact
    return VehicleMatrices(
        M=M, C=C, K=K, gravity=np.concatenate([vm.gravity for vm, _ in parts]), contact=G,
        x_offset=np.concatenate([vm.x_offset + off for vm, off in parts]))
