"""Adaptive distributed sub-spring wheel/rail contact (paper section 2.3, Fig. 5).

Equal linear sub-springs, ``spring_spacing_m`` apart along the rail, cover +-half_window about
each wheel centre. The compression of each is the overlap of the undeformed wheel (with its
defects) and the rail surface (deflection + rail defects):

    delta(s) = u_wheel - u_rail(x + s) - d_rail(x + s) - g_wheel(s),

``g_wheel(s) = R - h(s)`` the height of the wheel surface above its lowest circle point at
longitudinal offset s. The force is the sum of ``k_s max(delta, 0)``; a negative overlap is
separation (no force). For a round wheel the overlap area grows as delta^1.5, i.e. Hertz's law;
``k_s`` is calibrated so that the discrete sum equals Hertz, P = C_H delta^1.5, at the static
wheel load.

The round profile's patch is sqrt(2 R delta) long each side, 1.35x Hertz's semi-axis for the
paper's wheel and rail (``hertz.py``). ``profile_factor`` f scales the round profile the bed
sees, R - h -> f (R - h): f = 2 R delta / a^2 gives Hertz's length and Hertz's parabolic load
along the rail at every load (``contact.patch: hertz``); defects add their true deviation.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .defects import RailSurface, WheelSurface
from .elements.timoshenko_rail import alpha
from .hertz import HertzContact, hertz_contact
from .params import ContactParams, TrackParams, VehicleParams

#: the longest time step, as a fraction of 1/omega_c (:func:`step_limit_s`). The contact is
#: explicit between the track and vehicle steps (paper Fig. 7), so it is only conditionally
#: stable: measured (wayside and paper cases, 54-160 km/h, round wheels and the paper's flat)
#: peaks within 0.2 % of the default dt's up to 0.75/omega_c, a few % off near 1/omega_c and
#: growing without bound beyond it (1,130 kN on round wheels at 1e-4 s)
DT_CONTACT_FRACTION = 0.75


# ---- what the contact's parameters, the vehicle and the rail imply (derived by the
# contact, not by the scenario)
def half_window(contact: ContactParams, wheel_defects) -> float:
    """The sub-spring half window (m): ``contact.half_window_m``, or by default 30 mm widened
    to half the longest localised wheel defect (flat, shelling) + 20 mm."""
    if contact.half_window_m is not None:
        return contact.half_window_m
    longest = max((d.length_m for d in wheel_defects if hasattr(d, "first_contact_m")),
                  default=0.0)
    return max(0.03, longest / 2 + 0.02)


def static_hertz(vehicle: VehicleParams, contact: ContactParams,
                 track: TrackParams) -> HertzContact:
    """Hertz's ellipse at the static wheel load (wheel and rail of the rail's steel)."""
    rail = track.rail
    nu = rail.youngs_modulus_pa / (2 * rail.shear_modulus_pa) - 1
    return hertz_contact(vehicle.static_wheel_load(), vehicle.wheel_radius_m,
                         contact.rail_crown_radius_m, rail.youngs_modulus_pa, nu)


def profile_factor(vehicle: VehicleParams, contact: ContactParams, track: TrackParams) -> float:
    """Factor on the wheel profile's height above its lowest point that the sub-spring bed
    sees (``contact.patch``): 1 for 'winkler'; for 'hertz' 2 R delta_0 / a^2, which makes the
    bed's half-length sqrt(2 R delta / factor) Hertz's semi-axis a at the static load, and so
    at every load (a^2 / delta is a constant of the geometry); delta_0 = (P / C_H)^(2/3) is
    the model's own approach."""
    if contact.patch == "winkler":
        return 1.0
    P = vehicle.static_wheel_load()
    d0 = (P / contact.hertz_constant_n_per_m1_5) ** (2 / 3)
    return 2 * vehicle.wheel_radius_m * d0 / static_hertz(vehicle, contact, track).a_m ** 2


def step_limit_s(vehicle: VehicleParams, contact: ContactParams, track: TrackParams) -> float:
    """The longest stable and accurate time step: ``DT_CONTACT_FRACTION / omega_c`` with
    omega_c = sqrt(k_H / m_e), the contact's linearised Hertz stiffness at the static load
    (k_H = 1.5 C_H^(2/3) P^(1/3)) against the mass of one rail element (rho A h, h = a sleeper
    spacing over elements_per_bay, the beam element the wheel loads)."""
    P = vehicle.static_wheel_load()
    k_h = 1.5 * contact.hertz_constant_n_per_m1_5 ** (2 / 3) * P ** (1 / 3)
    m_e = track.rail.mass_per_length * track.sleeper.spacing_m / track.elements_per_bay
    return DT_CONTACT_FRACTION / math.sqrt(k_h / m_e)


__all__ = ["ContactModel", "ContactState", "RAIL_OF_WHEEL", "rail_of_wheel", "half_window",
           "static_hertz", "profile_factor", "step_limit_s", "DT_CONTACT_FRACTION"]

#: rail (0 left, 1 right) under each wheel, WHEEL_NAMES order
RAIL_OF_WHEEL = np.array([0, 1, 0, 1])


def rail_of_wheel(n_wheels: int) -> np.ndarray:
    """The rail under each of ``n_wheels`` wheels (trucks in a row: left, right, ...)."""
    return np.tile(RAIL_OF_WHEEL[:2], n_wheels // 2)


#: Hermite cubics of eq. 4 as polynomials in xi: N_j(xi) = sum_p _POW[p, j] xi^p, with the
#: slope columns divided by h (multiply by h at use). Columns: u_n, u'_n, u_n+1, u'_n+1.
_POW = np.array([[0.5, 1 / 8, 0.5, -1 / 8],
                 [-0.75, -1 / 8, 0.75, -1 / 8],
                 [0.0, -1 / 8, 0.0, 1 / 8],
                 [0.25, 1 / 8, -0.25, 1 / 8]])
_U_SLOTS = np.array([0, 2, 4, 6])  # the u-DOFs among an element's 8 (eq. 2 order)


def hermite_powers(h: float) -> np.ndarray:
    """(4 powers, 4 u-DOFs) matrix of the u-interpolation of a rail element of length h."""
    return _POW * np.array([1.0, h, 1.0, h])


@dataclass
class ContactState:
    # per wheel (4 a truck, WHEEL_NAMES order truck by truck):
    force: np.ndarray           # (w,) N, compression positive
    overlap_centre: np.ndarray  # (w,) m, overlap at the wheel centre line (negative: gap)
    spring_force: np.ndarray    # (w, n) N
    element: np.ndarray         # (w, n) rail element of each sub-spring
    xi: np.ndarray              # (w, n) its local coordinate in [-1, 1]
    u_dofs: np.ndarray          # (w, 2, 4) u-DOFs of the (at most two) elements under a wheel
    moments: np.ndarray         # (w, 2, 4) sum f xi^p for p = 0..3 on those elements
    pow_h: np.ndarray           # (4, 4) hermite_powers(h)
    elem_dofs: np.ndarray       # (2, n_el, 8) DOF table, for the point-wise view

    @property
    def active(self) -> np.ndarray:
        return self.spring_force > 0

    def rail_load(self, n_dof: int) -> np.ndarray:
        """Consistent nodal forces on the track (eq. 8 for point loads), positive down:
        F_j = sum_k f_k N_j(xi_k) = sum_p P[p, j] sum_k f_k xi_k^p."""
        nodal = self.moments @ self.pow_h                      # (4, 2, 4)
        return np.bincount(self.u_dofs.ravel(), weights=nodal.ravel(), minlength=n_dof)

    def point_view(self, wheel: int, mask: np.ndarray):
        """(dofs (m, 8), alpha (m, 8)) of the sub-springs of ``wheel`` selected by ``mask``."""
        e = self.element[wheel, mask]
        h = self.pow_h[0, 1] * 8  # slope column carries h/8
        a, _ = alpha(self.xi[wheel, mask], h)
        return self.elem_dofs[RAIL_OF_WHEEL[wheel % 2], e], a.T

    def centre_view(self, centre: int):
        """(dofs (w, 8), alpha (w, 8)) interpolating each rail under its wheel's centre."""
        e = self.element[:, centre]
        a, _ = alpha(self.xi[:, centre], self.pow_h[0, 1] * 8)
        return self.elem_dofs[rail_of_wheel(e.size), e], a.T


class ContactModel:
    """Sub-spring contact for the wheels (4 a truck) over the current track window.

    ``static_load``: the static wheel load (N), one for all wheels or one per wheel (trucks of
    loaded and empty cars): the sub-springs of each wheel are calibrated at its own."""

    def __init__(self, radius: float, spacing: float, half_window: float, hertz: float,
                 static_load, wheels: list[WheelSurface], rails: list[RailSurface],
                 profile_factor: float = 1.0):
        n_half = int(math.ceil(half_window / spacing))
        self.s = np.arange(-n_half, n_half + 1) * spacing
        self.R = radius
        # the bed sees the round profile scaled by profile_factor (contact.patch 'hertz':
        # Hertz's patch length); a defect's deviation from round is added as it is
        self.round_gap = radius - np.sqrt(radius**2 - self.s**2)
        self.profile_factor = profile_factor
        self.circle_gap = profile_factor * self.round_gap
        self.wheels = wheels
        self.rails = rails
        self.hertz = hertz
        # calibration at the static load on a rigid rail, paper section 2.3
        d0 = (np.asarray(static_load, dtype=float) / hertz) ** (2 / 3)
        self.static_overlap = d0
        self.k_spring = static_load / np.maximum(d0[..., None] - self.circle_gap, 0).sum(-1)
        self.centre = n_half
        self.rail_of_wheel = rail_of_wheel(len(wheels))

    def rigid_rail_patch(self, load: float) -> tuple[float, np.ndarray]:
        """(approach, sub-spring forces) of a round wheel pressed by ``load`` (N) on a rigid,
        smooth rail: the patch and its load along the rail, to set against Hertz's."""
        gap = self.circle_gap

        def force(d):
            return self.k_spring * np.maximum(d - gap, 0.0).sum()

        lo, hi = 0.0, self.static_overlap
        while force(hi) < load:
            hi *= 2
        for _ in range(200):  # bisection: force is monotonic in the approach
            mid = 0.5 * (lo + hi)
            lo, hi = (mid, hi) if force(mid) < load else (lo, mid)
        d = 0.5 * (lo + hi)
        return d, self.k_spring * np.maximum(d - gap, 0.0)

    def wheel_gap(self, i: int, theta: float) -> np.ndarray:
        """g_wheel(s) of wheel i at rolled angle theta (rad)."""
        surf = self.wheels[i]
        if surf.empty or not surf.near(theta, self.s[-1] / self.R):
            return self.circle_gap
        return self.wheel_gap_many(i, np.array([theta]))[0]

    def wheel_gap_many(self, i: int, thetas: np.ndarray) -> np.ndarray:
        """:meth:`wheel_gap` for many rolled angles at once: (len(thetas), n)."""
        surf = self.wheels[i]
        R, s = self.R, self.s
        th = np.asarray(thetas, dtype=float)[:, None]
        dev = surf.deviation(th + np.arcsin(s / R)[None, :])
        gap = np.broadcast_to(R - np.sqrt(np.maximum(R**2 - s**2, 0.0)), dev.shape).copy()
        # a point where the surface is round stays on its ray: iterate only the others
        ii, jj = np.nonzero(dev)
        if ii.size:
            th_d, s_d, r = th[ii, 0], s[jj], R + dev[ii, jj]
            for _ in range(2):  # fixed point on the polar ray: s = r(phi) sin(psi)
                psi = np.arcsin(np.clip(s_d / r, -1, 1))
                r = R + surf.deviation(th_d + psi)
            gap[ii, jj] = R - np.sqrt(np.maximum(r**2 - s_d**2, 0.0))
        if self.profile_factor != 1.0:
            gap += (self.profile_factor - 1.0) * self.round_gap
        return gap

    def evaluate(self, x_wheel, theta, u_wheel, u_track, x_start, h, elem_dofs) -> ContactState:
        """Contact of the wheels at ground positions ``x_wheel`` (m) and rolled angles
        ``theta`` (rad), wheel contact-point displacements ``u_wheel`` (m, down) and track
        displacement vector ``u_track``; the window starts at ground ``x_start`` with rail
        elements of length ``h``; ``elem_dofs[rail]`` is the (n_elements, 8) DOF table.

        The sub-springs under one wheel span at most two rail elements (window < h), so the
        rail deflection is evaluated from those elements' polynomial coefficients (Horner).
        """
        x = x_wheel[:, None] + self.s[None, :]                    # (w, n)
        loc = (x - x_start) / h
        n_el = elem_dofs.shape[1]
        e_first = np.clip(np.floor(loc[:, 0]).astype(np.int64), 0, n_el - 2)
        e = np.clip(np.floor(loc).astype(np.int64), e_first[:, None], e_first[:, None] + 1)
        xi = 2.0 * (loc - e) - 1.0
        pair = e_first[:, None] + np.arange(2)                    # (4, 2)
        u_dofs = elem_dofs[self.rail_of_wheel[:, None], pair][:, :, _U_SLOTS]   # (w, 2, 4)
        pw = hermite_powers(h)
        coef = u_track[u_dofs] @ pw.T                             # (4, 2, 4 powers)
        which = e - e_first[:, None]                              # (4, n) in {0, 1}
        c = np.where(which[..., None] == 0, coef[:, :1, :], coef[:, 1:, :])  # (4, n, 4)
        u_rail = ((c[..., 3] * xi + c[..., 2]) * xi + c[..., 1]) * xi + c[..., 0]
        overlap = u_wheel[:, None] - u_rail
        for i in range(x.shape[0]):
            rail = self.rails[self.rail_of_wheel[i]]
            if not rail.empty:
                overlap[i] -= rail.depth(x[i])
            overlap[i] -= self.wheel_gap(i, theta[i])
        f = np.maximum(overlap, 0.0) * np.reshape(self.k_spring, (-1, 1))
        # force moments sum f xi^p on each of the two elements, for the consistent load
        f0 = np.where(which == 0, f, 0.0)
        f1 = f - f0
        powers = np.stack([np.ones_like(xi), xi, xi * xi, xi * xi * xi], -1)  # (4, n, 4)
        moments = np.stack([np.einsum("wn,wnp->wp", f0, powers),
                            np.einsum("wn,wnp->wp", f1, powers)], 1)         # (4, 2, 4)
        return ContactState(force=f.sum(1), overlap_centre=overlap[:, self.centre],
                            spring_force=f, element=e, xi=xi, u_dofs=u_dofs, moments=moments,
                            pow_h=pw, elem_dofs=elem_dofs)
