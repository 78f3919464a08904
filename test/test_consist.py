"""Trains (rail_dyn/model/consist.py): cars, trucks, wheel addresses, the defect population and the
errors a bad consist gets before any work."""

import math

import pytest

from rail_dyn import ScenarioError
from rail_dyn.model.consist import CAR_TYPES, LB_KG, load_train, train_from_mapping

G = 9.81
FT = 0.3048


def test_the_unit_train_is_100_loaded_286k_cars_on_200_trucks():
    t = load_train("unit_train_100")
    trucks = t.trucks()
    assert (t.n_cars, len(trucks)) == (100, 200)
    assert t.length_m() == pytest.approx(100 * (53 + 1 / 12) * FT, rel=1e-12)
    # a loaded 286k car puts 286,000 lb on its 8 wheels
    for tr in (trucks[0], trucks[-1]):
        assert tr.vehicle.static_wheel_load() == pytest.approx(286_000 * LB_KG * G / 8,
                                                               rel=1e-12)


def test_loads_and_masses_reach_the_trucks():
    t = load_train("short_mixed_5")
    w = [tr.vehicle.static_wheel_load() for tr in t.trucks()]
    assert w[2] == pytest.approx(49_400 * LB_KG * G / 8, rel=1e-12)        # car 2 empty
    paper = CAR_TYPES["paper_car"]
    assert t.trucks()[4].vehicle.car_body_mass_kg == pytest.approx(56_900, rel=1e-12)
    assert paper.gross_rail_load_kg * G / 8 == pytest.approx(w[4], rel=1e-12)
    t2 = train_from_mapping({"cars": [{"type": "coal_286k", "mass_kg": 100_000.0}]})
    assert t2.trucks()[0].vehicle.static_wheel_load() == pytest.approx(100_000 * G / 8)


def test_wheels_are_addressed_by_car_axle_and_side():
    """Axles 1-2 are the car's leading truck (wheelsets 1, 2), 3-4 its trailing one; the
    trucks of coupled cars sit L - truck centres apart, their nearest axles ~2 m apart."""
    t = train_from_mapping({"cars": [{"repeat": 3}], "defects": [
        {"car": 2, "axle": a, "side": s, "type": "wheel_flat", "length_m": 0.05}
        for a, s in ((1, "left"), (2, "right"), (3, "left"), (4, "right"))]})
    tr = t.trucks()
    got = {(x.car, x.truck): sorted(d.wheel for d in x.defects) for x in tr}
    assert got[(2, 1)] == ["w1_left", "w2_right"] and got[(2, 2)] == ["w1_left", "w2_right"]
    assert all(not v for k, v in got.items() if k[0] != 2)
    assert [tr[2].axle(1), tr[2].axle(2), tr[3].axle(1), tr[3].axle(2)] == [1, 2, 3, 4]
    ct = CAR_TYPES["coal_286k"]
    assert tr[0].centre_m == pytest.approx(-(ct.length_over_couplers_m - ct.truck_centres_m) / 2)
    gap = tr[1].centre_m - tr[2].centre_m  # car 1 trailing to car 2 leading truck
    assert gap == pytest.approx(ct.length_over_couplers_m - ct.truck_centres_m)
    assert 1.5 < gap - tr[0].vehicle.truck_wheelbase_m < 3.0


def test_the_defect_population_is_seeded_and_follows_its_fractions():
    spec = {"cars": [{"repeat": 50}], "population": {"seed": 7, "flat_fraction": 0.1,
                                                     "flat_length_m": [0.03, 0.06]}}
    a, b = train_from_mapping(spec), train_from_mapping(spec)
    assert a.defects == b.defects and a.defects
    other = train_from_mapping({**spec, "population": {**spec["population"], "seed": 8}})
    assert other.defects != a.defects
    n = len(a.defects)  # 400 wheels at 10 %: binomial, 3 sigma = 18
    assert 40 - 18 < n < 40 + 18
    assert all(0.03 <= d.length_m <= 0.06 for _, d in a.defects)
    every = train_from_mapping({"cars": [{}], "population": {"flat_fraction": 1.0}})
    assert sorted(k for k, _ in every.defects) == sorted(
        (1, ax, s) for ax in range(1, 5) for s in ("left", "right"))


FLAT = {"type": "wheel_flat", "length_m": 0.05, "first_contact_m": 1.0}
BAD = [
    ({"cars": [{}], "defects": [{"car": 2, "axle": 1, "side": "left", **FLAT}]},
     r"defects\[0\]\.car: got 2; allowed: an integer 1-1"),
    ({"cars": [{}], "defects": [{"car": 1, "axle": 5, "side": "left", **FLAT}]},
     r"defects\[0\]\.axle: got 5; allowed: 1-4"),
    ({"cars": [{}], "defects": [{"car": 1, "axle": 1, "side": "middle", **FLAT}]},
     r"defects\[0\]\.side: got 'middle'; allowed: left, right"),
    ({"cars": [{}], "defects": [{"car": 1, "axle": 1, "side": "left", **FLAT},
                                {"car": 1, "axle": 1, "side": "left", **FLAT,
                                 "first_contact_m": 1.03}]},
     r"defects\[1\]: overlaps defects\[0\] on car 1 axle 1 left"),
    ({"cars": [{}], "defects": [{"car": 1, "axle": 1, "side": "left", "type": "crushed_head",
                                 "position_m": 3.0}]},
     r"defects\[0\]\.type: got 'crushed_head'; allowed on a train's wheel"),
    ({"cars": [{"type": "tank"}]}, r"cars\[0\]\.type: got 'tank'; allowed: one of"),
    ({"cars": [{"mass_kg": 1000.0}]}, r"cars\[0\]\.mass_kg: got 1000; allowed for a coal_286k"),
    ({"cars": [{"repeat": 0}]}, r"cars\[0\]\.repeat: got 0; allowed: an integer 1-1000"),
    ({"cars": []}, r"cars: got \[\]; allowed: a non-empty list"),
    ({"cars": [{}], "population": {"flat_fraction": 0.7, "shelling_fraction": 0.6}},
     r"population: the fractions add to 1\.3; allowed: <= 1"),
    ({"cars": [{}], "population": {"flat_length_m": [0.08, 0.02]}},
     r"population\.flat_length_m: got \[0\.08, 0\.02\]; allowed: \[min, max\]"),
]


@pytest.mark.parametrize("spec,match", BAD, ids=[m[:28] for _, m in BAD])
def test_a_bad_consist_is_refused_naming_the_field(spec, match):
    with pytest.raises(ScenarioError, match=match):
        train_from_mapping(spec)


def test_missing_empty_and_truncated_train_files_are_one_clear_error(tmp_path):
    (tmp_path / "empty.yaml").write_text("")
    (tmp_path / "cut.yaml").write_text("cars: [{type: coal_286k, load: lo")
    for src, match in ((tmp_path / "none.yaml", r"no such file; built-ins: short_mixed_5"),
                       (tmp_path / "empty.yaml", r"expected a mapping with 'cars'"),
                       (tmp_path / "cut.yaml", r"not valid YAML"),
                       ("no_train", r"not a built-in; built-ins: short_mixed_5")):
        with pytest.raises(ScenarioError, match=match):
            load_train(src)


def test_a_train_longer_than_the_run_is_refused():
    t = load_train("short_mixed_5")
    t.check_run(distance_m=100.0, site_m=5.0)
    with pytest.raises(ScenarioError, match=r"distance_m: got 60; allowed: >= 90\.9 m for "
                                            r"this train \(5 cars, 80\.9 m\)"):
        t.check_run(distance_m=60.0, site_m=5.0)
    assert math.isclose(t.length_m(), 5 * (53 + 1 / 12) * FT)
