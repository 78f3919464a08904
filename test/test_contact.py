"""Sub-spring contact against Hertz and the defect geometries against their formulas."""

import math

import numpy as np
import pytest

from rail_dyn import load_scenario
from rail_dyn.model.contact import ContactModel, half_window
from rail_dyn.model.params import have_numba
from rail_dyn.model.hertz import hertz_contact
from rail_dyn.model.system import CoupledSystem
from rail_dyn.model.defects import (CrushedHead, RailJoint, RailRoughness, RailSurface,
                                    WheelFlat, WheelSurface, fra_psd, GAP_DEPTH_M)
from rail_dyn.validation import analytic as an

R, C_H, P0 = 0.4572, 0.9e11, 148376.25


def rigid_force(model, overlap, theta=0.0, wheel=0):
    """Contact force of a wheel pressed ``overlap`` into a rigid, straight rail."""
    g = model.wheel_gap(wheel, theta)
    return model.k_spring * np.maximum(overlap - g, 0).sum()


def make(defects=(), rails=((), ())):
    wheels = [WheelSurface(R, list(defects) if i == 0 else []) for i in range(4)]
    return ContactModel(R, 0.25e-3, 0.045, C_H, P0, wheels, [RailSurface(list(r)) for r in rails])


def test_calibrated_to_hertz_at_static_load():
    m = make()
    d0 = an.hertz_overlap(P0, C_H)
    assert rigid_force(m, d0) == pytest.approx(P0, rel=1e-12)


@pytest.mark.parametrize("factor", [0.3, 0.5, 2.0, 3.0])
def test_round_wheel_follows_hertz_law(factor):
    """The overlap area of a circle grows as d^1.5: Hertz at every load, not only the
    calibration point (discretisation error < 1%)."""
    m = make()
    d = an.hertz_overlap(factor * P0, C_H)
    assert rigid_force(m, d) == pytest.approx(factor * P0, rel=0.01)


def test_fresh_flat_gap_is_the_chord():
    L = 0.05
    flat = WheelFlat(type="wheel_flat", wheel="w1_left", length_m=L, first_contact_m=0.0)
    m = make([flat])
    g = m.wheel_gap(0, 0.0)  # flat centred on the contact point
    depth = an.flat_depth(L, R)
    # on the chord the wheel surface is straight, ``depth`` above the circle's lowest point
    s = m.s
    on_chord = np.abs(s) < 0.9 * L / 2
    assert np.allclose(g[on_chord], depth, atol=1e-9)
    assert depth == pytest.approx(L**2 / (8 * R), rel=0.01)
    far = np.abs(s) > L / 2 + 1e-3
    assert np.allclose(g[far], R - np.sqrt(R**2 - s[far] ** 2), atol=1e-12)


def test_rounded_flat_depth():
    L = 0.05
    flat = WheelFlat(type="wheel_flat", wheel="w1_left", length_m=L, first_contact_m=0.3,
                     shape="rounded")
    surf = WheelSurface(R, [flat])
    dr = surf.deviation(np.array([0.3 / R]))
    assert -dr[0] == pytest.approx(an.rounded_flat_depth(L, R), rel=1e-12)


def test_flat_returns_once_per_revolution():
    flat = WheelFlat(type="wheel_flat", wheel="w1_left", length_m=0.05, first_contact_m=0.2)
    surf = WheelSurface(R, [flat])
    circ = 2 * math.pi * R
    phi = (np.array([0.2, 0.2 + circ, 0.2 + 2 * circ])) / R
    assert np.allclose(surf.deviation(phi), surf.deviation(phi[:1]))
    assert surf.deviation(np.array([(0.2 + 0.1) / R]))[0] == 0.0


def test_rail_defects_geometry():
    ch = CrushedHead(type="crushed_head", rail="right", position_m=1.5, length_m=0.3,
                     depth_m=1e-3)
    jt = RailJoint(type="rail_joint", rail="left", position_m=3.0, gap_m=0.01,
                   dip_depth_m=1e-3, dip_length_m=0.5)
    assert RailSurface([ch]).depth(np.array([1.5, 1.35, 1.2]))[0] == pytest.approx(1e-3)
    assert RailSurface([ch]).depth(np.array([1.5, 1.35, 1.2]))[2] == 0.0
    d = RailSurface([jt]).depth(np.array([3.0, 3.005 + 0.25, 3.6]))
    assert d[0] == GAP_DEPTH_M
    assert d[1] == pytest.approx(0.5e-3)
    assert d[2] == 0.0


def test_roughness_is_seeded_and_follows_the_spectrum():
    kw = dict(type="rail_roughness", rail="left", start_m=0.0, end_m=200.0, fra_class=4,
              min_wavelength_m=0.5, max_wavelength_m=20.0, n_components=400)
    a = RailSurface([RailRoughness(seed=1, **kw)]).depth(np.linspace(0, 200, 20001))
    b = RailSurface([RailRoughness(seed=1, **kw)]).depth(np.linspace(0, 200, 20001))
    c = RailSurface([RailRoughness(seed=2, **kw)]).depth(np.linspace(0, 200, 20001))
    assert np.array_equal(a, b) and not np.allclose(a, c)
    w = np.geomspace(2 * np.pi / 20.0, 2 * np.pi / 0.5, 20001)
    trapz = np.trapezoid if hasattr(np, "trapezoid") else np.trapz  # NumPy 2 / 1.26
    var = trapz(fra_psd(w, 4), w)
    assert a.var() == pytest.approx(var, rel=0.25)  # one realisation: within 25%
    assert a.min() >= 0  # a depth below the nominal top


def test_separation_gives_zero_force():
    m = make()
    assert rigid_force(m, -1e-4) == 0.0


def test_scenario_window_grows_with_long_flats():
    sc = load_scenario("paper_wheel_flat", {"defects.0.length_m": 0.1})
    assert half_window(sc.contact, sc.defects) == pytest.approx(0.07)


# ---- the contact patch against Hertz (contact.patch)

def test_hertz_ellipse_reduces_to_the_circle_and_matches_the_model_constant():
    """hertz.py: the circular limit is a^3 = 3PR/(4E*); the ellipse's axis ratio follows
    Greenwood's (1997) closed approximation b/a ~ (A/B)^(2/3) within 1%; and the paper's
    wheel on a 254 mm crown gives the C_H the model assumes (0.9e11) within 2%."""
    E, nu, P = 207e9, 0.3, 1e5
    e_star = E / (2 * (1 - nu**2))
    c = hertz_contact(P, 0.3, 0.3, E, nu)
    assert c.a_m == pytest.approx((3 * P * 0.3 / (4 * e_star)) ** (1 / 3), rel=1e-12)
    near = hertz_contact(P, 0.3, 0.3 * (1 + 1e-4), E, nu)
    assert near.a_m == pytest.approx(c.a_m, rel=1e-3)
    assert near.approach_m == pytest.approx(c.approach_m, rel=1e-3)
    el = hertz_contact(P, R, 0.254, E, nu)
    assert el.b_m / el.a_m == pytest.approx((0.254 / R) ** (2 / 3), rel=0.01)
    assert el.constant_n_per_m1_5 == pytest.approx(C_H, rel=0.02)
    # Hertz's own load law: the approach grows as P^(2/3), the semi-axes as P^(1/3)
    twice = hertz_contact(2 * P, R, 0.254, E, nu)
    assert twice.approach_m / el.approach_m == pytest.approx(2 ** (2 / 3), rel=1e-9)
    assert twice.a_m / el.a_m == pytest.approx(2 ** (1 / 3), rel=1e-9)


def _patch(patch, load):
    sc = load_scenario("paper_steady_state", {"contact.patch": patch})
    con = CoupledSystem(sc).contact
    _, f = con.rigid_rail_patch(load)
    ds = con.s[1] - con.s[0]
    hz = hertz_contact(load, sc.vehicle.wheel_radius_m, sc.contact.rail_crown_radius_m,
                       sc.track.rail.youngs_modulus_pa, 0.3)
    return con, f, ds, hz


@pytest.mark.parametrize("load", [0.5 * P0, P0, 300e3, 600e3])
def test_the_hertz_patch_has_hertz_length_and_load_distribution_at_every_load(load):
    """patch 'hertz': length 2a and Hertz's load along the rail, q = (3P/4a)(1 - x^2/a^2),
    at loads from half to four times the static one; the force law stays Hertz's."""
    con, f, ds, hz = _patch("hertz", load)
    assert f.sum() == pytest.approx(load, rel=1e-9)
    assert np.count_nonzero(f) * ds == pytest.approx(2 * hz.a_m, abs=2 * ds)
    q_hertz = np.where(np.abs(con.s) < hz.a_m, 0.75 * load / hz.a_m
                       * (1 - (con.s / hz.a_m) ** 2), 0.0)
    assert np.abs(f / ds - q_hertz).max() < 0.02 * q_hertz.max()


def test_the_papers_patch_is_longer_than_hertz_by_the_curvature_ratio():
    """patch 'winkler' (the paper's): sqrt(2 R delta) each side, 1.35x Hertz's a for the
    paper's wheel and crown; the same force, so a lower peak load per length."""
    for load in (P0, 600e3):
        con, f, ds, hz = _patch("winkler", load)
        ratio = np.count_nonzero(f) * ds / (2 * hz.a_m)
        assert ratio == pytest.approx(1.35, abs=0.03)
        assert f.max() / ds < 0.8 * 0.75 * load / hz.a_m


def test_the_hertz_patch_keeps_a_defect_s_true_depth():
    """Only the round profile is rescaled: a centred fresh flat still lets the wheel down by
    its chord depth (the bed's gap at the centre is the flat's depth in both patches)."""
    flat = WheelFlat(type="wheel_flat", wheel="w1_left", length_m=0.05, first_contact_m=0.0)
    wheels = [WheelSurface(R, [flat] if i == 0 else []) for i in range(4)]
    rails = [RailSurface([]), RailSurface([])]
    plain = ContactModel(R, 0.25e-3, 0.045, C_H, P0, wheels, rails)
    scaled = ContactModel(R, 0.25e-3, 0.045, C_H, P0, wheels, rails, profile_factor=1.8)
    g0, g1 = plain.wheel_gap(0, 0.0), scaled.wheel_gap(0, 0.0)
    c = plain.centre
    assert g1[c] == pytest.approx(g0[c], abs=1e-12)
    assert g0[c] == pytest.approx(an.flat_depth(0.05, R), rel=1e-6)
    # away from the flat the gap is the scaled circle
    far = np.abs(plain.s) > 0.03
    assert np.allclose(g1[far], 1.8 * g0[far], rtol=1e-12)


@pytest.mark.skipif(not have_numba(),
                    reason="numba (the fast extra) not installed")
@pytest.mark.parametrize("profile_factor", [1.0, 1.3])
def test_the_compiled_wheel_gap_is_the_numpy_one(profile_factor):
    """kernels/wheel_gap.py (the numba kernels' geometry) against ContactModel.wheel_gap_many
    on a wheel with every wheel defect kind, over two revolutions and across the wrap."""
    from rail_dyn.model.defects import OutOfRound, WheelShelling
    from rail_dyn.stepping.kernels.wheel_gap import compiled_wheel_gap
    defects = [WheelFlat(type="wheel_flat", wheel="w1_left", length_m=0.06, first_contact_m=0.01),
               WheelFlat(type="wheel_flat", wheel="w1_left", length_m=0.04, shape="rounded",
                         first_contact_m=2.0),
               WheelShelling(type="wheel_shelling", wheel="w1_left", length_m=0.03,
                             depth_m=6e-4, first_contact_m=2 * math.pi * R - 0.005),
               OutOfRound(type="out_of_round", wheel="w1_left", orders=(1, 3),
                          amplitudes_m=(2e-4, 5e-5), phases_deg=(10.0, 40.0))]
    for wheel in (defects, defects[:3], defects[3:]):
        m = make(wheel)
        m.profile_factor, m.circle_gap = profile_factor, profile_factor * m.round_gap
        th = np.linspace(-0.1, 4 * np.pi + 0.1, 8001)
        want = m.wheel_gap_many(0, th)
        got = compiled_wheel_gap(m, 0, th)
        assert np.abs(got - want).max() < 1e-13
        assert np.ptp(want - m.circle_gap) > 1e-4  # the defects are in the sample
