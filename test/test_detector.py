"""The wayside impact detector on generated bags, scored against the simulator's truth."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from msg_adapters.bag import BagWriter
from rail_dyn import load_scenario
from rail_dyn.impact_detector import DetectorParams, StreamingDetector, detect_impacts, pulses
from rail_dyn.sim_service import SimulatorService
from rail_dyn.wayside_replay import replay, score

ROOT = Path(__file__).resolve().parents[1]


def make_bag(tmp, name, **overrides):
    sc = load_scenario("wayside_wheel_flat", overrides)
    out = tmp / name
    SimulatorService(sc).run([BagWriter(out)])
    return out


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("wild")
    return {"flat": make_bag(tmp, "flat"),
            "smooth": make_bag(tmp, "smooth", defects=[]),
            "crushed": make_bag(tmp, "crushed", speed_kmh=80.0, defects=[
                {"type": "crushed_head", "rail": "right", "position_m": 2.124, "length_m": 0.2,
                 "depth_m": 1.5e-3}])}


@pytest.mark.slow
def test_flat_flags_the_left_leading_wheel_and_only_it(bags):
    passages, det = replay(bags["flat"])
    assert len(passages) == 4
    flagged = [(w.wheel, w.side) for w in passages if w.level != "OK"]
    assert flagged == [("axle_1", "left")]
    rows = score(bags["flat"], passages, det)
    flat = next(r for r in rows if (r["wheel"], r["side"]) == ("axle_1", "left"))
    # stated error: the peak estimate is within 10% of the true peak contact force in the zone
    assert abs(flat["error_pct"]) < 10
    for w in passages:
        assert w.speed_kmh == pytest.approx(100.0, rel=0.03)
        assert w.nominal_n == pytest.approx(148.4e3, rel=0.05)


@pytest.mark.slow
def test_smooth_track_raises_no_alarm(bags):
    passages, _ = replay(bags["smooth"])
    assert len(passages) == 4 and all(w.level == "OK" for w in passages)
    assert all(w.impact_ratio < 1.2 for w in passages)


@pytest.mark.slow
def test_asymmetric_rail_defect_is_seen_on_the_right_rail(bags):
    passages, det = replay(bags["crushed"])
    by = {(w.wheel, w.side): w for w in passages}
    assert by[("axle_1", "right")].peak_n > 1.15 * by[("axle_1", "left")].peak_n
    assert by[("axle_2", "right")].peak_n > 1.15 * by[("axle_2", "left")].peak_n
    assert all(w.speed_kmh == pytest.approx(80.0, rel=0.03) for w in passages)


@pytest.mark.slow
def test_streaming_report_equals_batch_report(bags):
    passages, det = replay(bags["flat"])
    batch = det.all_passages()
    assert [(w.wheel, w.side, w.peak_n) for w in passages] == \
        [(w.wheel, w.side, w.peak_n) for w in batch]


@pytest.mark.slow
def test_detect_cli_json(bags):
    import json
    p = subprocess.run([sys.executable, "-m", "rail_dyn.cli", "detect", str(bags["flat"]),
                        "--json"], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert p.returncode == 0, p.stderr
    rows = json.loads(p.stdout)["passages"]
    assert [r["level"] for r in rows].count("WARN") == 1


def test_pulses_merge_short_gaps_and_drop_spikes():
    t = np.arange(0, 0.1, 1e-4)
    f = np.zeros_like(t)
    f[(t > 0.01) & (t < 0.03)] = 150e3
    f[(t > 0.0195) & (t < 0.0205)] = 0.0      # a flat unloads the wheel briefly
    f[(t > 0.05) & (t < 0.051)] = 80e3        # an impact wave: too short for a wheel
    f[(t > 0.07) & (t < 0.09)] = 140e3
    p = pulses(t, f, 30e3, merge_gap=0.01, min_duration=0.0025)
    assert len(p) == 2 and p[0][1] == 150e3 and p[1][1] == 140e3


def test_levels_follow_thresholds():
    t = np.arange(0, 0.2, 1e-4)
    names = ["crib_1_left", "crib_2_left"]
    f = np.zeros((t.size, 2))
    f[(t > 0.02) & (t < 0.04), 0] = 150e3
    f[(t > 0.045) & (t < 0.065), 1] = 150e3
    f[(t > 0.05) & (t < 0.052), 1] = 420e3   # an impact above 90 kips
    w = detect_impacts(t, f, names, [0.9, 1.5])[0]
    assert w.level == "ERROR" and w.peak_n == 420e3 and w.nominal_n == 150e3
    w = detect_impacts(t, f, names, [0.9, 1.5], DetectorParams(error_n=500e3))[0]
    assert w.level == "WARN"
    s = StreamingDetector(names)
    got = []
    for i in range(t.size):
        got += s.feed(t[i], f[i])
    assert len(got) == 1 and got[0].level == "ERROR"


def test_bad_detector_parameter_is_refused():
    from rail_dyn import ScenarioError
    from rail_dyn.schema import build
    with pytest.raises(ScenarioError, match=r"detector\.warn_n: got -1"):
        build(DetectorParams, {"warn_n": -1}, "detector")
    with pytest.raises(ScenarioError, match=r"detector\.error_n: got 1000\.0; allowed: > warn_n"):
        build(DetectorParams, {"error_n": 1000.0}, "detector")
