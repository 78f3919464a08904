"""The rclpy nodes for real (ROS 2 Jazzy wheels, rmw_fastrtps_cpp): separate processes, a
ROS_DOMAIN_ID of this module's own, discovery on loopback only. Every start order of the
simulator and the detector, both DDS implementations in both directions, namespaces, params
files, bad parameters, Ctrl-C. Reports are compared with the offline detector on the bag the
same run recorded."""

import importlib.metadata
import importlib.util
import json
import os
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

pytestmark = [pytest.mark.skipif(
    importlib.util.find_spec("rclpy") is None,
    reason="rclpy is not installed: `pip install -e '.[ros]'` (ROS 2 Jazzy wheels, CPython "
           "3.11-3.13) or source a Jazzy install"),
    pytest.mark.xdist_group("dds")]  # one worker runs every test with DDS traffic (setup.cfg)

from msg_adapters.bag import read_bag  # noqa: E402
from msg_adapters.typestore import type_hash  # noqa: E402
from rail_dyn.service.detect_replay import replay  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
DOMAIN = str(10 + os.getpid() % 90)
PY = [sys.executable, "-m"]


def _env():
    return dict(os.environ, ROS_DOMAIN_ID=DOMAIN, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
                PYTHONUNBUFFERED="1", RCUTILS_COLORIZED_OUTPUT="0")


def _popen(args):
    return subprocess.Popen(args, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                            env=_env(), cwd=ROOT)


class Lines:
    """Reads a process's output in a thread, with the wall time of each line."""

    def __init__(self, proc):
        self.proc, self.lines = proc, []
        self.t = threading.Thread(target=self._read, daemon=True)
        self.t.start()

    def _read(self):
        for line in self.proc.stdout:
            self.lines.append((time.monotonic(), line.rstrip("\n")))

    def wait_for(self, text, timeout=60.0):
        t0 = time.monotonic()
        while time.monotonic() - t0 < timeout:
            for t, line in list(self.lines):
                if text in line:
                    return t
            if self.proc.poll() is not None and not self.t.is_alive():
                break
            time.sleep(0.05)
        raise AssertionError(f"no {text!r} from {self.proc.args}:\n{self.text()}")

    def text(self):
        self.t.join(timeout=0.1)
        return "\n".join(line for _, line in self.lines)


def _padded(hexed: str) -> str:
    """A CDR payload (hex) padded with zeros to a multiple of 4 bytes, options cleared (Fast
    DDS pads what it delivers; the bag and Cyclone DDS do not)."""
    b = bytes.fromhex(hexed)
    b = b[:2] + b"\0\0" + b[4:]
    return (b + b"\0" * (-len(b) % 4)).hex()


def simulator(ns="/rail_dyn", *params):
    args = PY + ["rail_dyn.ros.simulator_node", "--ros-args", "-r", f"__ns:={ns}"]
    for p in params:
        args += ["-p", p]
    return _popen(args)


PLUGIN = str(ROOT / "examples" / "peak_load_detector.py") + ":PeakLoadDetector"


def detector(ns="/rail_dyn", *extra):
    return _popen(PY + ["rail_dyn.ros.detector_node", "--ros-args", "-r", f"__ns:={ns}", "-p",
                        "use_sim_time:=true", *extra])


def listener(ns, out, idle="5"):
    p = _popen([sys.executable, str(ROOT / "test" / "rclpy_listener.py"), "wayside_wheel_flat",
                ns, str(out), idle])
    lines = Lines(p)
    lines.wait_for("ready")
    return p, lines


def offline_values(bag):
    passages, _ = replay(bag)
    return sorted((w.as_status()["values"] for w in passages),
                  key=lambda v: (v["wheel_id"], v["side"]))


def live_values(impacts):
    return sorted((s["values"] for s in impacts if "wheel" in s["name"]),
                  key=lambda v: (v["wheel_id"], v["side"]))


def offline_log_lines(bag):
    """The detector node's log line of each passage, from the offline detector on ``bag``."""
    passages, _ = replay(bag)
    return sorted(f"{w.wheel} {w.side}: {w.level}, peak {w.peak_n / 1e3:.1f} kN, ratio "
                  f"{w.impact_ratio:.2f}" for w in passages)


def logged_passages(lines):
    """The passages a detector node logged (its lines after ``]: axle_``)."""
    return sorted(line.split("]: ", 1)[1] for _, line in lines.lines if "]: axle_" in line)


def _payloads(bag) -> dict:
    """Each topic's serialized messages in a bag, the wayside ones and the truth; not the
    run status (/diagnostics, simulator/status), which carries wall-clock values live, nor
    /clock."""
    out: dict = {}
    for m in read_bag(bag):
        if m.topic.startswith("/rail_dyn/") and not m.topic.endswith("simulator/status"):
            out.setdefault(m.topic, []).append(m.data)
    return out


def _finish(p, timeout=120):
    try:
        p.wait(timeout=timeout)
    except subprocess.TimeoutExpired:
        p.kill()
        raise


@pytest.mark.slow
def test_wayside_in_another_namespace_every_sample_and_live_equals_offline(tmp_path):
    """`rail-dyn wayside` (detector first, then the simulator, both `-r __ns:=/other`, paced):
    a real rclpy subscriber gets every sample of every reliable topic from the one it
    matched at, in order, byte for byte the bag's; the detector's passages on
    /other/wayside/impacts equal the offline report; the offered type hashes are Jazzy's."""
    out = tmp_path / "listened.json"
    lp, ll = listener("/other", out, idle="8")
    bag = tmp_path / "bag"
    # paced (the run lasts ~5 s, ~10k messages/s): this Python helper keeps up, so it must
    # lose nothing once matched; unpaced, the simulator publishes faster than a Python
    # callback a message takes them
    w = _popen(PY + ["rail_dyn", "wayside", "wayside_wheel_flat", "--namespace", "other",
                     "--out", str(bag), "--pace", "0.05"])
    wl = Lines(w)
    _finish(w, 300)
    assert w.returncode == 0, wl.text()
    assert "live report equals the offline report (4 live, 4 offline" in wl.text()
    _finish(lp)
    got = json.loads(out.read_text())
    assert got["impacts_topic"] == "/other/wayside/impacts"
    want: dict = {}
    for m in read_bag(bag):
        want.setdefault(m.topic, []).append(m.data.hex())
    assert set(want) == set(got["topics"])
    for topic, payloads in want.items():
        if topic == "/clock":  # best effort, depth 1: may drop by design
            continue
        # every sample from the one it matched at to the end, in order, byte for byte: the
        # simulator waits for the subscribers it has discovered, but under CI load DDS
        # discovery of this helper took up to a second more (the first 491-831 samples)
        # Fast DDS pads a payload to 4 bytes; Cyclone DDS and the bag carry it unpadded
        mine = got["topics"][topic]
        payloads = [_padded(m) for m in payloads]
        mine = [_padded(m) for m in mine]
        assert mine and mine == payloads[len(payloads) - len(mine):], \
            f"{topic}: {len(mine)} of {len(payloads)}, not a complete tail, or changed"
        assert len(mine) >= len(payloads) // 2, f"{topic}: matched late ({len(mine)})"
    assert live_values(got["impacts"]) == offline_values(bag)
    assert [v["side"] for v in live_values(got["impacts"]) if v] and \
        sum(s["level"] == 1 for s in got["impacts"] if "wheel" in s["name"]) == 1
    summary = [s for s in got["impacts"] if "summary" in s["name"]]
    assert summary and summary[0]["values"]["joined_late"] == "false"
    types = {m.topic: m.type for m in read_bag(bag)}
    for topic, h in got["hashes"].items():
        assert h == type_hash(types[topic]), topic


def _wait_sim_time(bag, t_s: float, timeout: float) -> None:
    """Until the bag being recorded holds a message stamped at or after ``t_s`` (its whole
    chunks, read as after a crash)."""
    t0 = time.monotonic()
    while time.monotonic() - t0 < timeout:
        try:
            last = max((m.log_time_ns for m in read_bag(bag, complete=False)), default=0)
        except Exception:  # the file not there yet, or no whole chunk
            last = 0
        if last >= t_s * 1e9:
            return
        time.sleep(0.2)
    raise AssertionError(f"the simulator's bag did not reach {t_s} s of simulated time")


FIRST_WHEEL_S = 0.023  # wayside_wheel_flat: the leading axle first loads a crib


@pytest.mark.slow
def test_simulator_first_then_detectors_joining_before_and_during_the_passage(tmp_path):
    """Simulator first (paced: 0.005 of real time; a wheel first loads a crib at 0.023 s of
    simulated time, 4.6 s into the run). A detector started at once gets the whole run: the
    simulator waits for it (min_subscribers 1, as `rail-dyn wayside` passes; with 0 it waits
    only for the subscribers its graph already shows, and a detector whose start-up on a
    loaded machine outlasts the simulator's set-up plus the 1 s settle misses the first
    samples, which is what the volatile QoS means, not a fault); one
    started once it publishes joined late but before the first wheel reached the zone: the
    same report, and it says it joined late; one started inside the passage says so and
    reports no partial wheel."""
    bag = tmp_path / "bag"
    sim = simulator("/rail_dyn", "scenario:=wayside_wheel_flat", f"record_bag:={bag}",
                    "real_time_factor:=0.005", "min_subscribers:=1", "match_wait_s:=30.0")
    sl = Lines(sim)
    first = detector("/rail_dyn", "-r", "__node:=det_first", "-r",
                     "wayside/impacts:=wayside/impacts_first")
    fl = Lines(first)
    sl.wait_for("publishing (")
    time.sleep(0.3)
    early = detector("/rail_dyn", "-r", "__node:=det_early", "-r",
                     "wayside/impacts:=wayside/impacts_early")
    el = Lines(early)
    # inside the passage (the leading axle over the cribs from 0.023 s): started once the
    # simulator's own bag reaches 0.035 s, not after a wall-clock sleep, so that a slow
    # machine does not shift it; it then joins at 0.04-0.06 s with a 1.5-3.5 s start-up
    _wait_sim_time(bag, 0.035, timeout=120)
    mid = detector("/rail_dyn", "-r", "__node:=det_mid", "-r",
                   "wayside/impacts:=wayside/impacts_mid")
    ml = Lines(mid)
    _finish(sim, 300)
    assert sim.returncode == 0, sl.text()
    for lines in (fl, el, ml):
        lines.wait_for("run finished:")
    for p in (first, early, mid):
        p.send_signal(signal.SIGINT)
        _finish(p, 30)
        assert p.returncode == 0
    want = offline_log_lines(bag)
    reported = logged_passages
    assert "joined late" not in fl.text()
    assert reported(fl) == want and len(want) == 4
    assert "joined late: first crib sample at sim time" in el.text(), el.text()
    # before the first wheel (its start-up beat 4.6 s): the same report; on a machine so
    # loaded that it came later, the wheels it saw whole and a word on the rest
    joined_s = float(el.text().split("first crib sample at sim time ")[1].split(" s")[0])
    if joined_s < FIRST_WHEEL_S:
        assert reported(el) == want, el.text()
    else:
        assert set(reported(el)) <= set(want) and "skipped" in el.text(), el.text()
    assert "joined late" in ml.text() and "skipped" in ml.text(), ml.text()
    assert reported(ml) == [] and "run finished: 0 wheel passages" in ml.text()
    for lines in (fl, el, ml):
        assert "Traceback" not in lines.text()


@pytest.mark.slow
def test_cyclone_live_detector_streams_against_the_rclpy_simulator(tmp_path):
    """Fast DDS -> Cyclone: `rail-dyn detect --live` (plain DDS) against the rclpy simulator
    node: the same report as offline, the flat's passage printed while the run still goes
    on, no tracebacks when the publisher leaves."""
    det = _popen(PY + ["rail_dyn", "detect", "--live", "--json", "--idle-timeout", "5"])
    dl = Lines(det)
    time.sleep(2.0)
    bag = tmp_path / "bag"
    sim = simulator("/rail_dyn", "scenario:=wayside_wheel_flat", f"record_bag:={bag}",
                    "real_time_factor:=0.02")
    sl = Lines(sim)
    _finish(sim, 300)
    t_end = time.monotonic()
    assert sim.returncode == 0, sl.text()
    _finish(det)
    assert det.returncode == 0, dl.text()
    t_flat = dl.wait_for("axle_1 left: WARN", timeout=1)
    assert t_flat < t_end - 0.2, "the passage came only after the run"
    text = dl.text()
    assert "Traceback" not in text and "InvalidSample" not in text
    live = json.loads(text[text.index("{"):])["passages"]
    offline = json.loads(subprocess.run(
        PY + ["rail_dyn", "detect", str(bag), "--json"], capture_output=True, text=True,
        cwd=ROOT, check=True, env=_env()).stdout)["passages"]
    keys = ("wheel", "side", "level", "peak_kn", "nominal_kn", "impact_ratio", "speed_kmh")
    assert [{k: r[k] for k in keys} for r in live] == [{k: r[k] for k in keys} for r in offline]


@pytest.mark.slow
def test_rclpy_detector_against_the_cyclone_simulator(tmp_path):
    """Cyclone -> Fast DDS: `rail-dyn run --transport dds` and the rclpy detector node. One
    retry: on a loaded machine the cross-vendor discovery once missed the run (seen in one
    full-suite run of several; not understood yet)."""
    try:
        _cyclone_to_rclpy(tmp_path / "a")
    except AssertionError as exc:
        print(f"first attempt failed, retrying: {str(exc)[:300]}")
        _cyclone_to_rclpy(tmp_path / "b")


def _cyclone_to_rclpy(tmp_path):
    tmp_path.mkdir()
    out = tmp_path / "listened.json"
    det = detector("/rail_dyn")
    dl = Lines(det)
    dl.wait_for("listening on")
    lp, ll = listener("/rail_dyn", out, idle="10")
    bag = tmp_path / "bag"
    sim = _popen(PY + ["rail_dyn", "run", "wayside_wheel_flat", "--transport", "dds",
                       "--out", str(bag)])
    sl = Lines(sim)
    _finish(sim, 300)
    assert sim.returncode == 0, sl.text()
    _finish(lp)
    det.send_signal(signal.SIGINT)
    _finish(det, 30)
    assert det.returncode == 0, dl.text()
    want = offline_log_lines(bag)
    assert logged_passages(dl) == want and len(want) == 4, dl.text()
    assert "Traceback" not in dl.text()


@pytest.mark.slow
def test_detector_ctrl_c_mid_run_publishes_its_last_passages(tmp_path):
    """Ctrl-C on the detector while the run goes on: exit 0, no traceback, and the passages
    it holds plus its summary still reach a subscriber."""
    out = tmp_path / "listened.json"
    lp, ll = listener("/rail_dyn", out, idle="60")
    det = detector("/rail_dyn")
    dl = Lines(det)
    dl.wait_for("listening on")
    sim = simulator("/rail_dyn", "scenario:=wayside_wheel_flat", "real_time_factor:=0.02")
    sl = Lines(sim)
    sl.wait_for("outputs every")
    time.sleep(5.0)  # the truck is in the zone: the detector holds a passage in progress
    det.send_signal(signal.SIGINT)
    _finish(det, 30)
    assert det.returncode == 0, dl.text()
    assert "Traceback" not in dl.text() and "ExternalShutdown" not in dl.text()
    _finish(lp)
    sim.send_signal(signal.SIGINT)
    _finish(sim, 60)
    got = json.loads(out.read_text())
    names = [s["name"] for s in got["impacts"]]
    assert names and names[-1] == "rail_dyn: wayside run summary", names


def test_bad_parameters_exit_2_naming_field_value_and_range():
    cases = [
        (simulator, ("speed_kmh:=-5.0",), "parameter speed_kmh: got -5.0; allowed: a double"),
        (simulator, ("speed_kmh:=fast",), "parameter speed_kmh: got 'fast'; allowed: a double"),
        (simulator, ("output_rate_hz:=0.5",), "parameter output_rate_hz: got 0.5; allowed: "
                                              "a double (with a decimal point, e.g. 1.0), 1 <="),
        (simulator, ("scenario:=no_such",), "no_such"),
        # a typo is refused, not run with defaults; rclpy's own use_sim_time in one line too
        (simulator, ("speed_kmhh:=80.0",), "parameter speed_kmhh: not a parameter of "
                                           "rail_dyn_simulator; did you mean speed_kmh?"),
        (simulator, ("use_sim_time:=maybe",), "parameter use_sim_time: got 'maybe'; "
                                              "allowed: true or false"),
        (simulator, ("flow:=fast",), "parameter flow: got 'fast'; allowed: one of lockstep, "
                                     "drop"),
    ]
    procs = [(_popen(PY + ["rail_dyn.ros.simulator_node", "--ros-args", "-p", *p]), text)
             for _, p, text in cases]
    procs += [(detector("/rail_dyn", "-p", "warn_n:=-1.0"),
               "parameter warn_n: got -1.0; allowed: a double"),
              (detector("/rail_dyn", "-p", "error_n:=1000.0"), "error_n: got 1000.0; allowed: "
                                                               "> warn_n"),
              (detector("/rail_dyn", "-p", "simulator_namespace:=rail_dyn"),
               "simulator_namespace: got 'rail_dyn'; allowed: an absolute namespace"),
              (detector("/rail_dyn", "-p", "detector:=nosuch.mod:X"),
               "detector: got 'nosuch.mod:X'; module 'nosuch.mod' does not import"),
              (detector("/rail_dyn", "-p", f"detector:={PLUGIN}", "-p",
                        'detector_params:="{warn: 1.0}"'),
               "detector: unknown key 'warn'; allowed keys: error_n"),
              (detector("/rail_dyn", "-p", "warn:=1.0"),
               "parameter warn: not a parameter of impact_detector; did you mean warn_n?"),
              (detector("/rail_dyn", "-p", "detector_params:={warn: 1.0}"),
               "bad --ros-args: failed to initialize rcl: Couldn't parse parameter override")]
    for p, text in procs:
        out, _ = p.communicate(timeout=60)
        assert p.returncode == 2, out
        assert text in out, out
        assert "Traceback" not in out


def test_the_detector_node_loads_a_plugin_with_its_parameters():
    """`detector` and `detector_params` (a YAML mapping) reach the plugin: the node says which
    detector it runs and exits cleanly on Ctrl-C (the passages path is CribFeed's, tested
    with the same plugin in test_detector_plugins.py)."""
    det = detector("/plug", "-p", f"detector:={PLUGIN}", "-p",
                   'detector_params:="{warn_n: 250000.0, merge_gap_s: 0.02}"')
    dl = Lines(det)
    dl.wait_for(f"detector '{PLUGIN}'")
    det.send_signal(signal.SIGINT)
    _finish(det, 30)
    assert det.returncode == 0, dl.text()


def test_params_files_apply_in_any_namespace():
    for ns in ("/", "/elsewhere"):
        p = _popen(PY + ["rail_dyn.ros.simulator_node", "--ros-args", "-r", f"__ns:={ns}",
                         "--params-file", str(ROOT / "config" / "simulator.params.yaml"),
                         "-p", "distance_m:=0.002"])
        out, _ = p.communicate(timeout=120)
        assert p.returncode == 0, out
        assert "wayside_wheel_flat: V = 100 km/h" in out, out
    p = _popen(PY + ["rail_dyn.ros.detector_node", "--ros-args", "-r", "__ns:=/x",
                     "--params-file", str(ROOT / "config" / "impact_detector.params.yaml"),
                     "-p", "warn_n:=300000.0"])
    Lines(p).wait_for("listening on /x/wayside/cribs; warn 300 kN")
    p.send_signal(signal.SIGINT)
    _finish(p, 30)
    assert p.returncode == 0


def test_detector_parameters_are_described_ranged_and_read_only():
    import rclpy
    from rcl_interfaces.srv import DescribeParameters, SetParameters
    from rclpy.parameter import Parameter
    det = detector("/rail_dyn")
    dl = Lines(det)
    dl.wait_for("listening on")
    os.environ.update(ROS_DOMAIN_ID=DOMAIN, ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    rclpy.init()
    try:
        node = rclpy.create_node("probe")
        svc = "/rail_dyn/impact_detector"

        def call(srv, name, req):
            cli = node.create_client(srv, f"{svc}/{name}")
            assert cli.wait_for_service(timeout_sec=20)
            fut = cli.call_async(req)
            rclpy.spin_until_future_complete(node, fut, timeout_sec=20)
            return fut.result()
        names = ["warn_n", "error_n", "ratio_warn", "presence_n", "gain", "inertia_correction",
                 "merge_gap_s", "min_pulse_s", "simulator_namespace"]
        d = call(DescribeParameters, "describe_parameters",
                 DescribeParameters.Request(names=names)).descriptors
        assert all(x.description and x.read_only for x in d)
        warn = d[0]
        assert "owner notification" in warn.description and warn.floating_point_range
        res = call(SetParameters, "set_parameters", SetParameters.Request(
            parameters=[Parameter("warn_n", value=1.0).to_parameter_msg()])).results[0]
        assert not res.successful and "read-only" in res.reason
        node.destroy_node()
    finally:
        rclpy.shutdown()
        det.send_signal(signal.SIGINT)
        _finish(det, 30)
    assert det.returncode == 0


def test_console_scripts_are_prefixed():
    """`pip install` puts no generic `simulator` / `impact_detector` commands on PATH."""
    eps = [e for e in importlib.metadata.entry_points(group="console_scripts")
           if e.value.startswith("rail_dyn.")]
    assert {e.name for e in eps} == {"rail-dyn", "rail_dyn_simulator",
                                     "rail_dyn_impact_detector"}


@pytest.mark.slow
def test_the_rclpy_simulator_runs_a_train_as_rail_dyn_run_does(tmp_path):
    """The rclpy simulator node runs a train scenario, its groups on two worker processes
    (workers:=2); its bag carries the same wayside and truth messages as the serial
    `rail-dyn run`'s (byte for byte), and `rail-dyn detect` names every wheel car/axle/side
    on it."""
    (tmp_path / "one.yaml").write_text(
        "cars:\n  - {type: coal_286k, load: loaded}\ndefects:\n  - {car: 1, axle: 2, "
        "side: right, type: wheel_flat, length_m: 0.05, shape: fresh, first_contact_m: 1.0}\n")
    sc = tmp_path / "sc.yaml"
    sc.write_text(f"extends: wayside_wheel_flat\ntrain: {tmp_path / 'one.yaml'}\ndefects: []\n"
                  f"vehicle_start_m: -3.0\ndistance_m: 30.0\n")
    node_bag, cli_bag = tmp_path / "node", tmp_path / "cli"
    det_node = detector("/rail_dyn")
    det_lines = Lines(det_node)
    det_lines.wait_for("listening on")
    # outputs at 2.5 kHz, not 10: the node publishes and the live detector decodes a quarter
    # of the messages (this test is about a train, not the rate; 40 s less)
    sim = simulator("/rail_dyn", f"scenario:={sc}", f"record_bag:={node_bag}",
                    "output_rate_hz:=2500.0", "workers:=2")
    lines = Lines(sim)
    _finish(sim, timeout=300)
    assert sim.returncode == 0, lines.text()
    det_lines.wait_for("wheel passages", timeout=60)  # its end-of-run summary
    det_node.send_signal(signal.SIGINT)
    _finish(det_node, timeout=60)
    live = sorted(line.split("]: ", 1)[1] for _, line in det_lines.lines if "]: axle_" in line)
    run = subprocess.run(PY + ["rail_dyn", "run", str(sc), "--rate", "2500", "--out",
                               str(cli_bag)],
                         capture_output=True, text=True, env=_env(), cwd=ROOT, timeout=300)
    assert run.returncode == 0, run.stderr

    a, b = _payloads(node_bag), _payloads(cli_bag)
    assert sorted(a) == sorted(b) and "/rail_dyn/wayside/truth/wheels" in a
    assert all(a[t] == b[t] for t in a)
    det = subprocess.run(PY + ["rail_dyn", "detect", str(node_bag), "--json"],
                         capture_output=True, text=True, env=_env(), cwd=ROOT, timeout=300)
    assert det.returncode == 0, det.stderr
    rows = json.loads(det.stdout)["passages"]
    keys = sorted(p["key"] for p in rows)
    assert keys == sorted(f"1/{a}/{s}" for a in range(1, 5) for s in ("left", "right"))
    # the live node names the wheels as the offline report does, with the same readings
    offline = sorted(f"{p['wheel']} {p['side']}: {p['level']}, peak {p['peak_kn']:.1f} kN, "
                     f"ratio {p['impact_ratio']:.2f}, wheel {p['key']}" for p in rows)
    assert live == offline, det_lines.text()


def test_the_rclpy_simulator_with_instruments_records_what_rail_dyn_run_does(tmp_path):
    """The instruments on the rclpy node: it measures through the same service as
    `rail-dyn run`, so its bag carries the same measured wayside and clean truth messages,
    byte for byte (seeded noise and calibration), and they differ from the clean run's."""
    sc = tmp_path / "sc.yaml"
    sc.write_text("extends: wayside_wheel_flat\ndistance_m: 3.0\ninstruments:\n"
                  "  enabled: true\n  seed: 7\n")
    node_bag = tmp_path / "node"
    sim = simulator("/rail_dyn", f"scenario:={sc}", f"record_bag:={node_bag}",
                    "match_wait_s:=0.0")
    lines = Lines(sim)
    _finish(sim, timeout=300)
    assert sim.returncode == 0, lines.text()
    bags = {"node": node_bag}
    for name, extra in (("cli", []), ("clean", ["--set", "instruments.enabled=false"])):
        bags[name] = tmp_path / name
        run = subprocess.run(PY + ["rail_dyn", "run", str(sc), *extra, "--out",
                                   str(bags[name])],
                             capture_output=True, text=True, env=_env(), cwd=ROOT, timeout=300)
        assert run.returncode == 0, run.stderr

    node, cli, clean = (_payloads(bags[k]) for k in ("node", "cli", "clean"))
    assert sorted(node) == sorted(cli) and "/rail_dyn/wayside/cribs" in node
    assert all(node[t] == cli[t] for t in node)
    assert node["/rail_dyn/wayside/cribs"][:50] != clean["/rail_dyn/wayside/cribs"][:50]
