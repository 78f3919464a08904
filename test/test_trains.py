"""Several trucks on one window (issue 12): every kernel against the reference path, the
static loads of mixed trucks, and a train's passage by groups against single-truck runs."""

from dataclasses import replace

import numpy as np
import pytest

from rail_dyn import ScenarioError, Simulation, load_scenario
from rail_dyn.consist import train_from_mapping
from rail_dyn.kernels import have_numba
from rail_dyn.passage import plan_passage, truck_groups
from rail_dyn.statics import solve_static
from rail_dyn.system import CoupledSystem, TruckPlacement

needs_numba = pytest.mark.skipif(not have_numba(), reason="numba is not installed")


def _flat_scenario(**ov):
    sc = load_scenario("paper_wheel_flat", {"output.sleepers": False, **ov})
    return sc


def _two(sc, second_body_kg=None):
    v2 = sc.vehicle if second_body_kg is None else replace(sc.vehicle,
                                                           car_body_mass_kg=second_body_kg)
    return [TruckPlacement(sc.vehicle, 0.0, sc.defects), TruckPlacement(v2, -3.9, ())]


def test_static_equilibrium_of_a_loaded_and_an_empty_truck():
    sc = _flat_scenario()
    trucks = _two(sc, second_body_kg=10_000.0)
    system = CoupledSystem(sc, trucks)
    st = solve_static(system)
    want = np.repeat([t.vehicle.static_wheel_load() for t in trucks], 4)
    assert system.n_wheels == 8 and st.contact_force.shape == (8,)
    assert np.allclose(st.contact_force, want, rtol=1e-6)
    assert want[0] > 3 * want[4]  # the two trucks really differ


def test_one_explicit_truck_is_the_default_truck():
    sc = _flat_scenario(distance_m=0.3, **{"integrator.kernel": "compiled"})
    a = Simulation(sc).run(every=20)
    b = Simulation(sc, [TruckPlacement(sc.vehicle, 0.0, sc.defects)]).run(every=20)
    assert np.array_equal(a.contact_force, b.contact_force)


@needs_numba
def test_two_trucks_every_kernel_is_the_reference():
    """Compiled (same step) to round-off; modal with all modes to the modal tests'
    tolerance; over a cut and the flat's first strike."""
    runs = {}
    for kernel, dist in (("reference", 0.45), ("compiled", 0.45), ("modal", 0.45)):
        sc = _flat_scenario(distance_m=dist, **{"integrator.kernel": kernel,
                                                "defects.0.first_contact_m": 0.3})
        sim = Simulation(sc, _two(sc, second_body_kg=30_000.0))
        assert sim.kernel == kernel and sim.system.n_units == 27  # 20 + the span
        runs[kernel] = (sim.run(every=10), sim)
    ref, sim = runs["reference"]
    assert ref.meta["cuts"] > 0
    assert ref.contact_force.max() > 1.5 * ref.contact_force[0, 0]  # the flat struck
    p0 = sim.system.static_load
    for k in ("compiled", "modal"):
        r, s = runs[k]
        d = np.abs(r.contact_force - ref.contact_force).max()
        assert d < (1e-6 if k == "compiled" else 1e-4) * p0, (k, d)
        assert np.allclose(s.peak_force, sim.peak_force, rtol=1e-4)


MIXED = {"cars": [{"type": "paper_car", "load": "loaded"},
                  {"type": "paper_car", "load": "loaded"}]}


def test_groups_follow_the_couplings():
    train = train_from_mapping(MIXED)
    gs = truck_groups(train)
    assert [len(g.trucks) for g in gs] == [1, 2, 1]
    assert [w for w in gs[1].wheels[:4]] == [(1, 3, "left"), (1, 3, "right"),
                                             (1, 4, "left"), (1, 4, "right")]
    assert gs[1].wheels[4] == (2, 1, "left")
    # facing axles across the coupling: car length less truck centres, less a wheelbase
    ct = train.car_type(1)
    gap = ct.length_over_couplers_m - ct.truck_centres_m - 1.778
    assert gs[1].placements[1].offset_m == pytest.approx(-(1.778 + gap))


def test_a_train_longer_than_the_run_is_refused_before_any_work():
    sc = load_scenario("wayside_wheel_flat", {"defects": [], "vehicle_start_m": -3.0})
    train = train_from_mapping(MIXED)
    with pytest.raises(ScenarioError, match=r"distance_m: got 6\.6; allowed: >= "):
        plan_passage(sc, train, 18)
    with pytest.raises(ScenarioError, match="defects\\[0\\]: got a wheel_flat"):
        plan_passage(load_scenario("wayside_wheel_flat", {"distance_m": 100.0,
                                                          "vehicle_start_m": -3.0}), train, 18)


@needs_numba
def test_the_flat_wheel_of_a_coupled_truck_matches_the_single_truck_run():
    """Issue 12's target: a train whose one defect is the paper's 50 mm flat gives that
    wheel the single-truck run's peak within 1 % (here on car 1's trailing truck, which
    shares its window with car 2's leading truck, 2 m behind it); and the site's sums
    carry the whole train."""
    flat = {"car": 1, "axle": 3, "side": "left", "type": "wheel_flat", "length_m": 0.05,
            "shape": "fresh", "first_contact_m": 0.0}
    train0 = train_from_mapping(MIXED)
    base = load_scenario("wayside_wheel_flat", {"defects": [], "vehicle_start_m": -3.0,
                                                "distance_m": 60.0})
    # the flat strikes mid-zone: its first contact chosen from the truck's place
    lead = truck_groups(train0)[1].lead_m
    travel_mid = 2.4 - (base.vehicle_start_m + lead)
    flat["first_contact_m"] = travel_mid % (2 * np.pi * base.vehicle.wheel_radius_m)
    train = train_from_mapping(dict(MIXED, defects=[flat]))
    p = plan_passage(base, train, 18)
    truths = {}
    n_samples = 0
    crib = []
    for kind, x in p.stream():
        if kind == "samples":
            n_samples += x["step"].size
            crib.append(x["sensor.crib_3_left.force"])
        else:
            truths.update({w.key: w for w in x[1]})
    assert len(truths) == 16 and n_samples == p.steps // 18 - p.starts[0] // 18 + 1
    crib = np.concatenate(crib)
    # every axle shows in the crib (load > half a static wheel load, 4 axles a car)
    loaded = crib > 0.5 * truths["1/1/left"].nominal_n
    assert np.count_nonzero(np.diff(loaded.astype(int)) == 1) == 8
    # the single truck: car 1's trailing truck alone, its flat phased the same
    g = truck_groups(train)[1]
    single = replace(base, vehicle=g.trucks[0].vehicle,
                     vehicle_start_m=base.vehicle_start_m + lead,
                     defects=(replace(g.trucks[0].defects[0], wheel="w1_left"),),
                     distance_m=travel_mid + 1.0)
    sim = Simulation(single)
    steps_in = int(np.ceil((p.zone[0] - single.vehicle_start_m) / (single.speed * sim.dt)))
    sim.step(steps_in)
    sim.peak_force[:] = -np.inf
    sim.step(int((travel_mid + 0.6) / (single.speed * sim.dt)) - steps_in)
    want = sim.peak_force[0]
    got = truths["1/3/left"].peak_n
    assert want > 2 * truths["1/3/left"].nominal_n  # the flat struck in the zone
    assert abs(got / want - 1) < 0.01, (got, want)
