"""Closed-form references for the validation checks. Imports NumPy only, never the model:
each formula is written from its textbook source, so a check compares two independent
computations.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["winkler_deflection", "winkler_beta", "timoshenko_ss_frequency", "euler_ss_frequency",
           "hertz_overlap", "static_wheel_load", "flat_depth", "rounded_flat_depth",
           "series", "track_mass_spring_frequency"]


def series(*k: float) -> float:
    """Springs in series."""
    return 1.0 / sum(1.0 / x for x in k)


def winkler_beta(EI: float, k_per_length: float) -> float:
    """beta = (k / 4 EI)^(1/4) of an Euler-Bernoulli beam on a Winkler foundation."""
    return (k_per_length / (4 * EI)) ** 0.25


def winkler_deflection(x, loads, EI: float, k_per_length: float):
    """Deflection of an infinite EB beam on a Winkler foundation under point loads
    ``loads = [(position, force), ...]`` (Hetenyi 1946; Zimmermann): w = P beta / (2 k)
    exp(-beta r) (cos beta r + sin beta r), r = |x - x_i|."""
    b = winkler_beta(EI, k_per_length)
    x = np.asarray(x, dtype=float)
    w = np.zeros_like(x)
    for xi, p in loads:
        r = b * np.abs(x - xi)
        w += p * b / (2 * k_per_length) * np.exp(-r) * (np.cos(r) + np.sin(r))
    return w


def timoshenko_ss_frequency(L, E, G, rho, A, I, kappa, mode: int = 1) -> float:
    """Exact natural frequency (Hz) of a simply supported Timoshenko beam of span L
    (Timoshenko 1921; Han, Benaroya & Wei, J. Sound Vib. 225 (1999), eq. for the SS case):
    with k = n pi / L the lower root of
    rho^2 I/(kappa G) w^4 - (rho A + rho I k^2 (1 + E/(kappa G))) w^2 + E I k^4 = 0."""
    k = mode * math.pi / L
    a = rho**2 * I / (kappa * G)
    b = -(rho * A + rho * I * k**2 * (1 + E / (kappa * G)))
    c = E * I * k**4
    w2 = (-b - math.sqrt(b * b - 4 * a * c)) / (2 * a)
    return math.sqrt(w2) / (2 * math.pi)


def euler_ss_frequency(L, E, rho, A, I, mode: int = 1) -> float:
    """Natural frequency (Hz) of a simply supported Euler-Bernoulli span."""
    k = mode * math.pi / L
    return k**2 * math.sqrt(E * I / (rho * A)) / (2 * math.pi)


def hertz_overlap(P: float, C: float) -> float:
    """Hertz: P = C d^1.5 -> d."""
    return (P / C) ** (2 / 3)


def static_wheel_load(m_body, m_sideframe, m_wheelset, g) -> float:
    """Weight on one wheel of a symmetric truck under half a car body (statically determinate:
    body on two spring nests, each sideframe on two axle boxes, each wheelset on two wheels)."""
    return g * (m_body / 4 + m_sideframe / 2 + m_wheelset / 2)


def flat_depth(L: float, R: float) -> float:
    """Depth of a fresh flat of chord L (eq. 9): R (1 - cos(asin(L / 2R)))."""
    return R * (1 - math.cos(math.asin(L / (2 * R))))


def rounded_flat_depth(L: float, R: float) -> float:
    """Depth of a rounded (worn) flat of length L: L^2 / (16 R)."""
    return L**2 / (16 * R)


def track_mass_spring_frequency(k: float, m: float) -> float:
    """sqrt(k/m) / 2 pi, Hz."""
    return math.sqrt(k / m) / (2 * math.pi)
