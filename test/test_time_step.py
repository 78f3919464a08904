"""The accuracy-chosen time step (integrator.dt_rule 'accuracy'): the convergence it claims,
checked on the paper's flat against a reference at half the paper's step, and the output
grid it keeps."""

import numpy as np
import pytest
from scipy.signal import butter, sosfiltfilt

from rail_dyn import Simulation, load_scenario
from rail_dyn.model.scenario import ACCURACY_STEP_FACTOR, default_dt
from rail_dyn.stepping.kernels import have_numba

needs_numba = pytest.mark.skipif(not have_numba(), reason="numba is not installed")


def _run(dt_s=None, rule="paper", defects=None):
    sets = {"output.sleepers": False, "dt_s": dt_s, "integrator.dt_rule": rule}
    if defects is not None:
        sets["defects"] = defects
    sc = load_scenario("wayside_wheel_flat", sets)
    sim = Simulation(sc)
    blk = sim.record(int(round(sc.distance_m / sc.speed / sim.dt)), 1, ("sensors",))
    return sim, blk


def _band(x, dt, fc=2000.0):
    return sosfiltfilt(butter(4, fc * 2 * dt, output="sos"), x, axis=0)


def test_the_accuracy_rule_is_a_whole_multiple_of_the_papers_step():
    for v in (40.0, 100.0, 160.0):
        sc = load_scenario("wayside_wheel_flat", {"speed_kmh": v,
                                                  "integrator.dt_rule": "accuracy"})
        assert sc.dt == pytest.approx(ACCURACY_STEP_FACTOR * default_dt(v), rel=1e-6)
    slow = load_scenario("wayside_wheel_flat", {"speed_kmh": 5.0,
                                                "integrator.dt_rule": "accuracy"})
    assert slow.dt <= slow._step_limit_s() + 1e-12   # never beyond the contact's limit


SHELLING = [{"type": "wheel_shelling", "wheel": "w1_left", "length_m": 0.03,
             "depth_m": 0.5e-3, "first_contact_m": 1.2}]
JOINT = [{"type": "rail_joint", "rail": "left", "position_m": 2.1, "gap_m": 0.01,
          "dip_depth_m": 1e-3, "dip_length_m": 0.5}]


@needs_numba
@pytest.mark.slow
@pytest.mark.parametrize("defects", [None, SHELLING, JOINT], ids=["flat", "shelling", "joint"])
def test_the_accuracy_step_keeps_the_peaks_and_the_crib_band_of_a_converged_run(defects):
    """The paper's 50 mm flat, a 30 mm shelling, a dipped rail joint in the zone, at
    100 km/h, every step recorded: against half the paper's step, the accuracy rule's step
    keeps the four contact-force peaks and every crib force's peak within 0.5 % and the crib
    forces below 2 kHz within 2 % RMS (the tolerances the rule states; measured 0.03-0.32 %,
    0.06-0.14 %, 0.17-0.29 %); the crib accelerations' band is not claimed (4.4-5.0 % at
    twice the paper's step, 1.5-1.8 % at the paper's)."""
    p = round(default_dt(100.0) * 1e9) * 1e-9
    ref_sim, ref = _run(dt_s=p / 2, defects=defects)
    sim, got = _run(rule="accuracy", defects=defects)
    k = round(sim.dt / (p / 2))
    assert k == 2 * ACCURACY_STEP_FACTOR
    assert np.max(np.abs(sim.peak_force / ref_sim.peak_force - 1)) < 0.005
    cribs = [c for c in ref if c.startswith("sensor.crib_") and c.endswith(".force")]
    F = np.stack([ref[c] for c in cribs], 1)
    f = np.stack([got[c] for c in cribs], 1)
    assert np.max(np.abs(f.max(0) / F.max(0) - 1)) < 0.005
    fb, Fb = _band(f, sim.dt), _band(F, p / 2)[::k]
    n = min(len(fb), len(Fb))
    rms = np.sqrt(((fb[:n] - Fb[:n]) ** 2).mean() / (Fb[:n] ** 2).mean())
    assert rms < 0.02, rms


def test_the_accuracy_step_keeps_the_output_times():
    """At 10 kHz outputs the accuracy step records every 9th step where the paper's records
    every 18th: the same sample times, so bags of either rule line up sample for sample."""
    from rail_dyn.service.sim_service import SimulatorService
    a = SimulatorService(load_scenario("wayside_wheel_flat"))
    b = SimulatorService(load_scenario("wayside_wheel_flat", {"integrator.dt_rule": "accuracy"}))
    assert a.every * a.scenario.dt_ns == b.every * b.scenario.dt_ns
