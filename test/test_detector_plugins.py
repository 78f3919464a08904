"""Detector plugins (rail_dyn/wayside/detector_plugins.py): the built-in by name, the example
plugin (examples/peak_load_detector.py) through `rail-dyn detect`, the feed that both live
transports use, and the errors a bad plugin or parameter gets before any work."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from conftest import play_into
from msg_adapters.replay import crib_loads, imu_accel_down
from rail_dyn import ScenarioError
from rail_dyn.wayside.detector_plugins import detector_spec
from rail_dyn.wayside.feed import CribFeed
from rail_dyn.service.detect_replay import replay

ROOT = Path(__file__).resolve().parents[1]
BAG = ROOT / "bags" / "wayside_wheel_flat"
EXAMPLE = "examples/peak_load_detector.py:PeakLoadDetector"


def _key(passages):
    return sorted((w.wheel, w.side, w.peak_n, w.nominal_n, w.level) for w in passages)


def test_the_built_in_by_name_is_the_default_detector():
    default, _ = replay(BAG)
    named, rep = replay(BAG, detector=detector_spec("crib", {"warn_n": 289e3}))
    assert _key(default) == _key(named) and len(named) == 4
    assert type(rep.detector).__name__ == "StreamingDetector"


def _cli(*args):
    return subprocess.run([sys.executable, "-m", "rail_dyn", "detect", *args],
                          capture_output=True, text=True, cwd=ROOT, timeout=300)


def test_the_example_plugin_runs_and_is_scored_like_the_built_in():
    """The same wheels, each scored against the simulator's true peak; without the inertia
    correction the plugin reads the flat's impact lower than the built-in does."""
    p = _cli(str(BAG), "--detector", EXAMPLE, "--param", "warn_n=250000.0", "--json")
    assert p.returncode == 0, p.stderr
    got = json.loads(p.stdout)
    assert got["detector"] == EXAMPLE
    rows = {(r["wheel"], r["side"]): r for r in got["passages"]}
    assert set(rows) == {(f"axle_{a}", s) for a in (1, 2) for s in ("left", "right")}
    assert all("true_peak_kn" in r for r in rows.values())
    flat = rows[("axle_1", "left")]
    assert flat["level"] == "WARN" and flat["peak_kn"] > 250
    for k in (("axle_1", "right"), ("axle_2", "right")):
        assert rows[k]["level"] == "OK"
        assert rows[k]["nominal_kn"] == pytest.approx(148.4, rel=0.03)  # the static load
    builtin = json.loads(_cli(str(BAG), "--json").stdout)["passages"]
    b_flat = next(r for r in builtin if (r["wheel"], r["side"]) == ("axle_1", "left"))
    assert abs(b_flat["error_pct"]) < abs(flat["error_pct"])
    # importable by module name too (the repository root on the path)
    q = _cli(str(BAG), "--detector", "examples.peak_load_detector:PeakLoadDetector", "--json")
    assert q.returncode == 0, q.stderr
    assert json.loads(q.stdout)["passages"][0]["peak_kn"] == pytest.approx(
        rows[("axle_1", "left")]["peak_kn"])


def test_the_live_feed_runs_a_plugin_as_replay_does():
    """CribFeed (the rclpy node and `detect --live` use it) with the example plugin, fed the
    bag's samples topic by topic, reports what replay reports."""
    spec = detector_spec(EXAMPLE, {"warn_n": 250e3})
    want, _ = replay(BAG, detector=spec)
    t, loads, names = crib_loads(BAG)
    ta, acc = imu_accel_down(BAG, names)
    feed = CribFeed(say=lambda text: None, detector=spec)
    out = play_into(feed, t, loads, names, acc)
    assert type(feed.detector).__name__ == "PeakLoadDetector"
    assert _key(out) == _key(want) and len(want) == 4


@pytest.mark.parametrize("name,values,match", [
    (EXAMPLE, {"warn": 1.0}, r"detector: unknown key 'warn'; allowed keys: error_n"),
    (EXAMPLE, {"warn_n": -1.0}, r"detector\.warn_n: got -1\.0; allowed: a finite number > 0"),
    ("crib", {"error_n": 1.0}, r"detector\.error_n: got 1\.0; allowed: > warn_n"),
    ("nosuch.module:X", {}, r"module 'nosuch\.module' does not import"),
    ("examples/none.py:X", {}, r"no file 'examples/none\.py'"),
    ("examples/peak_load_detector.py:Nope", {}, r"has no class 'Nope'"),
    ("rail_dyn.wayside.impact_detector:DetectorParams", {}, r"lacks feed\(\), flush\(\)"),
    ("peak", {}, r"detector: got 'peak'; allowed: crib, 'package\.module:Class'"),
])
def test_a_bad_detector_is_refused_before_any_work(name, values, match, monkeypatch):
    monkeypatch.chdir(ROOT)
    with pytest.raises(ScenarioError, match=match):
        detector_spec(name, values)


def test_the_cli_refuses_a_bad_plugin_parameter_in_one_line():
    p = _cli(str(BAG), "--detector", EXAMPLE, "--param", "presence=1")
    assert p.returncode == 2
    assert p.stderr.strip().splitlines() == [
        "rail-dyn: error: detector: unknown key 'presence'; allowed keys: error_n, "
        "merge_gap_s, min_pulse_s, presence_n, warn_n"]


def test_every_scored_wheel_gets_its_true_level_and_the_report_a_confusion_table():
    """The level a wheel's true peak deserves (force thresholds only: AAR 65 kips WARN, 90
    kips ERROR) beside the detector's, and the table true x detected over the run."""
    from rail_dyn.wayside.impact_detector import KIPS
    from rail_dyn.service.detect_replay import true_level
    assert [true_level(f * KIPS) for f in (64.9, 65.0, 89.9, 90.0)] == \
        ["OK", "WARN", "WARN", "ERROR"]
    got = json.loads(_cli(str(BAG), "--json").stdout)
    levels = {(r["wheel"], r["side"]): (r["true_level"], r["level"]) for r in got["passages"]}
    assert levels[("axle_1", "left")] == ("WARN", "WARN")  # 323 kN true, 310 kN read
    assert sum(v == ("OK", "OK") for v in levels.values()) == 3
    c = got["confusion"]
    assert c["WARN"]["WARN"] == 1 and c["OK"]["OK"] == 3
    assert sum(n for row in c.values() for n in row.values()) == len(levels)
    # stricter thresholds move the truth and the detector alike
    strict = json.loads(_cli(str(BAG), "--json", "--param", "warn_n=170000.0").stdout)
    t = {(r["wheel"], r["side"]): r["true_level"] for r in strict["passages"]}
    assert t[("axle_1", "right")] == "WARN" and t[("axle_2", "left")] == "WARN"
