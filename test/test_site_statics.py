"""The quasi-static reading of a train's groups outside their simulated stretch (,
``stepping/site_statics.py``): the influence lines against direct static solves, their reach,
the seams where a group's simulation takes over and hands back, and a group against one long
fixed track carrying it past the site."""

from dataclasses import replace

import numpy as np
import pytest
import scipy.sparse.linalg as spla

from rail_dyn import Simulation, load_scenario
from rail_dyn.model.consist import train_from_mapping
from rail_dyn.model.passage_plan import site_extent
from rail_dyn.stepping.kernels import have_numba
from rail_dyn.stepping.passage import plan_passage
from rail_dyn.stepping.recording import track_channels
from rail_dyn.stepping.site_statics import REACH_M, SiteInfluence, long_track

needs_numba = pytest.mark.skipif(not have_numba(), reason="numba is not installed")

ONE_CAR = {"cars": [{"type": "coal_286k", "load": "loaded"}]}


@pytest.fixture(scope="module")
def site():
    sc = load_scenario("wayside_wheel_flat")
    return sc, SiteInfluence.of(sc)


def _scale(si):
    """Each channel's largest influence (either rail), the yardstick of its errors."""
    return np.abs(si.lines).max(axis=(0, 1))


def test_influence_lines_are_the_static_solves_they_stand_for(site):
    """A unit load at x solved directly on the long track (K u = b(x)), its channels read
    with velocities V du/dx and accelerations V^2 d2u/dx2 by central differences of three
    solves, equals the tabulated influence line at x on either rail."""
    sc, si = site
    sysm = long_track(sc)
    j0 = sysm.j0_start
    ch = track_channels(sysm, j0, ("sensors",))
    lu = spla.splu(sysm.track.K.tocsc())
    lo, hi = site_extent(sc)
    V, h = sc.speed, 1e-3

    def u_at(x, rail):
        dofs, a = sysm.rail_point(x, rail, j0)
        f = np.zeros(sysm.layout.n_dof)
        np.add.at(f, dofs, a)
        return lu.solve(f)

    scale = _scale(si)
    for x in (lo - 2.3311, lo + 0.7712, 0.5 * (lo + hi) + 0.0123, hi + 1.4177):
        for rail in (0, 1):
            um, u0, up = (u_at(x + d, rail) for d in (-h, 0.0, h))
            want = (ch.Ou @ u0 + V * (ch.Ov @ (up - um)) / (2 * h)
                    + V * V * (ch.Oa @ (up - 2 * u0 + um)) / h ** 2)
            got = si.readings(np.array([[x]]), np.array([rail]), np.array([1.0]))[0]
            err = np.abs(got - want) / scale
            assert err.max() < 1e-4, (x, rail, si.fields, err.argmax())


def test_a_wheel_beyond_the_reach_reads_nothing_and_one_near_it_next_to_nothing(site):
    sc, si = site
    lo, hi = site_extent(sc)
    scale = _scale(si)
    x = np.array([[lo - REACH_M - 0.01, hi + REACH_M + 0.01]])
    assert not si.readings(x, np.array([0, 1]), np.array([1e5, 1e5])).any()
    # at the reach's edge the truncation is below 2e-4 of each channel's largest reading
    edge = np.array([[lo - REACH_M + 0.002], [hi + REACH_M - 0.002]])
    for rail in (0, 1):
        r = np.abs(si.readings(edge, np.array([rail]), np.array([1.0]))) / scale
        assert r.max() < 2e-4, r.max()


def _one_car(sc):
    train = train_from_mapping(ONE_CAR)
    p = plan_passage(replace(sc, distance_m=1e5), train, 18)
    sc = replace(sc, distance_m=p.travel(p.steps) + 0.01)
    return sc, plan_passage(sc, train, 18)


def _group_and_fixed_track(sc, p, g, keys, before_m: float):
    """Group g of passage p as the site reads it (simulated over its stretch, quasi-static
    beyond) and the same truck on one long fixed track from ``before_m`` before the site
    to 3 m past it (rolling start there too), on the same output steps: (steps, the
    group's readings, the fixed track's, the samples to compare: from 1 m after the
    fixed track's start on)."""
    lo, hi = p.site
    sim_steps, sim_vals = [], {k: [] for k in keys}
    for blk, _ in p.run_group(g, keys=keys):
        if blk is not None:
            sim_steps.append(blk["step"])
            for k in keys:
                sim_vals[k].append(blk[k])
    sim_steps = np.concatenate(sim_steps)
    x0 = sc.vehicle_start_m + g.lead_m                       # leading axle at step 0
    step_m = sc.speed * sc.dt
    k_a = int(np.ceil((lo - before_m - x0) / step_m / p.every)) * p.every
    k_b = int(np.floor((hi + 3.0 + g.span_m - x0) / step_m / p.every)) * p.every
    steps = np.arange(k_a, k_b + 1, p.every)
    got = p.quasi_static(steps, keys, groups=[g])
    idx = np.searchsorted(steps, sim_steps)
    ok = (idx < steps.size) & (steps[np.minimum(idx, steps.size - 1)] == sim_steps)
    for k in keys:
        got[k][idx[ok]] += np.concatenate(sim_vals[k])[ok]
    # the long fixed track: the same truck from the same place, rolling, no cuts
    fixed = replace(sc, train=None, track=replace(sc.track, mode="fixed"),
                    vehicle_start_m=x0 + steps[0] * step_m,
                    distance_m=(steps[-1] - steps[0]) * step_m + 1e-6,
                    integrator=replace(sc.integrator, start_state="rolling"))
    ref = Simulation(fixed, g.placements, roll_offset_m=steps[0] * step_m).record(
        int(steps[-1] - steps[0]), p.every, ("sensors",))
    cmp = (steps[1:] - steps[0]) * step_m >= 1.0
    return steps, got, ref, cmp


@needs_numba
def test_the_sum_does_not_step_where_a_group_starts_or_ends():
    """A 1-car train (two lone trucks): where a group's simulation takes over from its
    quasi-static reading, and where it hands back, a rail-seat load cell's reading changes
    from one sample to the next by less than 0.2 % (start) and 1 % (end) of its peak.
    Measured: 0.07 % and 0.45 % (a sample's median change: 0.02 %); without the
    quasi-static reading it would jump by 12-14 % of its peak there (a wheel 1 m beyond the
    site's last sensor), with the former 3 m stretches by 1-2 %."""
    sc = load_scenario("unit_train_100", {"vehicle_start_m": -3.0, "distance_m": 1e5})
    sc, p = _one_car(sc)
    assert np.abs(p.simulation(p.groups[0]).v).max() > 0  # 'auto': a train's groups roll
    keys = {"sensor.sleeper_2.force", "sensor.sleeper_6.force"}
    steps, vals = [], {k: [] for k in keys}
    for kind, x in p.stream(keys=keys):
        if kind == "samples":
            steps.append(x["step"])
            for k in keys:
                vals[k].append(x[k][:, 0])
    steps = np.concatenate(steps)
    e = p.every
    for k in keys:
        f = np.concatenate(vals[k])
        peak = np.abs(f).max()
        jump = np.abs(np.diff(f)) / peak
        for g in p.groups:
            k0, n = p.starts[g.index], p.counts[g.index]
            at_start = jump[np.searchsorted(steps, k0 + e) - 1]    # k0 -> k0 + e
            assert at_start < 2e-3, (k, g.index, at_start)
            j = np.searchsorted(steps, k0 + n)                     # k0 + n -> k0 + n + e
            if j < jump.size:  # (the last group ends the run)
                assert jump[j] < 1e-2, (k, g.index, jump[j])
        # and the reading is not trivially flat there: the wheels do load the cell
        assert peak > 0.2 * p.groups[0].wheel_loads_n()[0]


@needs_numba
@pytest.mark.slow
def test_a_group_reads_at_the_site_what_one_long_fixed_track_reads():
    """The validation of the stretches: a lone loaded 286k truck (a 1-car train's
    leading group, smooth wheels) past the wayside site, simulated 1 m either side of it and
    read quasi-statically beyond, against the same truck on one long fixed track from 3 m
    before the site to 3 m past it (rolling start there too). Over the samples from its
    leading axle 2 m before the site on, every load-cell, crib and displacement reading is
    within 2 % of that channel's peak. Measured: crib forces 0.52 %, load cells 0.71 %,
    rail displacement 0.26 %, sleeper displacement 1.34 % (the quasi-static reading leaves
    out the ballast's lag under a moving load). The former 3 m stretches without the
    quasi-static reading, static start: 0.60, 0.77, 0.27 and 0.80 % here, plus their steps
    of 1-2 % where a group starts or ends (outside this window). Accelerations are not
    compared: the endless window's cuts give them spikes of their own (validation: cutting
    and merging, < 3x)."""
    sc = load_scenario("unit_train_100", {"vehicle_start_m": -3.0, "distance_m": 1e5})
    sc, p = _one_car(sc)
    g = p.groups[0]
    keys = {f"sensor.{s.name}.{q}" for s in sc.sensors
            for q in ("force", "displacement")} & set(f for f, _, _ in p.influence.fields)
    steps, got, ref, cmp = _group_and_fixed_track(sc, p, g, keys, before_m=3.0)
    assert ref["step"].size == steps.size - 1
    worst = {}
    for k in keys:
        a = ref[k].reshape(ref[k].shape[0], -1)[cmp]
        b = got[k][1:].reshape(steps.size - 1, -1)[cmp]
        err = np.abs(a - b).max(0) / np.abs(a).max(0)
        worst[k] = float(err.max())
    assert max(worst.values()) < 0.02, sorted(worst.items(), key=lambda kv: -kv[1])[:4]


def _flat_group_against_fixed_track(reach_m: float) -> tuple[float, float]:
    """A 1-car train whose leading truck's 80 mm flat strikes 2.4 and 5.3 m before the
    site and again inside it: the site's crib forces as the passage gives them (the group
    simulated over its stretch, read quasi-statically beyond) against the same truck on one
    long fixed track from 9 m before the site. (worst, median over the cribs) of each
    crib's largest difference, as a fraction of its peak."""
    car = {"cars": [{"type": "coal_286k", "load": "loaded"}],
           "defects": [{"car": 1, "axle": 1, "side": "left", "type": "wheel_flat",
                        "length_m": 0.08, "shape": "fresh", "first_contact_m": 1.754}]}
    sc = load_scenario("unit_train_100", {"vehicle_start_m": -12.0, "distance_m": 1e5,
                                          "train_defect_reach_m": reach_m})
    train = train_from_mapping(car)
    p = plan_passage(sc, train, 18)
    sc = replace(sc, distance_m=p.travel(p.steps) + 0.01)
    p = plan_passage(sc, train, 18)
    g = p.groups[0]
    keys = {f"sensor.{s.name}.force" for s in sc.sensors if s.kind == "crib"}
    _, got, ref, cmp = _group_and_fixed_track(sc, p, g, keys, before_m=9.0)
    err = [float(np.abs(ref[k][cmp] - got[k][1:][cmp]).max() / np.abs(ref[k][cmp]).max())
           for k in keys]
    return max(err), float(np.median(err))


@needs_numba
@pytest.mark.slow
def test_an_impacts_waves_from_beyond_the_default_stretch_reach_the_site():
    """The group with the flat is simulated from train_defect_reach_m (8 m) before the site
    in a window holding the whole site: every crib force within 5 % of its peak of the long
    fixed track's (measured 2.5 %, median 0.9 %; 3.2-3.4 % at two other phases of the
    flat). Left to the default 1 m stretch (train_defect_reach_m 0) the impacts 2.4 and
    5.3 m away are missing: measured 39.9 % (median 8.9 %), with 4 m 18.3 %, with 6 m
    7.8 % (docs/sites.md)."""
    worst, median = _flat_group_against_fixed_track(8.0)
    assert worst < 0.05 and median < 0.02, (worst, median)
