"""The site as data: generated sites, the layout written into bags and read by the detector,
coverage of the wheels' circumference, defects that strike where no circuit sees them."""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rail_dyn import load_scenario
from rail_dyn.model.site import (DEFAULT_SITE, SITE_PRESETS, SiteLayout, SiteSensor,
                                 site_from_values, site_layout, strike_circuits,
                                 tread_spans, wheel_coverage)

ROOT = Path(__file__).resolve().parents[1]
C = 2 * math.pi * 0.4572   # a 36 in wheel's circumference, m


def test_a_generated_site_equals_its_hand_written_sensors(tmp_path):
    f = tmp_path / "g.yaml"
    f.write_text("extends: paper_wheel_flat\ndistance_m: 6.6\noutput: {sleepers: false}\n"
                 "site: {preset: short_zone}\nsensors:\n"
                 "  - {name: sleeper_2, kind: sleeper, sleeper_index: 2}\n"
                 "  - {name: sleeper_4, kind: sleeper, sleeper_index: 4}\n"
                 "  - {name: sleeper_6, kind: sleeper, sleeper_index: 6}\n"
                 "  - {name: rail_left_2p1, kind: rail, rail: left, chainage_m: 2.124}\n"
                 "  - {name: rail_right_2p1, kind: rail, rail: right, chainage_m: 2.124}\n")
    assert load_scenario(f).sensors == load_scenario("wayside_wheel_flat").sensors
    # its numbers are axes: a campaign sweeps site.cribs; a listed sensor of the same name
    # replaces a generated one
    long = load_scenario(f, {"site.cribs": 12})
    assert [s.name for s in long.sensors if s.kind == "crib"][-1] == "crib_12_right"
    one = load_scenario(f, {"site.rails": "left", "site.first_sleeper": 3, "site.cribs": 2})
    assert [s.name for s in one.sensors if s.kind == "crib"] == ["crib_3_left", "crib_4_left"]
    wl = load_scenario("wayside_wild_long")
    assert len([s for s in wl.sensors if s.kind == "crib"]) == 24
    assert all(p["source"] for p in SITE_PRESETS.values())


def test_the_layout_places_each_circuit_on_the_scenarios_track():
    sc = load_scenario("wayside_wheel_flat", {"track.sleeper.spacing_m": 0.5})
    lay = site_layout(sc)
    c = lay.sensor("crib_3_left")
    assert c.chainage_m == pytest.approx(3.5 * 0.5)
    assert (c.gauge_from_m, c.gauge_to_m) == pytest.approx((1.625, 1.875))  # quarter bays
    assert lay.segment_mass_kg("crib_3_left") == pytest.approx(7850 * 85.9e-4 * 0.25)
    # as the bag's statuses, and back
    assert site_from_values(dict(lay.as_values())) == lay
    # the paper's track: what the detector assumed before sites were in bags
    assert site_layout(load_scenario("wayside_wheel_flat")).cribs == DEFAULT_SITE.cribs


def test_coverage_equals_a_hand_computation():
    one = SiteLayout(0.6, 67.4, (SiteSensor("crib_1_left", "crib", "left", 0.9, 1, 0.75,
                                            1.05),))
    # one circuit, passed once: its gauge span over the circumference
    assert wheel_coverage(one, "left", 0.0, 3.0, C) == pytest.approx(0.3 / C)
    assert wheel_coverage(one, "right", 0.0, 3.0, C) == 0.0
    # a run that ends inside it: the part rolled over
    assert wheel_coverage(one, "left", 0.0, 0.85, C) == pytest.approx(0.1 / C)
    # the short zone, against a brute-force count of the tread in 0.1 mm bins (by hand:
    # spans 0.0101, 0.3035, 0.4653 (cribs 1 and 6 overlap on the tread), 0.3035, 0.3035,
    # 0.2934 m: 1.679 m of 2.873, 58.5 %)
    lay = site_layout(load_scenario("wayside_wheel_flat"))
    d = np.arange(0.0, 6.6, 1e-5)
    seen = np.zeros(int(C / 1e-4) + 1, bool)
    inside = np.zeros(d.size, bool)
    for c in lay.cribs:
        if c.rail == "left":
            inside |= (d >= c.gauge_from_m) & (d <= c.gauge_to_m)
    seen[(np.mod(d[inside], C) / 1e-4).astype(int)] = True
    assert wheel_coverage(lay, "left", 0.0, 6.6, C) == pytest.approx(seen.mean(), abs=2e-4)
    assert wheel_coverage(lay, "left", 0.0, 6.6, C) == pytest.approx(1.6793 / C, abs=1e-4)
    # the long site sees more of the wheel
    wl = site_layout(load_scenario("wayside_wild_long"))
    assert wheel_coverage(wl, "left", 0.0, 10.6, C) > wheel_coverage(lay, "left", 0.0, 6.6, C)
    # a flat at 1.33 m strikes at 1.33 and 4.20 m: between crib 1 and 2's spans, and past
    # crib 6's; at 1.20 m it strikes inside crib 6 on its second turn (4.07 m)
    assert strike_circuits(lay, "left", 0.0, 6.6, C, 1.33) == []
    assert strike_circuits(lay, "left", 0.0, 6.6, C, 1.20) == ["crib_6_left"]


def _run_detect(tmp_path, name, *sets):
    bag = tmp_path / name
    args = [a for s in sets for a in ("--set", s)]
    p = subprocess.run([sys.executable, "-m", "rail_dyn", "run", "wayside_wheel_flat", *args,
                        "--out", str(bag)], capture_output=True, text=True, cwd=ROOT,
                       timeout=600)
    assert p.returncode == 0, p.stderr
    p = subprocess.run([sys.executable, "-m", "rail_dyn", "detect", str(bag), "--json"],
                       capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert p.returncode == 0, p.stderr
    return {r["key"]: r for r in json.loads(p.stdout)["passages"]}


@pytest.mark.slow
@pytest.mark.parametrize("spacing", [0.5, 0.65])
def test_the_detector_reads_speed_and_the_flat_on_another_spacing(tmp_path, spacing):
    """The detector places the circuits by the site the bag records: speed within 1 % on
    every wheel (it held 0.6069 m and read 121-125 km/h on a 0.5 m site), and the flat at
    the level its truth has, within 5 % of its true peak in the zone."""
    rows = _run_detect(tmp_path, "bag", f"track.sleeper.spacing_m={spacing}")
    assert len(rows) == 4
    for r in rows.values():
        assert r["speed_kmh"] == pytest.approx(100.0, rel=0.01), r
    flat = rows["axle_1/left"]
    assert flat["level"] == flat["true_load_level"], flat
    assert abs(flat["error_pct"]) < 5.0, flat


@pytest.mark.slow
def test_a_defect_striking_between_circuits_is_reported_not_observable(tmp_path):
    rows = _run_detect(tmp_path, "bag", "defects.0.first_contact_m=1.33")
    flat = rows["axle_1/left"]
    assert flat["defect_observable"] is False and flat["defect_struck_in"] == ""
    assert 0.5 < flat["coverage"] < 0.7
    sound = rows["axle_1/right"]
    assert sound["defect_observable"] is None


def test_every_bag_records_its_site_with_the_sample_rate(tmp_path):
    from rail_dyn.service.detect_replay import bag_site
    bag = tmp_path / "bag"
    p = subprocess.run([sys.executable, "-m", "rail_dyn", "run", "wayside_wheel_flat", "--set",
                        "distance_m=0.05", "--set", "track.sleeper.spacing_m=0.55", "--out",
                        str(bag)], capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert p.returncode == 0, p.stderr
    sc = load_scenario("wayside_wheel_flat", {"track.sleeper.spacing_m": 0.55})
    got = bag_site(bag)
    assert got.cribs == site_layout(sc).cribs and got.sleeper_spacing_m == 0.55
    assert got.sample_rate_hz == pytest.approx(1 / (18 * sc.dt))  # outputs every 18 steps


def test_rail_dyn_site_prints_coverage_and_draws_the_site(tmp_path):
    pytest.importorskip("matplotlib")
    p = subprocess.run([sys.executable, "-m", "rail_dyn", "site", "wayside_wheel_flat", "--set",
                        "defects.0.first_contact_m=1.33", "--plots", str(tmp_path)],
                       capture_output=True, text=True, cwd=ROOT, timeout=300)
    assert p.returncode == 0, p.stderr
    assert "axle_1/left   coverage   58%  struck outside every circuit" in p.stdout, p.stdout
    png = tmp_path / "site.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 20_000


def _detect_json(bag, *params):
    args = [a for s in params for a in ("--param", s)]
    p = subprocess.run([sys.executable, "-m", "rail_dyn", "detect", str(bag), "--json", *args],
                       capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)


def _circuit_peaks_by_hand(t, force, x, layout, side):
    """What the circuits read at most of a wheel's force alone, by hand: its force times
    1 between a circuit's gauge sections, 1 - 3s^2 + 2s^3 within the element (a quarter
    spacing, the paper's 4 elements a bay) beyond each (s: the distance over it), else 0."""
    h = layout.sleeper_spacing_m / 4
    weight = np.zeros(len(x))
    for c in layout.cribs:
        if c.rail != side:
            continue
        for i, xi in enumerate(x):
            if c.gauge_from_m <= xi <= c.gauge_to_m:
                w = 1.0
            else:
                s = min(abs(xi - c.gauge_from_m), abs(xi - c.gauge_to_m)) / h
                w = 1 - 3 * s**2 + 2 * s**3 if s < 1 else 0.0
            weight[i] = max(weight[i], w)
    return float((np.asarray(force) * weight).max())


@pytest.mark.slow
def test_a_round_wheel_behind_a_flat_reads_its_own_load_not_the_flats_impact(tmp_path):
    """An 80 mm flat at 90 km/h on the first 6 circuits of the long site loads empty cribs
    with its impact (pulses at one time on several cribs, on no wheel's line). Taking the
    k-th pulse on each crib for the k-th wheel read the round wheel behind it at the flat's
    355.9 kN; the wheels' lines read it at its own load: within 10 % of what the circuits
    read of its force (measured +0.8 %), level OK, every wheel's speed within 1 %. The
    circuits' truth is checked against a computation by hand from the contact forces."""
    from msg_adapters.replay import contact_forces
    from rail_dyn.service.detect_replay import bag_site
    sets = {"site.cribs": 6, "speed_kmh": 90.0, "defects.0.length_m": 0.08,
            "defects.0.first_contact_m": 1.4283953719619857}
    bag = tmp_path / "bag"
    args = [a for k, v in sets.items() for a in ("--set", f"{k}={v}")]
    p = subprocess.run([sys.executable, "-m", "rail_dyn", "run", "wayside_wild_long", *args,
                        "--out", str(bag)], capture_output=True, text=True, cwd=ROOT,
                       timeout=600)
    assert p.returncode == 0, p.stderr
    sc = load_scenario("wayside_wild_long", sets)
    t, force = contact_forces(bag)
    report = _detect_json(bag)
    rows = {r["key"]: r for r in report["passages"]}
    assert len(rows) == 4
    for i, key in enumerate(("axle_1/left", "axle_1/right", "axle_2/left", "axle_2/right")):
        axle, side = key.split("/")
        x = sc.vehicle_start_m - (sc.vehicle.truck_wheelbase_m if axle == "axle_2" else 0) \
            + sc.speed * t
        hand = _circuit_peaks_by_hand(t, force[:, i], x, bag_site(bag), side)
        assert rows[key]["true_circuit_peak_kn"] == pytest.approx(hand / 1e3, rel=1e-9)
        assert rows[key]["speed_kmh"] == pytest.approx(90.0, rel=0.01), rows[key]
    behind = rows["axle_2/left"]
    assert behind["level"] == "OK" and abs(behind["circuit_error_pct"]) < 10.0, behind
    assert rows["axle_1/left"]["level"] in ("WARN", "ERROR")
    xt = report["summary"]["crosstalk"]
    assert xt["n"] == 3 and abs(xt["worst_pct"]) < 10.0, xt


@pytest.mark.slow
def test_a_trains_in_circuit_truth_equals_its_contact_forces_over_the_gauges(tmp_path):
    """A train's passage computes each wheel's in-circuit peak while it steps; the bag's
    truth contact forces (each wheel's chainage and force a sample) give the same by hand."""
    from msg_adapters.replay import _payloads, namespace_of
    from msg_adapters.typestore import deserialize
    from rail_dyn.service.detect_replay import bag_site
    train = tmp_path / "one.yaml"
    train.write_text("cars:\n  - {type: coal_286k, load: loaded}\ndefects:\n"
                     "  - {car: 1, axle: 2, side: left, type: wheel_flat, length_m: 0.08, "
                     "shape: fresh, first_contact_m: 1.2}\n")
    f = tmp_path / "t.yaml"
    f.write_text(f"extends: short_mixed_5\ntrain: {train}\ndistance_m: 24.0\n")
    bag = tmp_path / "bag"
    p = subprocess.run([sys.executable, "-m", "rail_dyn", "run", str(f), "--out", str(bag)],
                       capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert p.returncode == 0, p.stderr
    ns = namespace_of(bag)
    topic = f"{ns}/wayside/truth/contact_forces"
    series: dict = {}
    for data in _payloads(bag, [topic])[topic]:
        js = deserialize("sensor_msgs/msg/JointState", data)
        for n, x, e in zip(js.name, js.position, js.effort):
            series.setdefault(n, []).append((x, e))
    layout = bag_site(bag)
    report = _detect_json(bag)
    rows = {r["key"]: r for r in report["passages"]}
    assert len(rows) == 8
    for key, xe in series.items():
        a = np.array(xe)
        hand = _circuit_peaks_by_hand(None, a[:, 1], a[:, 0], layout, key.split("/")[2])
        assert rows[key]["true_circuit_peak_kn"] == pytest.approx(hand / 1e3, rel=1e-6), key
    xt = report["summary"]["crosstalk"]
    assert xt["n"] >= 4 and abs(xt["worst_pct"]) < 10.0, xt
    # a train's wheels carry their coverage and where their defects struck, as one truck's
    assert all(0.5 < r["coverage"] < 0.7 for r in rows.values())
    flat = rows["1/2/left"]
    assert flat["defect_observable"] is not None, flat
    assert rows["1/1/left"]["defect_observable"] is None


def test_tread_spans_split_at_a_whole_turn_that_rounds_below_itself():
    """A crib span that crosses the 7th whole turn of the wheel at x0 = -19.3201 m: the
    turn's end k C divided by C rounds to just below k, which once split the span at the
    same point for ever (a train's coverage ran out of memory). Now it ends, and the tread
    it covers equals a count on a 0.1 mm grid of the tread."""
    lay, x0 = DEFAULT_SITE, -19.320105983239554
    spans = tread_spans(lay, "left", x0, 60.0, C)
    assert 0 < len(spans) <= 12   # 6 circuits, each split at most once
    grid = np.zeros(int(C / 1e-4) + 1, dtype=bool)
    for c in lay.cribs:
        if c.rail == "left":
            x = np.arange(c.gauge_from_m, c.gauge_to_m, 1e-5)
            grid[(((x - x0) % C) / 1e-4).astype(int)] = True
    assert sum(b - a for a, b in spans) == pytest.approx(grid.sum() * 1e-4, abs=2e-3)


@pytest.mark.parametrize("args, says", [
    (["run", "short_mixed_5", "--workers", "0"], "--workers: got 0; allowed: >= 1"),
    (["run", "wayside_wheel_flat", "--workers", "2"], "--workers: got 2; allowed: 1 for one"),
    (["run", "short_mixed_5", "--set", "train_defect_reach_m=-1"],
     "train_defect_reach_m: got -1; allowed"),
    (["run", "wayside_wheel_flat", "--set", "integrator.dt_rule=fast"],
     "integrator.dt_rule: got 'fast'; allowed: one of 'paper', 'accuracy'"),
    (["detect", "bags/wayside_wheel_flat", "--param", "window=foo"],
     "detector.window: got 'foo'; allowed: one of 'pulse', 'gauge'")])
def test_the_new_options_refuse_bad_values_in_one_line(tmp_path, args, says):
    if args[0] == "run":
        args = args + ["--out", str(tmp_path / "bag")]
    p = subprocess.run([sys.executable, "-m", "rail_dyn", *args], capture_output=True,
                       text=True, cwd=ROOT, timeout=120)
    assert p.returncode == 2 and says in p.stderr, p.stderr
    assert len(p.stderr.strip().splitlines()) == 1 and not (tmp_path / "bag").exists()
