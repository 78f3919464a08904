"""The wayside instrument chain: noise (white and 1/f), ADC range and resolution,
anti-aliasing at the acquisition rate, seeded calibration scatter; streaming and repeatable;
off by default; the truth stays clean (real bags, read back by an independent decoder)."""

import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest
from scipy import signal

from rail_dyn import ScenarioError, load_scenario
from rail_dyn.model.instruments import InstrumentParams
from rail_dyn.wayside.instrument import Channel, SiteInstruments, record_every, site_instruments

EVERY = 18  # the wayside scenario's steps an output (10.3 kHz)


def _site(**ov):
    sc = load_scenario("wayside_wheel_flat", {"instruments.enabled": True, **ov})
    return sc, SiteInstruments(sc.instruments, sc.sensors, EVERY, sc.dt)


def _quiet(**force):
    """Force channels with only what ``force`` turns on (no noise, no calibration error)."""
    ov = {"instruments.force.noise_rms_n": 0.0, "instruments.force.gain_scatter": 0.0,
          "instruments.force.offset_scatter_n": 0.0, "instruments.force.flicker_corner_hz": 0.0}
    ov.update({f"instruments.force.{k}": v for k, v in force.items()})
    return _site(**ov)


def _fast_steps(si, n):
    return np.arange(n) * si.record_every


def test_off_by_default():
    sc = load_scenario("wayside_wheel_flat")
    assert not sc.instruments.enabled and site_instruments(sc, EVERY) is None


def test_the_filter_passes_the_alias_free_band_and_stops_what_would_alias():
    sc, si = _quiet()
    fs = si.acquisition_rate_hz
    steps = _fast_steps(si, 120_000)
    t = steps * sc.dt
    key = "sensor.crib_1_left.force"
    gains = {}
    for frac in (0.1, 0.3, 0.44, 0.6, 0.9, 1.3):
        _, si = _quiet()
        x = 1e5 * np.sin(2 * np.pi * frac * fs * t)
        y = si.measure({"step": steps, key: x})[key][400:]
        gains[frac] = y.std() * np.sqrt(2) / 1e5
    for frac in (0.1, 0.3, 0.44):
        assert abs(gains[frac] - 1) < 0.01, gains
    for frac in (0.6, 0.9, 1.3):  # >= 60 dB down: not folded into the acquired band
        assert gains[frac] < 1e-3, gains
    # without the filter, the 0.6 fs sine sampled at fs is a full-size 0.4 fs alias
    x = np.sin(2 * np.pi * 0.6 * fs * t)[steps % EVERY == 0]
    assert x.std() * np.sqrt(2) > 0.99
    assert si.delay_s == pytest.approx((si.taps.size - 1) / 2 / (fs * (EVERY // si.record_every)))


def test_white_noise_has_the_stated_rms_and_the_flicker_a_1_over_f_density():
    fs = 200.0
    ch = Channel("c", (1e6, 24, 300.0, 0.0, 0.0, 0.0), 1, fs, np.array([1.0]))
    y = ch.digital(np.zeros(400_000))
    assert abs(y.std() / 300.0 - 1) < 0.01
    ch = Channel("c", (1e6, 24, 300.0, 5.0, 0.0, 0.0), 1, fs, np.array([1.0]))
    y = ch.digital(np.zeros(2**22))
    f, P = signal.welch(y, fs=fs, nperseg=2**18)
    s_w = 300.0**2 / (fs / 2)
    pink = P - s_w
    # S = S_w f_c / f between the bank's lowest corner and the white floor: slope -1, level
    band = (f > 0.05) & (f < 2.0)
    slope = np.polyfit(np.log(f[band]), np.log(pink[band]), 1)[0]
    assert -1.15 < slope < -0.85, slope
    at_half = np.median(pink[(f > 0.4) & (f < 0.6)])
    assert 0.75 < at_half / (s_w * 5.0 / 0.5) < 1.3


def test_the_adc_quantises_and_clips_at_its_range():
    sc, si = _quiet(adc_bits=8, full_scale_n=1e5)
    key = "sensor.crib_1_left.force"
    steps = _fast_steps(si, 60_000)
    x = np.linspace(-3e5, 3e5, steps.size)  # a slow ramp far beyond the range
    y = si.measure({"step": steps, key: x})[key]
    lsb = 2e5 / 256
    assert np.allclose(y / lsb, np.round(y / lsb))
    assert y.min() == pytest.approx(-1e5) and y.max() == pytest.approx(1e5 - lsb)
    assert len(np.unique(y)) == 256


def test_calibration_is_seeded_per_channel_with_the_stated_scatter():
    def gains(seed):
        return np.array([Channel(f"sensor.s{i}.force[0]", (1e6, 24, 0.0, 0.0, 0.01, 500.0),
                                 seed, 1e4, np.array([1.0])).gain for i in range(400)])
    g1 = gains(1)
    assert np.array_equal(g1, gains(1)) and not np.array_equal(g1, gains(2))
    assert abs(g1.std() / 0.01 - 1) < 0.15 and abs(g1.mean() - 1) < 0.002
    off = [Channel(f"sensor.s{i}.force[0]", (1e6, 24, 0.0, 0.0, 0.01, 500.0), 1, 1e4,
                   np.array([1.0])).offset for i in range(400)]
    assert abs(np.std(off) / 500.0 - 1) < 0.15


def test_measuring_in_blocks_equals_measuring_at_once():
    """The node (short blocks when paced) and `rail-dyn run` give the same measurements."""
    sc, si = _site()
    steps = _fast_steps(si, 20_000)
    rng = np.random.default_rng(0)
    block = {"step": steps, "sensor.crib_1_left.force": 1e5 * rng.standard_normal(steps.size),
             "sensor.sleeper_2.force": 1e5 * rng.standard_normal((steps.size, 2)),
             "sensor.rail_left_2p1.acceleration": 100 * rng.standard_normal(steps.size),
             "contact_force": rng.standard_normal((steps.size, 4))}
    whole = si.measure(block)
    _, si = _site()
    cuts = [0, 1, 7, 500, 501, 9000, steps.size]
    parts = [si.measure({k: v[a:b] for k, v in block.items()}) for a, b in zip(cuts, cuts[1:])]
    for k in whole:
        assert np.array_equal(whole[k], np.concatenate([p[k] for p in parts])), k
    assert np.array_equal(whole["step"] % EVERY, np.zeros(whole["step"].size))
    # the truth (here the contact forces) is only thinned to the acquisition samples
    assert np.array_equal(whole["contact_force"], block["contact_force"][steps % EVERY == 0])


def test_bad_instrument_input_is_refused_before_any_work():
    with pytest.raises(ScenarioError, match="instruments.stopband_fraction: got 0.46; allowed: "
                                            "a finite number > 0.5"):
        load_scenario("wayside_wheel_flat", {"instruments.stopband_fraction": 0.46})
    with pytest.raises(ScenarioError, match="instruments.force.adc_bits: got 4"):
        load_scenario("wayside_wheel_flat", {"instruments.force.adc_bits": 4})
    with pytest.raises(ScenarioError, match="instruments.oversample: the outputs are every step"):
        record_every(1, 4)
    assert record_every(18, 4) == 3 and record_every(18, 2) == 9 and record_every(7, 4) == 1
    from rail_dyn.service.sim_service import SimulatorService
    sc = load_scenario("wayside_wheel_flat", {"instruments.enabled": True})
    with pytest.raises(ScenarioError, match="instruments.oversample"):
        SimulatorService(sc, output_rate_hz=1 / sc.dt)


def test_a_train_keeps_its_truth_forces_at_the_acquisition_samples():
    from rail_dyn.service.train_service import TrainService
    sc = load_scenario("short_mixed_5", {"instruments.enabled": True})
    svc = TrainService(sc, wall_clock_diagnostics=False)
    assert svc.passage.every == svc.record_every == 3 and svc.every == EVERY
    steps = np.arange(99, 99 + 3 * 60, 3)  # the passage's samples: every record_every steps
    f = np.arange(steps.size * 4.0).reshape(-1, 4)
    block = {"step": steps, "contact_force": f, "sensor.crib_1_left.force": np.zeros(steps.size),
             "truth": [(0, np.arange(10, 40), f[10:40])]}
    out = svc.measured(block)
    kept = steps % EVERY == 0
    assert np.array_equal(out["step"], steps[kept])
    (g, idx, tf), = out["truth"]
    assert g == 0 and np.array_equal(out["step"][idx], steps[10:40][kept[10:40]])
    assert np.array_equal(tf, f[10:40][kept[10:40]])


@pytest.fixture(scope="module")
def bags(tmp_path_factory):
    """`rail-dyn run` of the wayside flat: clean, measured, and measured again."""
    d = tmp_path_factory.mktemp("instruments")
    runs = {"clean": [], "measured": ["--set", "instruments.enabled=true"],
            "again": ["--set", "instruments.enabled=true"]}
    for name, extra in runs.items():
        r = subprocess.run([sys.executable, "-m", "rail_dyn", "run", "wayside_wheel_flat",
                            "--out", str(d / name), *extra], capture_output=True, text=True,
                           timeout=600)
        assert r.returncode == 0, r.stderr
    return d


def _messages(bag):
    pytest.importorskip("mcap_ros2", reason="mcap-ros2-support (the test extra) is not "
                        "installed: the independent decoder")
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory
    out = {}
    with open(next(bag.glob("*.mcap")), "rb") as f:
        for _, ch, msg, dec in make_reader(f, decoder_factories=[DecoderFactory()]) \
                .iter_decoded_messages():
            out.setdefault(ch.topic, []).append((msg.log_time, msg.data, dec))
    return out


def test_a_measured_bag_keeps_the_truth_clean_and_repeats_itself(bags):
    clean, meas = _messages(bags / "clean"), _messages(bags / "measured")
    assert sorted(clean) == sorted(meas)
    truth = [t for t in clean if "/wheels/" in t and t.endswith("contact_force")]
    assert len(truth) == 4
    for t in truth:  # the same samples and forces (to round-off: the kernel's blocks end
        # at each recorded sample, and the instruments record faster)
        stamps = [m[0] for m in meas[t]]
        # all but the run's last step, off the acquisition grid (stamps every 18 steps)
        assert stamps == [m[0] for m in clean[t]][:len(stamps)] and len(stamps) >= 2444, t
        fa = np.array([m[2].wrench.force.z for m in clean[t]])[:len(stamps)]
        fb = np.array([m[2].wrench.force.z for m in meas[t]])
        assert np.abs(fa - fb).max() < 1e-8 * np.abs(fa).max(), t
    crib = next(t for t in clean if t.endswith("wayside/cribs"))
    j = list(clean[crib][0][2].name).index("crib_3_left")
    b = np.array([m[2].effort[j] for m in meas[crib]])
    a = np.array([m[2].effort[j] for m in clean[crib]])[:b.size]
    assert not np.array_equal(a, b)
    # the measurement is the signal: delayed by the filter, scaled by the gauge, with noise
    lag = np.argmax(np.correlate(b - b.mean(), a - a.mean(), "full")) - (a.size - 1)
    assert 15 <= lag <= 21  # the filter's group delay, 1.77 ms at 10.3 kHz
    assert np.corrcoef(a[:a.size - lag], b[lag:])[0, 1] > 0.99
    # seeded: the same messages again, byte for byte (the files differ only in the name
    # each holds of itself, as rosbag2's serialized metadata does)
    from msg_adapters.bag import read_bag
    assert [tuple(m) for m in read_bag(bags / "measured")] == \
        [tuple(m) for m in read_bag(bags / "again")]


def test_the_detector_runs_on_measured_data_and_is_scored_against_the_truth(bags):
    r = subprocess.run([sys.executable, "-m", "rail_dyn", "detect", str(bags / "measured"),
                        "--json"], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    import json
    rep = json.loads(r.stdout)
    rows = rep["passages"]
    assert len(rows) == 4
    flat = max(rows, key=lambda w: w["true_peak_kn"])
    assert flat["level"] == "WARN" and abs(flat["error_pct"]) < 15


def test_instruments_change_nothing_where_they_are_off():
    sc = load_scenario("wayside_wheel_flat")
    on = replace(sc, instruments=InstrumentParams(enabled=True))
    assert site_instruments(on, EVERY) is not None and site_instruments(sc, EVERY) is None
