"""A day of traffic at a site: the day drawn from its seed, its spec checked before any work,
the built-in day's cases, and a small day run end to end on a 2-worker LocalCluster through
the command line (rows a wheel, resume, the day's figures and plot)."""

import json
import subprocess
import sys
from pathlib import Path

import pytest

from rail_dyn import ScenarioError
from rail_dyn.model.consist import load_train, train_from_mapping
from rail_dyn.model.scenario import load_scenario
from rail_dyn.model.traffic import day_trains, traffic_spec

ROOT = Path(__file__).resolve().parents[1]


def test_a_day_is_drawn_from_its_seed_and_train_i_does_not_depend_on_the_day_length():
    spec = traffic_spec({"cars": 3000, "seed": 5})
    day = day_trains(spec)
    assert day == day_trains(traffic_spec({"cars": 3000, "seed": 5}))
    cars = [t.n_cars for t in day]
    assert sum(cars) >= 3000 and sum(cars[:-1]) < 3000  # drawn until the cars reach it
    assert [t.hour for t in day] == sorted(t.hour for t in day)
    assert all(0 <= t.hour < 24 for t in day)
    for t in day:
        lo, hi = spec.unit_cars if t.kind == "unit" else spec.manifest_cars
        assert lo <= t.n_cars <= hi and 40.0 <= t.speed_kmh <= 97.0
        train = train_from_mapping(t.train, t.train["name"])
        assert train.n_cars == t.n_cars
        assert sum(c.load == "loaded" for c in train.cars) == t.loaded_cars
        if t.kind == "unit":  # one load the whole train
            assert t.loaded_cars in (0, t.n_cars)
    short = day_trains(traffic_spec({"cars": 300, "seed": 5}))
    assert [(t.kind, t.n_cars, t.speed_kmh, t.train["cars"], t.train["population"])
            for t in short] == [(t.kind, t.n_cars, t.speed_kmh, t.train["cars"],
                                 t.train["population"]) for t in day[:len(short)]]
    other = day_trains(traffic_spec({"cars": 3000, "seed": 6}))
    assert [t.train for t in other] != [t.train for t in day]
    # the defect population draws what it says, over the day's 24,000-odd wheels
    wheels = 8 * sum(cars)
    flats = sum(1 for t in day for _, d in train_from_mapping(t.train).defects
                if d.type == "wheel_flat")
    assert 0.5 * 0.01 * wheels < flats < 1.5 * 0.01 * wheels


@pytest.mark.parametrize("traffic, match", [
    ({"unit_cars": [120, 100]}, r"traffic\.unit_cars: got \[120, 100\]; allowed: \[min, max\]"),
    ({"speed_kmh_mean": -5.0},
     r"traffic\.speed_kmh_mean: got -5\.0; allowed: a finite number > 0"),
    ({"flat_fraction": 0.6, "shelling_fraction": 0.6},
     r"traffic: the defect fractions add to 1\.2"),
    ({"car_type": "tank"}, r"traffic\.car_type: .*'coal_286k'"),
    ({"cars": 10, "bogus": 1}, r"traffic: unknown key 'bogus'"),
])
def test_a_bad_traffic_spec_names_the_field_before_any_work(tmp_path, traffic, match):
    import yaml
    spec = tmp_path / "day.yaml"
    spec.write_text(yaml.safe_dump({"base": "unit_train_100", "traffic": traffic}))
    run = subprocess.run([sys.executable, "-m", "rail_dyn", "campaign", str(spec), "--out",
                          str(tmp_path / "out")], capture_output=True, text=True, cwd=ROOT)
    assert run.returncode == 2 and __import__("re").search(match, run.stderr), run.stderr
    assert not (tmp_path / "out").exists()


def test_a_day_refuses_what_the_traffic_sets_and_a_one_truck_base():
    from rail_dyn.service.campaign import spec_from_mapping
    with pytest.raises(ScenarioError, match=r"axes\.speed_kmh: given with traffic:"):
        spec_from_mapping({"base": "unit_train_100", "traffic": {"cars": 2},
                           "axes": {"speed_kmh": [50.0]}})
    with pytest.raises(ScenarioError, match=r"set\.train: given with traffic:"):
        spec_from_mapping({"base": "unit_train_100", "traffic": {"cars": 2},
                           "set": {"train": "short_mixed_5"}})
    with pytest.raises(ScenarioError, match=r"base: got 'wayside_wheel_flat', a scenario of "
                                            r"one truck"):
        spec_from_mapping({"base": "wayside_wheel_flat", "traffic": {"cars": 2}})


def test_a_train_given_in_place_is_the_train_its_file_holds():
    import yaml
    data = yaml.safe_load((ROOT / "rail_dyn" / "trains" / "short_mixed_5.yaml").read_text())
    sc = load_scenario("unit_train_100", {"train": dict(data, name="short_mixed_5"),
                                          "distance_m": 120.0})
    assert sc.load_train() == load_train("short_mixed_5")
    with pytest.raises(ScenarioError, match=r"cars\[0\]\.load: got 'full'"):
        load_scenario("unit_train_100", {"train": {"cars": [{"load": "full"}]}})


def test_the_builtin_day_expands_into_trains_that_each_pass_the_site():
    from rail_dyn.service.campaign import load_spec
    spec = load_spec("site_day", allow_long=True)
    assert spec.day["cars"] >= 3000 and 25 <= spec.day["trains"] <= 45
    assert len(spec.cases) == spec.day["trains"]
    names = set()
    for c in spec.cases[:3] + spec.cases[-2:]:  # each case's scenario loads and plans
        sc = load_scenario(spec.base, c.overrides)
        assert sc.integrator.dt_rule == "accuracy"
        names.add(sc.load_train().name)
        assert c.tags["cars"] == sc.load_train().n_cars
    assert len(names) == 5
    small = load_spec("site_day", overrides={"traffic.cars": 300, "traffic.seed": 2})
    assert small.day["cars"] >= 300 and len(small.cases) < len(spec.cases)
    with pytest.raises(ScenarioError, match=r"--set bogus: not a campaign key"):
        load_spec("site_day", overrides={"bogus": 1})


DAY = {"base": "unit_train_100", "set": {"integrator.dt_rule": "accuracy"},
       "traffic": {"cars": 2, "seed": 36, "unit_cars": [1, 2], "manifest_cars": [1, 2],
                   "flat_fraction": 0.15, "flat_length_m": [0.06, 0.08]},
       "detectors": [{"name": "crib"}]}


@pytest.mark.slow
def test_a_small_day_runs_on_two_workers_resumes_and_reports_its_trains(tmp_path):
    import yaml

    from rail_dyn.service.campaign import spec_from_mapping
    from rail_dyn.service.campaign_runner import read_results
    spec_file = tmp_path / "day.yaml"
    spec_file.write_text(yaml.safe_dump(DAY))
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "rail_dyn", "campaign", str(spec_file), "--out", str(out),
           "--workers", "2"]
    run = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=900)
    spec = spec_from_mapping(DAY, "day")
    n = len(spec.cases)
    assert run.returncode == 0 and f"{n} cases run" in run.stdout, run.stderr
    assert f"the day: {n} trains" in run.stderr
    rows = read_results(out).to_pylist()
    day = day_trains(traffic_spec(DAY["traffic"]))
    for t in day:  # a row a wheel of each train, its defects the train's own
        mine = [r for r in rows if r["traffic.train_index"] == t.index]
        assert len(mine) == 8 * t.n_cars
        assert {r["traffic.train_kind"] for r in mine} == {t.kind}
        drawn = train_from_mapping(t.train).defects
        assert sum(r["defect_count"] for r in mine) == len(drawn)
        assert all(abs(r["run.speed_kmh"] - t.speed_kmh) < 1e-9 for r in mine)
    flats = [r for r in rows if r["defect_kind"] == "wheel_flat"]
    assert flats, "the seed draws a flat; pick another if the draw changes"
    again = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert again.returncode == 0 and f"0 cases run, {n} already done" in again.stdout
    ev = subprocess.run([sys.executable, "-m", "rail_dyn", "evaluate", str(out), "--json"],
                        capture_output=True, text=True, cwd=ROOT, timeout=120)
    figs = json.loads(ev.stdout)["crib"]["day"]
    assert figs["trains"] == n and figs["cars"] == sum(t.n_cars for t in day)
    assert [p["train"] for p in figs["per_train"]] == list(range(1, n + 1))
    assert figs["wheels"] == 8 * figs["cars"]
    assert sum(p["warn"] + p["error"] for p in figs["per_train"]) == figs["alarms"] == sum(
        r["level"] in ("WARN", "ERROR") for r in rows)
    assert figs["cpu_s_per_car"] > 0
    txt = subprocess.run([sys.executable, "-m", "rail_dyn", "evaluate", str(out)],
                         capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert f"the day, crib: {n} trains" in txt.stdout
    pl = subprocess.run([sys.executable, "-m", "rail_dyn", "plot-campaign", str(out)],
                        capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert pl.returncode == 0 and (out / "plots" / "day.png").stat().st_size > 10_000
