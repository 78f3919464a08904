"""The wayside impact detector on generated bags, scored against the simulator's truth."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from conftest import play_into
from msg_adapters.bag import BagWriter
from rail_dyn import load_scenario
from rail_dyn.wayside.impact_detector import (DetectorParams, StreamingDetector, detect_impacts,
                                              pulses)
from rail_dyn.service.sim_service import SimulatorService
from rail_dyn.service.detect_replay import replay, score_bag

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
    rows = score_bag(bags["flat"], passages)
    flat = next(r for r in rows if r["key"] == "axle_1/left")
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
    batch = det.detector.all_passages()
    assert [(w.wheel, w.side, w.peak_n) for w in passages] == \
        [(w.wheel, w.side, w.peak_n) for w in batch]


@pytest.mark.slow
def test_detect_cli_json(bags):
    import json
    p = subprocess.run([sys.executable, "-m", "rail_dyn", "detect", str(bags["flat"]),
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
    from rail_dyn.model.schema import build
    with pytest.raises(ScenarioError, match=r"detector\.warn_n: got -1"):
        build(DetectorParams, {"warn_n": -1}, "detector")
    with pytest.raises(ScenarioError, match=r"detector\.error_n: got 1000\.0; allowed: > warn_n"):
        build(DetectorParams, {"error_n": 1000.0}, "detector")


def test_a_feed_joined_late_reports_whole_wheels_only():
    """CribFeed joined at a range of moments of the example bag's run: before the first
    wheel (quiet since) -> the whole run's report; anywhere inside the truck's passage,
    including the 1-3 ms between two cribs when the zone reads quiet (a joined-late detector
    once reported a partial wheel from there) -> no wheel at all."""
    from msg_adapters.replay import crib_loads, imu_accel_down
    from rail_dyn.wayside.feed import CribFeed
    bag = ROOT / "bags" / "wayside_wheel_flat"
    t, loads, names = crib_loads(bag)
    ta, acc = imu_accel_down(bag, names)
    assert np.array_equal(ta, t)  # one accelerometer sample a crib sample in this bag
    det = StreamingDetector(names)  # the offline report (replay) of the same arrays
    full = [w for i in range(t.size) for w in det.feed(t[i], loads[i], acc[i])] + det.flush()
    on = np.nan_to_num(loads, nan=0.0).max(1) > DetectorParams().presence_n
    first, last = t[on][0], t[on][-1]
    gaps = t[1:][on[:-1] & ~on[1:]]  # the zone's first quiet samples inside the passage
    assert gaps.size and first < gaps[0] < last
    joins = [0.3 * first, first - 1e-3, first, first + 1e-3, *gaps[:2], 0.5 * (first + last)]
    for join in joins:
        feed = CribFeed(say=lambda text: None)
        out = play_into(feed, t, loads, names, acc, np.flatnonzero(t >= join))
        got = sorted((w.wheel, w.side, w.peak_n, w.nominal_n, w.speed_kmh) for w in out)
        want = sorted((w.wheel, w.side, w.peak_n, w.nominal_n, w.speed_kmh) for w in full)
        assert got == (want if join < first else []), f"joined at {join:.5f} s"


def _synthetic_train(trucks: int, seed: int = 3):
    """Crib loads of ``trucks`` two-axle trucks at 70 km/h over six cribs a rail (0.6 m
    apart), each wheel a plateau of its load while in a crib, some with a flat's impact
    spike and an impact wave in an empty crib; noise on every sample. (t, loads, acc,
    names, chainage)."""
    rng = np.random.default_rng(seed)
    v, fs = 70 / 3.6, 10e3
    names = [f"crib_{k + 1}_{s}" for s in ("left", "right") for k in range(6)]
    x = np.array([0.3 + 0.6 * k for k in range(6)] * 2)
    axles = [12.0 * i + a for i in range(trucks) for a in (0.0, 1.78)]
    t = np.arange(0.0, (axles[-1] + 6.0) / v, 1 / fs)
    loads = rng.normal(0.0, 1e3, (t.size, 12))
    for j, d in enumerate(axles):
        load = rng.uniform(70e3, 160e3)
        for c in range(12):
            inside = np.abs(v * t - d - x[c]) < 0.25        # the wheel in crib c
            loads[inside, c] += load
        if j % 7 == 3:  # a flat: a spike where it strikes, a wave in the next empty crib
            i = np.searchsorted(t, (d + 1.0) / v)
            loads[i:i + 3, 1] += 250e3
            loads[i:i + 2, 5] += 40e3
    acc = rng.normal(0.0, 20.0, (t.size, 12))
    return t, loads, acc, names, list(x)


def test_streaming_fed_sample_by_sample_or_at_once_equals_the_batch_detector():
    """The streaming detector keeps each crib's final pulses and reads only what came since
    (linear in a train's samples): fed sample by sample, fed the whole arrays at once
    (``feed_many``), or run once on the whole history (``detect_impacts``), a 40-truck
    train gives the same passages, field by field, at the same samples."""
    import dataclasses
    t, loads, acc, names, x = _synthetic_train(40)
    for params in (DetectorParams(), DetectorParams(window="gauge"),
                   DetectorParams(gain=1.07, inertia_correction=False)):
        a = StreamingDetector(names, params)
        by_sample = [(i, w) for i in range(t.size) for w in a.feed(t[i], loads[i], acc[i])]
        by_sample += [(t.size, w) for w in a.flush()]
        b = StreamingDetector(names, params)
        at_once = b.feed_many(t[:5000], loads[:5000], acc[:5000])
        at_once += b.feed_many(t[5000:], loads[5000:], acc[5000:]) + b.flush()
        batch = detect_impacts(t, loads, names, a.chainage, params, acc, a.segment_mass,
                               a.gauge_spans)
        rows = (lambda ws: [dataclasses.asdict(w) for w in
                            sorted(ws, key=lambda w: (int(w.wheel[5:]), w.side))])
        assert len(batch) == 160 and sum(w.level != "OK" for w in batch) >= 10
        assert rows([w for _, w in by_sample]) == rows(at_once) == rows(batch)
        # reported as the zone goes quiet after each truck, not all at the end
        assert len({i for i, _ in by_sample}) >= 39
