"""Hertz's elliptical contact of a wheel on a rail: semi-axes, approach and the load law.

The reference the sub-spring contact (``contact.py``) is checked and corrected against. Two
bodies of one steel; relative curvatures A = 1/(2 R_x) along the rail (the wheel's rolling
radius; the rail is straight) and B = 1/(2 R_y) across it (the rail crown; the wheel's
tread is taken as a cone, curvature 0). With semi-axes a (along the rail) and b, a >= b when
A <= B, and e^2 = 1 - b^2/a^2 (Johnson, Contact Mechanics, 1985, section 4.2):

    B / A = ((a/b)^2 E(e) - K(e)) / (K(e) - E(e)),
    a^3   = 3 P (K - E) / (2 pi e^2 A E*),      delta = 3 P K(e) / (2 pi a E*),

with K, E the complete elliptic integrals and 1/E* = 2 (1 - nu^2)/E. So a^2 / delta is a
constant of the geometry (a ~ P^(1/3), delta ~ P^(2/3)), and the load along the rail,
q(x) = int p dy = (pi/2) p0 b (1 - x^2/a^2), is parabolic.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from scipy.optimize import brentq
from scipy.special import ellipe, ellipk

__all__ = ["HertzContact", "hertz_contact"]


@dataclass(frozen=True)
class HertzContact:
    load_n: float
    a_m: float          # semi-axis along the rail
    b_m: float          # semi-axis across it
    approach_m: float   # mutual approach delta of distant points

    @property
    def constant_n_per_m1_5(self) -> float:
        """C_H in P = C_H delta^1.5."""
        return self.load_n / self.approach_m ** 1.5

    @property
    def peak_pressure_pa(self) -> float:
        return 3 * self.load_n / (2 * math.pi * self.a_m * self.b_m)


def hertz_contact(load_n: float, rolling_radius_m: float, crown_radius_m: float,
                  youngs_modulus_pa: float, poisson_ratio: float) -> HertzContact:
    """Hertz's solution for a wheel of ``rolling_radius_m`` on a rail crown of
    ``crown_radius_m``, both of one steel, pressed together by ``load_n``."""
    A, B = 1 / (2 * rolling_radius_m), 1 / (2 * crown_radius_m)
    e_star = youngs_modulus_pa / (2 * (1 - poisson_ratio ** 2))
    if abs(B - A) < 1e-12 * A:  # circular contact: the limit e -> 0
        a = (3 * load_n * rolling_radius_m / (4 * e_star)) ** (1 / 3)
        return HertzContact(load_n, a, a, a * a / rolling_radius_m)
    big, small = max(A, B), min(A, B)

    def ratio(m):  # scipy's parameter m is e^2
        k, e = ellipk(m), ellipe(m)
        return (e / (1 - m) - k) / (k - e) - big / small

    m = brentq(ratio, 1e-12, 1 - 1e-15, xtol=1e-15)
    k, e = ellipk(m), ellipe(m)
    major = (3 * load_n * (k - e) / (2 * math.pi * m * small * e_star)) ** (1 / 3)
    minor = major * math.sqrt(1 - m)
    delta = 3 * load_n * k / (2 * math.pi * major * e_star)
    a, b = (major, minor) if A <= B else (minor, major)
    return HertzContact(load_n, a, b, delta)
