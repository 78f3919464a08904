"""The public API: load_scenario, Simulation (run, stream, step/sample), static_equilibrium,
receptance; outputs and their column order."""

import numpy as np
import pytest

import rail_dyn
from rail_dyn import Simulation, load_scenario, receptance, static_equilibrium


@pytest.fixture(scope="module")
def short_flat():
    sc = load_scenario("paper_wheel_flat", {"distance_m": 0.6, "defects.0.first_contact_m": 0.3})
    return Simulation(sc).run()


def test_run_result_shapes_and_columns(short_flat):
    r = short_flat
    n = r.t.size
    assert r.contact_force.shape == (n, 4)
    assert r.wheel_names == ("w1_left", "w1_right", "w2_left", "w2_right")
    assert r.vehicle_displacement.shape == (n, 10)
    assert r.pad_force.shape == (n, 20, 2) and r.sleeper_index.shape == (n, 20)
    assert np.all(np.diff(r.t) > 0)
    with pytest.raises(AttributeError, match="outputs: .*contact_force"):
        r.no_such_output


def test_flat_impact_on_left_leading_wheel_only(short_flat):
    r = short_flat
    p0 = r.meta["static_wheel_load_n"]
    peak = r.peak_contact_force
    assert peak[0] > 1.8 * p0
    assert np.argmax(peak) == 0
    assert r.meta["min_contact_force_n"][0] == 0.0  # lost contact


def test_peak_tracks_every_step_not_only_samples():
    sc = load_scenario("paper_wheel_flat", {"distance_m": 0.6, "defects.0.first_contact_m": 0.3,
                                            "output.rate_hz": 2000.0})
    sim = Simulation(sc)
    r = sim.run()
    assert sim.output_every() == round(1 / (2000 * sim.dt))
    assert r.peak_contact_force[0] >= r.contact_force[:, 0].max()


def test_stream_is_a_generator_and_step_wise_matches_run():
    sc = load_scenario("paper_steady_state", {"speed_kmh": 80.0, "distance_m": 0.1})
    a = Simulation(sc)
    gen = a.stream(every=10)
    first = next(gen)
    assert first["t"] == 0.0
    rest = list(gen)
    b = Simulation(sc)
    b.step(10 * (len(rest) - 1))
    b.step(a.step_index - b.step_index)
    # the same steps in other chunks: equal to round-off (the modal kernel groups the steps
    # of a chunk into blocks, so its sums are grouped differently; bit-equal on other paths).
    # Measured 3e-15 with the former timber sleeper, 4e-12 with the concrete one (the same
    # round-off through other modes: 3e-15 with either of its EI or depth alone)
    exact = a.kernel != "modal"
    fa, fb = rest[-1]["contact_force"], b.sample()["contact_force"]
    assert np.array_equal(fa, fb) if exact else np.allclose(fa, fb, rtol=1e-10, atol=0)


def test_smooth_run_starts_in_equilibrium():
    sc = load_scenario("paper_steady_state", {"speed_kmh": 54.0, "distance_m": 1.0,
                                              "output.sleepers": False})
    r = Simulation(sc).run(every=2)
    p0 = r.meta["static_wheel_load_n"]
    dev = np.abs(r.contact_force - p0)
    early, later = dev[r.travel < 0.1].max(), dev[r.travel > 0.1].max()
    # no start-up transient: the first 0.1 m deviate no more than the sleeper-passing ripple
    # does (1 % margin: measured 1470.4 vs 1470.6 N with the former timber sleeper, 1470.3 vs
    # 1468.8 N with the concrete one; the vehicle started 2 % off its static position: 66 kN)
    assert early <= 1.01 * later < 0.03 * p0


def test_static_equilibrium_api():
    st = static_equilibrium(load_scenario("paper_steady_state"))
    assert st.contact_force.shape == (4,) and st.rail_deflection.shape == (4,)
    assert np.all(st.rail_deflection > 0)  # positive down
    assert np.allclose(st.contact_force, 148.376e3, rtol=1e-5)


def test_receptance_api_any_length_and_damping():
    sc = load_scenario("paper_steady_state")
    f = np.array([50.0, 500.0])
    h1 = receptance(sc, f, "sleeper", "left", n_sleepers=12)
    h2 = receptance(sc, f, "midspan", "both", n_sleepers=30, damping="loss_factor")
    assert h1.dtype == complex and h2.shape == (2,)
    # static limit of a long track: the Winkler static receptance (beta / 2k), within 25%
    h0 = receptance(sc, [0.5], "sleeper", "left", n_sleepers=40)[0]
    assert 1e-9 < abs(h0) < 1e-7
    with pytest.raises(rail_dyn.ScenarioError, match="position: got 'middle'"):
        receptance(sc, f, "middle")


def test_sleeper_history_and_sensors_outside_window_are_nan():
    sc = load_scenario("paper_wheel_flat", {"distance_m": 0.3, "defects": [],
                                            "sensors": [{"name": "far", "kind": "rail",
                                                         "rail": "left", "chainage_m": 40.0},
                                                        {"name": "s0", "kind": "sleeper",
                                                         "sleeper_index": 0}]})
    r = Simulation(sc).run(every=20)
    assert np.all(np.isnan(r["sensor.far.displacement"]))
    assert np.all(np.isfinite(r["sensor.s0.force"]))
    h = r.sleeper_history(0, "pad_force")
    assert np.allclose(h, r["sensor.s0.force"])
    assert np.all(np.isnan(r.sleeper_history(500, "pad_force")))


def test_asymmetric_rail_defect_loads_the_right_wheels():
    sc = load_scenario("crushed_head_right", {"output.sleepers": False})
    r = Simulation(sc).run(every=2)
    dev = np.abs(r.contact_force - r.meta["static_wheel_load_n"]).max(0)
    assert np.argmax(dev) == 1 and dev[1] > 2 * dev[0]


def test_run_with_a_store_gives_the_same_outputs_from_disk(tmp_path):
    """run(store=dir): outputs written to .npy files as they come (rail-dyn simulate's bounded
    memory), the same numbers as in memory; its npz reads back equal with np.load."""
    import numpy as np
    from rail_dyn import Simulation, load_scenario
    sc = load_scenario("paper_wheel_flat", {"distance_m": 0.05})
    mem = Simulation(sc).run()
    disk = Simulation(sc).run(store=tmp_path / "store")
    assert mem.names == disk.names and len(mem.names) > 10
    for k in mem.names:
        assert isinstance(disk[k], np.memmap), k
        np.testing.assert_array_equal(mem[k], disk[k], err_msg=k)
    disk.save_npz(tmp_path / "out")  # .npz appended, as np.savez does
    with np.load(tmp_path / "out.npz") as z:
        assert sorted(z.files) == mem.names
        for k in mem.names:
            np.testing.assert_array_equal(z[k], mem[k], err_msg=k)
