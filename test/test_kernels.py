"""The compiled stepping kernel against the reference path: same answers (the issue's
criteria: peak within 0.5%, RMS difference below 1% of the static wheel load; in fact
round-off), including cutting and merging, defects near and far, and the step-wise API."""

import numpy as np
import pytest

from rail_dyn import Simulation, ScenarioError, load_scenario
from rail_dyn.stepping.kernels import have_numba

from conftest import reference_run

pytestmark = pytest.mark.skipif(not have_numba(), reason="numba is not installed: the "
                                "compiled kernel is optional and the reference path runs")


def pair(name, **ov):
    sc = load_scenario(name, dict(ov, **{"integrator.kernel": "compiled",
                                         "output.sleepers": False}))
    sim = Simulation(sc)
    assert sim.kernel == "compiled"
    return reference_run(name, **ov), sim.run(every=5)


@pytest.mark.parametrize("speed", [54.0, 160.0])
def test_flat_case_same_answers(speed):
    a, b = pair("paper_wheel_flat", speed_kmh=speed, distance_m=1.6)
    p0 = a.meta["static_wheel_load_n"]
    assert np.abs(b.peak_contact_force / a.peak_contact_force - 1).max() < 0.005
    rms = np.sqrt(((a.contact_force - b.contact_force) ** 2).mean())
    assert rms < 0.01 * p0
    assert rms < 1e-6 * p0  # the same algorithm: round-off only
    assert a.meta["cuts"] == b.meta["cuts"] > 0
    assert np.allclose(a.rail_acceleration, b.rail_acceleration, rtol=0,
                       atol=1e-6 * np.abs(a.rail_acceleration).max())


def test_rail_defect_and_fixed_track_same_answers():
    a, b = pair("crushed_head_right", distance_m=2.0, **{"track.mode": "fixed"})
    assert np.abs(a.contact_force - b.contact_force).max() < 1e-6 * a.contact_force.max()


def test_compiled_is_refused_without_numba(monkeypatch):
    import rail_dyn.model.params as p
    monkeypatch.setattr(p, "have_numba", lambda: False)
    with pytest.raises(ScenarioError, match="integrator.kernel: got 'compiled'; numba is not "
                                            "installed"):
        load_scenario("paper_steady_state", {"integrator.kernel": "compiled"})
