"""Several trucks on one window: every kernel against the reference path, the
static loads of mixed trucks, and a train's passage by groups against single-truck runs."""

from dataclasses import replace

import numpy as np
import pytest

from rail_dyn import ScenarioError, Simulation, load_scenario
from rail_dyn.model.consist import train_from_mapping
from rail_dyn.stepping.kernels import have_numba
from rail_dyn.model.passage_plan import truck_groups
from rail_dyn.stepping.passage import plan_passage
from rail_dyn.model.statics import solve_static
from rail_dyn.model.system import CoupledSystem, TruckPlacement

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


@needs_numba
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
    """The target: a train whose one defect is the paper's 50 mm flat gives that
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
    assert len(truths) == 16 and n_samples == p.steps // 18 - p.first_step // 18 + 1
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


TWO_CARS = {"cars": [{"type": "coal_286k", "load": "loaded"},
                     {"type": "coal_286k", "load": "empty"}],
            "defects": [{"car": 2, "axle": 2, "side": "right", "type": "wheel_flat",
                         "length_m": 0.05, "shape": "fresh", "first_contact_m": 1.0}]}


@pytest.fixture(scope="module")
def train_bag(tmp_path_factory):
    """`rail-dyn run` of a 2-car train (loaded + empty, a flat) into a bag, in a subprocess."""
    import subprocess
    import sys

    import yaml
    d = tmp_path_factory.mktemp("train")
    (d / "two.yaml").write_text(yaml.safe_dump(TWO_CARS))
    (d / "sc.yaml").write_text(yaml.safe_dump({
        "extends": "wayside_wheel_flat", "train": str(d / "two.yaml"), "defects": [],
        "vehicle_start_m": -3.0, "distance_m": 45.0}))
    out = d / "bag"
    run = subprocess.run([sys.executable, "-m", "rail_dyn", "run", str(d / "sc.yaml"),
                          "--out", str(out)], capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    return out, run.stdout


@needs_numba
@pytest.mark.slow
def test_a_train_run_on_two_workers_writes_the_same_bag_to_the_byte(train_bag, tmp_path):
    """`--workers 2`: the groups of trucks run in two processes, their samples summed in the
    parent in the serial order: the bag is the serial one's, byte for byte."""
    import subprocess
    import sys
    serial, _ = train_bag
    out = tmp_path / "bag"   # the same bag name: the file names inside are the same
    run = subprocess.run([sys.executable, "-m", "rail_dyn", "run", str(serial.parent / "sc.yaml"),
                          "--out", str(out), "--workers", "2"], capture_output=True, text=True,
                         timeout=600)
    assert run.returncode == 0, run.stderr
    a = sorted(p.name for p in serial.iterdir())
    assert a == sorted(p.name for p in out.iterdir())
    for name in a:
        assert (serial / name).read_bytes() == (out / name).read_bytes(), name


@needs_numba
def test_a_train_bag_has_no_topic_a_wheel_and_decodes_independently(train_bag):
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    from msg_adapters.bag import mcap_path
    out, stdout = train_bag
    assert "16 wheels passed" in stdout
    topics, truth, aei, forces = set(), {}, [], []
    with open(mcap_path(out), "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, msg in reader.iter_decoded_messages():
            topics.add(channel.topic)
            if channel.topic.endswith("/wayside/truth/wheels"):
                for st in msg.status:
                    truth[st.name] = {kv.key: kv.value for kv in st.values}
            elif channel.topic.endswith("/wayside/aei"):
                aei.append({kv.key: kv.value for kv in msg.status[0].values})
            elif channel.topic.endswith("/wayside/truth/contact_forces"):
                forces.append((tuple(msg.name), max(msg.effort, default=0.0)))
    assert not any("/wheels/" in t for t in topics)
    assert len(truth) == 16 and "2/2/right" in truth
    assert [e["event"] for e in aei] == ["train_start", "car", "car", "train_end"]
    assert [e.get("type") for e in aei[1:3]] == ["coal_286k", "coal_286k"]
    assert [e.get("load") for e in aei[1:3]] == ["loaded", "empty"]
    loaded = float(truth["1/1/left"]["nominal_n"])
    empty = float(truth["2/1/left"]["nominal_n"])
    assert loaded > 5 * empty > 0
    # the flat: the largest ratio of the train, and its force in the truth stream too
    ratios = {k: float(v["ratio"]) for k, v in truth.items()}
    assert max(ratios, key=ratios.get) == "2/2/right" and ratios["2/2/right"] > 2
    assert max(f for names, f in forces if "2/2/right" in names) >= \
        0.99 * float(truth["2/2/right"]["true_peak_n"])
    # the names of a truth sample: a group's wheels (one or two trucks), never a 16-name list
    assert {len(n) for n, _ in forces} <= {0, 4, 8, 12}


@pytest.fixture(scope="module")
def train_report(train_bag):
    """`rail-dyn detect BAG --json` of the 2-car train's bag, in a subprocess."""
    import json
    import subprocess
    import sys
    out, _ = train_bag
    run = subprocess.run([sys.executable, "-m", "rail_dyn", "detect", str(out), "--json"],
                         capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    return json.loads(run.stdout)


@needs_numba
def test_detect_names_every_wheel_of_the_train_and_scores_it(train_report):
    rep = train_report
    keys = [p["key"] for p in rep["passages"]]
    assert sorted(keys) == sorted(f"{c}/{a}/{s}" for c in (1, 2) for a in range(1, 5)
                                  for s in ("left", "right"))
    assert all(p["level"] != "MISSED" for p in rep["passages"])  # empty wheels seen too
    tr = rep["train"]
    assert tr["wheels"] == 16 and sum(tr["levels"].values()) == 16
    for truth in ("condition", "load"):  # every wheel once in each truth's table
        assert sum(sum(r.values()) for r in rep["confusion"][truth].values()) == 16
    assert len(rep["cars"]) == 2 and all(c["wheels"] == 8 for c in rep["cars"])
    smooth = [p for p in rep["passages"] if p["key"] != "2/2/right"
              and p["true_peak_kn"] / p["true_nominal_kn"] < 1.1]
    assert smooth and all(abs(p["error_pct"]) < 5 for p in smooth)


@needs_numba
def test_a_campaign_case_of_a_train_scores_it_as_detect_does(train_bag, train_report):
    """A campaign's base may be a train. Its case runs in memory (no bag) and gives
    the rows `rail-dyn detect --json` gives on the same train's bag."""
    from rail_dyn.service.campaign import run_case, spec_from_mapping
    out, _ = train_bag
    spec = spec_from_mapping({"base": str(out.parent / "sc.yaml"),
                              "axes": {"speed_kmh": [100.0]}})
    rows = run_case(spec, spec.cases[0])["rows"]
    want = train_report["passages"]
    assert len(rows) == len(want) == 16
    for got, exp in zip(rows, want):
        assert got["key"] == exp["key"] and got["level"] == exp["level"], (got, exp)
        # 1e-7: the two processes may each compute the modal basis (another BLAS thread
        # count, other round-off: 1.1e-9 seen under pytest-xdist), not share one
        for k in ("peak_kn", "nominal_kn", "impact_ratio"):
            assert got[k] == pytest.approx(exp[k], rel=1e-7), (k, got, exp)
        # the bag's truth is text with 6 significant digits (wayside/truth/wheels)
        assert got["true_peak_kn"] == pytest.approx(exp["true_peak_kn"], rel=1e-5)
        assert got["error_pct"] == pytest.approx(exp["error_pct"], abs=2e-3)


@needs_numba
@pytest.mark.slow
@pytest.mark.parametrize("with_flats", [False, True])
def test_groups_match_one_long_fixed_track_carrying_the_whole_train(with_flats):
    """The validation: a 3-car train of loaded 286k cars on one long fixed track
    against the same wheels in their groups' endless windows, over 3 m. Smooth wheels: every
    contact force within 1 % of the static load, every peak within 1 %. With flats on a lone
    and on coupled trucks: each flat wheel's peak within 1 % and every wheel's RMS difference
    within 1 % of the static load; pointwise, a smooth wheel 10 m from another group's
    impact feels its rail waves, which its own group leaves out: measured up to 6.1 % of the
    static load (asserted < 8 %), documented in docs/trains.md."""
    flats = [{"car": c, "axle": a, "side": s, "type": "wheel_flat", "length_m": 0.05,
              "shape": "fresh", "first_contact_m": fc}
             for c, a, s, fc in ((1, 1, "left", 1.0), (1, 4, "right", 1.5),
                                 (2, 1, "left", 1.2), (3, 3, "right", 2.0))]
    train = train_from_mapping({"cars": [{"type": "coal_286k", "load": "loaded",
                                          "repeat": 3}], "defects": flats if with_flats else []})
    groups = truck_groups(train)
    assert [len(g.trucks) for g in groups] == [1, 2, 2, 1]
    base = load_scenario("paper_steady_state", {"output.sleepers": False, "distance_m": 3.0,
                                                "vehicle_start_m": 0.0})
    every = 10
    # the whole train on one fixed track: its trucks placed from the leading axle
    trucks = [replace(p, offset_m=p.offset_m + g.lead_m) for g in groups for p in g.placements]
    long = Simulation(replace(base, track=replace(base.track, mode="fixed")), trucks)
    ref = long.run(every=every)
    p0 = long.system.static_loads
    keys = {(f["car"], f["axle"], f["side"]) for f in flats} if with_flats else set()
    flat_cols = [i for i, w in enumerate(w for g in groups for w in g.wheels) if w in keys]
    col = 0
    worst = 0.0
    for g in groups:
        sim = Simulation(replace(base, vehicle_start_m=g.lead_m), g.placements)
        r = sim.run(every=every)
        n = sim.system.n_wheels
        diff = (r.contact_force - ref.contact_force[:, col:col + n]) / p0[col:col + n]
        rms = np.sqrt((diff ** 2).mean(0))
        peaks = np.abs(sim.peak_force / long.peak_force[col:col + n] - 1)
        worst = max(worst, np.abs(diff).max())
        if with_flats:
            assert rms.max() < 0.01, (g.index, rms)
            mine = [c - col for c in flat_cols if col <= c < col + n]
            assert all(peaks[m] < 0.01 for m in mine), (g.index, peaks)
        else:
            assert np.abs(diff).max() < 0.01 and peaks.max() < 0.01, (g.index, diff, peaks)
        col += n
    assert col == 24
    if with_flats:
        assert long.peak_force.max() > 2 * p0.max() and worst < 0.08  # the flats struck


@needs_numba
def test_a_rolling_start_has_no_start_up_jolt():
    """``integrator.start_state: rolling`` (a train's groups, 1 m before the site) starts
    from the static state moving at V. From rest the rail under the wheels rings at 136 m/s^2
    over the first 0.3 m, 3.7x what the smooth passage gives it afterwards; rolling it stays
    within the passage's own (measured 23 and 37 m/s^2, paper track at 100 km/h)."""
    peaks = {}
    for mode in ("static", "rolling"):
        sc = load_scenario("paper_steady_state", {
            "speed_kmh": 100.0, "distance_m": 0.6, "integrator.start_state": mode,
            "output.sleepers": False})
        r = Simulation(sc).run(every=1)
        a = np.abs(r.rail_acceleration)
        n = a.shape[0] // 2
        peaks[mode] = (a[:n].max(), a[n:].max())
    first, later = peaks["static"]
    assert first > 2 * later, peaks
    first, later = peaks["rolling"]
    assert first < later, peaks
    assert peaks["rolling"][1] == pytest.approx(peaks["static"][1], rel=0.05)
    # 'auto' (the default): one truck starts at rest, as in the paper
    assert not Simulation(load_scenario("wayside_wheel_flat")).v.any()


#: a 3-car loaded train with an out-of-round wheel on car 2's trailing truck, past the site
REUSE_TRAIN = {"cars": [{"type": "coal_286k", "load": "loaded", "repeat": 3}],
               "defects": [{"car": 2, "axle": 4, "side": "left", "type": "out_of_round",
                            "orders": [3], "amplitudes_m": [2e-4]}]}
REUSE_SET = {"defects": [], "vehicle_start_m": -3.0, "distance_m": 70.0,
             "integrator.dt_rule": "accuracy"}
REUSE_SENSORS = ["sensor.crib_3_left.force", "sensor.crib_3_right.acceleration"]

#: run in a fresh process: the streams replaying and stepping every group, serial and on two
#: workers, compared to the bit; prints the first difference or "same"
REUSE_CODE = """
import json, sys
import numpy as np
from rail_dyn import load_scenario
from rail_dyn.model.consist import train_from_mapping
from rail_dyn.stepping.passage import plan_passage

def main():
    train_d, sets, sensors = json.loads(sys.argv[1])
    train = train_from_mapping(train_d)
    sc = load_scenario("wayside_wheel_flat", sets)
    sensors = set(sensors)

    def stream(**kw):
        return list(plan_passage(sc, train, 10).stream(keys=sensors, **kw))

    want = stream(reuse=False)
    for name, got in (("replayed", stream()), ("replayed, 2 workers", stream(workers=2))):
        if [k for k, _ in got] != [k for k, _ in want]:
            return f"{name}: another sequence of items"
        for (kind, a), (_, b) in zip(want, got):
            if kind == "group":
                if a[0] != b[0] or a[1] != b[1]:
                    return f"{name}: group {a[0].index}'s truths differ"
                continue
            for k in sorted(sensors | {"step", "t"}):
                if not np.array_equal(a[k], b[k]):
                    d = np.flatnonzero(a[k] != b[k])
                    return f"{name}: {k} differs at {d.size} samples from {d[0]}"
            for (g1, s1, f1), (g2, s2, f2) in zip(a["truth"], b["truth"]):
                if g1 != g2 or not np.array_equal(s1, s2) or not np.array_equal(f1, f2):
                    return f"{name}: group {g1}'s contact forces differ"
    return "same"

if __name__ == "__main__":
    print(main())
"""


@needs_numba
@pytest.mark.slow
def test_groups_of_the_same_round_trucks_are_stepped_once_to_the_same_bits():
    """A 3-car loaded train with one out-of-round wheel: its groups are the lone leading and
    trailing trucks (one simulation's inputs), the coupled pairs (another, where round) and
    the pair with the out-of-round wheel (its own). Each group's leading axle is on the output
    grid, within half a sample of the train's geometry. The stream that replays the
    repeated groups' samples equals the one that steps every group, to the bit, in one
    process and in two workers (in a fresh process, as a user's run is: see
    docs/trains.md)."""
    import json
    import subprocess
    import sys
    train = train_from_mapping(REUSE_TRAIN)
    sc = load_scenario("wayside_wheel_flat", REUSE_SET)
    p = plan_passage(sc, train, 10)
    grid = sc.speed * sc.dt * 10
    keys = [p.reuse_key(g) for g in p.groups]
    assert [len(g.trucks) for g in p.groups] == [1, 2, 2, 1]
    assert keys[0] == keys[3] and keys[1] is not None and keys[2] is None
    assert len(set(keys) - {None}) == 2
    assert p.start_m[0] == p.start_m[1] == p.start_m[3]
    for g, exact in zip(p.groups, truck_groups(train)):
        assert g.lead_m / grid == pytest.approx(round(g.lead_m / grid), abs=1e-9)
        assert abs(g.lead_m - exact.lead_m) <= grid / 2 + 1e-12
    run = subprocess.run([sys.executable, "-c", REUSE_CODE,
                          json.dumps([REUSE_TRAIN, REUSE_SET, REUSE_SENSORS])],
                         capture_output=True, text=True, timeout=600)
    assert run.returncode == 0, run.stderr
    assert run.stdout.strip().splitlines()[-1] == "same", run.stdout
