"""Messages and bags without ROS, read back by independent decoders (mcap, mcap-ros2-support,
rosbags), and bags that survive Ctrl-C, SIGTERM and SIGKILL."""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from mcap.reader import make_reader

# the independent ROS 2 decoder (the test extra; no rosdep key, so a colcon test may lack it)
DecoderFactory = pytest.importorskip(
    "mcap_ros2.decoder", reason="mcap-ros2-support is not installed (pip install "
    "mcap-ros2-support, the test extra): the bags are read back by its decoder").DecoderFactory

from msg_adapters import messages as mk  # noqa: E402
from msg_adapters.bag import BagWriter, mcap_path, read_bag, recover  # noqa: E402
from msg_adapters.typestore import TYPES, msgdef, serialize, type_hash  # noqa: E402
from rail_dyn import load_scenario  # noqa: E402
from rail_dyn.service.sim_service import SimulatorService, StopOnSignal  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def decode(typename, raw):
    """Decode with Foxglove's mcap-ros2-support from the schema text alone."""
    class Schema:  # the decoder reads only these attributes
        id, name, encoding, data = 1, typename, "ros2msg", msgdef(typename).encode()
    return DecoderFactory().decoder_for("cdr", Schema())(raw)


def test_cdr_decodes_to_the_same_values_with_an_independent_decoder():
    w = decode("geometry_msgs/msg/WrenchStamped",
               serialize("geometry_msgs/msg/WrenchStamped",
                         mk.wrench_stamped(1_234_567_890_123, "w1_left_contact", 151234.5)))
    assert (w.header.stamp.sec, w.header.stamp.nanosec) == (1234, 567890123)
    assert w.header.frame_id == "w1_left_contact" and w.wrench.force.z == 151234.5
    imu = decode("sensor_msgs/msg/Imu", serialize("sensor_msgs/msg/Imu",
                                                  mk.imu_accel(5, "rail", 98.1)))
    assert imu.linear_acceleration.z == -98.1  # z up
    assert imu.orientation_covariance[0] == -1 and imu.angular_velocity_covariance[0] == -1
    js = decode("sensor_msgs/msg/JointState", serialize(
        "sensor_msgs/msg/JointState", mk.joint_state(7, "track", ["a/left", "a/right"],
                                                     [1e-3, 2e-3], [0.1, 0.2], [5e4, 6e4])))
    assert list(js.name) == ["a/left", "a/right"] and list(js.effort) == [5e4, 6e4]
    da = decode("diagnostic_msgs/msg/DiagnosticArray", serialize(
        "diagnostic_msgs/msg/DiagnosticArray", mk.diagnostic_array(
            9, [{"level": "WARN", "name": "x", "message": "m", "values": {"k": 1.5}}])))
    assert da.status[0].level == 1 and da.status[0].values[0].value == "1.5"
    ck = decode("rosgraph_msgs/msg/Clock", serialize("rosgraph_msgs/msg/Clock", mk.clock(3)))
    assert ck.clock.nanosec == 3


def test_schema_text_is_rosbag2_style_and_hashes_are_rihs01():
    text = msgdef("sensor_msgs/msg/Imu")
    assert text.startswith("std_msgs/Header header\n")
    assert "\n" + "=" * 80 + "\nMSG: std_msgs/Header\n" in text
    for t in TYPES:
        assert type_hash(t).startswith("RIHS01_") and len(type_hash(t)) == 7 + 64


@pytest.fixture(scope="module")
def recorded(tmp_path_factory):
    """An in-process run recorded twice: into a bag and into a list (what was produced)."""
    class ListSink:
        def __init__(self):
            self.items = []

        def open(self, topics):
            self.topics = topics

        def write(self, topic, data, ns):
            self.items.append((topic.name, data, ns))

        def close(self):
            pass

    sc = load_scenario("wayside_wheel_flat", {"distance_m": 0.25})
    svc = SimulatorService(sc)
    out = tmp_path_factory.mktemp("bags") / "flat"
    sink = ListSink()
    summary = svc.run([BagWriter(out), sink])
    return out, sink, svc, summary


def test_every_produced_message_is_in_the_bag_in_order(recorded):
    out, sink, svc, summary = recorded
    got = [(m.topic, m.data, m.log_time_ns) for m in read_bag(out)]
    assert len(got) == len(sink.items) == summary.messages
    key = lambda x: (x[2], x[0])  # noqa: E731 - log time, then topic
    assert sorted(got, key=key) == sorted(sink.items, key=key)


def test_stamps_are_exact_step_times(recorded):
    out, _, svc, _ = recorded
    step_ns = svc.every * svc.dt_ns
    stamps = sorted({m.log_time_ns for m in read_bag(out, topics=["/clock"])})
    assert stamps[0] == 0 and all(s % step_ns == 0 or s == stamps[-1] for s in stamps)
    assert np.all(np.diff(stamps) > 0)
    # at least 10 kHz of samples for the detector's inputs
    assert 1e9 / step_ns >= 10_000


def test_mcap_file_profile_schemas_channels_summary(recorded):
    out, _, svc, _ = recorded
    with open(mcap_path(out), "rb") as f:
        r = make_reader(f)
        header = r.get_header()
        summary = r.get_summary()
    assert header.profile == "ros2"
    assert summary is not None and summary.statistics.message_count > 0
    for ch in summary.channels.values():
        sch = summary.schemas[ch.schema_id]
        assert ch.message_encoding == "cdr" and sch.encoding == "ros2msg"
        assert sch.data.decode() == msgdef(sch.name)
        assert ch.metadata["topic_type_hash"] == type_hash(sch.name)
        qos = yaml.safe_load(ch.metadata["offered_qos_profiles"])
        assert qos[0]["reliability"] in ("reliable", "best_effort")
    names = {ch.topic for ch in summary.channels.values()}
    assert {"/clock", "/rail_dyn/wheels/w1_left/contact_force", "/rail_dyn/wayside/sleepers",
            "/rail_dyn/wayside/rail_left_2p1/imu/data_raw", "/diagnostics",
            "/rail_dyn/wayside/cribs"} <= names
    clock = next(c for c in summary.channels.values() if c.topic == "/clock")
    assert yaml.safe_load(clock.metadata["offered_qos_profiles"])[0]["reliability"] == \
        "best_effort"


def test_metadata_yaml_field_by_field(recorded):
    out, _, _, summary = recorded
    info = yaml.safe_load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["ros_distro"] == "jazzy"
    assert info["relative_file_paths"] == [mcap_path(out).name]
    assert info["message_count"] == summary.messages == info["files"][0]["message_count"]
    msgs = list(read_bag(out))
    assert info["starting_time"]["nanoseconds_since_epoch"] == msgs[0].log_time_ns
    assert info["duration"]["nanoseconds"] == msgs[-1].log_time_ns - msgs[0].log_time_ns
    keys = {"history", "depth", "reliability", "durability", "deadline", "lifespan",
            "liveliness", "liveliness_lease_duration", "avoid_ros_namespace_conventions"}
    for entry in info["topics_with_message_count"]:
        tm = entry["topic_metadata"]
        assert tm["serialization_format"] == "cdr"
        assert tm["type_description_hash"] == type_hash(tm["type"])
        assert set(tm["offered_qos_profiles"][0]) == keys
        assert entry["message_count"] == sum(1 for m in msgs if m.topic == tm["name"])


def test_metadata_is_written_at_close_only_and_in_the_mcap_as_rosbag2_does(
        recorded, tmp_path):
    """rosbag2 Jazzy (SequentialWriter::close, MCAPStorage::update_metadata): metadata.yaml
    at close, never before (a killed run's yaml would claim counts it does not hold), and a
    Metadata record ``rosbag2`` whose ``serialized_metadata`` is the same BagMetadata; the
    recorded QoS is what a recorder sees of a publisher: no history, depth 0."""
    from msg_adapters.qos import reliable
    from msg_adapters.topics import Topic
    w = BagWriter(tmp_path / "b")
    t = Topic("/x", "std_msgs/msg/String", reliable(10_000))
    w.open([t])
    w.write(t, b"\x00\x01\x00\x00\x01\x00\x00\x00\x00", 5)
    assert not (tmp_path / "b" / "metadata.yaml").exists()
    w.close()
    assert (tmp_path / "b" / "metadata.yaml").is_file()
    out = recorded[0]
    info = yaml.safe_load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    with open(mcap_path(out), "rb") as f:
        records = [m for m in make_reader(f).iter_metadata() if m.name == "rosbag2"]
    assert len(records) == 1
    assert yaml.safe_load(records[0].metadata["serialized_metadata"]) == info
    for entry in info["topics_with_message_count"]:
        q = entry["topic_metadata"]["offered_qos_profiles"][0]
        assert (q["history"], q["depth"]) == ("unknown", 0)


def test_rosbags_reads_the_bag(recorded):
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    out, _, _, summary = recorded
    ts = get_typestore(Stores.ROS2_JAZZY)
    with Reader(out) as r:
        assert r.message_count == summary.messages
        for conn, _, raw in r.messages():
            ts.deserialize_cdr(raw, conn.msgtype)


def test_bag_refuses_to_overwrite(tmp_path):
    (tmp_path / "b").mkdir()
    with pytest.raises(Exception, match="exists"):
        BagWriter(tmp_path / "b")


def _start_run(out, distance="6.0"):
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    return subprocess.Popen([sys.executable, "-m", "rail_dyn", "run", "wayside_wheel_flat",
                             "--set", f"distance_m={distance}", "--out", str(out)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, env=env, cwd=ROOT)


def _wait_for_bytes(path, n, timeout=120):
    t0 = time.time()
    while time.time() - t0 < timeout:
        if path.exists() and path.stat().st_size > n:
            return
        time.sleep(0.2)
    raise AssertionError(f"{path} did not grow past {n} bytes")


class _SignalInsideWrite(BagWriter):
    """A bag writer that sends this process a signal from inside its 500th write, i.e. the
    signal lands while the writer is busy (where a KeyboardInterrupt loses a chunk)."""
    sig = signal.SIGINT
    writes = 0

    def write(self, topic, data, stamp_ns):
        self.writes += 1
        if self.writes == 500:
            os.kill(os.getpid(), self.sig)
        super().write(topic, data, stamp_ns)


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_signal_inside_the_writer_stops_at_the_next_sample(tmp_path, sig):
    saved = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        stop = StopOnSignal()
        svc = SimulatorService(load_scenario("wayside_wheel_flat", {"distance_m": 0.3}))
        bag = _SignalInsideWrite(tmp_path / "bag")
        bag.sig = sig
        summ = svc.run([bag], should_stop=stop)
    finally:
        for s, h in saved.items():
            signal.signal(s, h)
    assert stop() and summ.stopped_early and bag.writes < 1000
    info = yaml.safe_load((tmp_path / "bag" / "metadata.yaml").read_text())
    n = sum(1 for _ in read_bag(tmp_path / "bag"))
    assert info["rosbag2_bagfile_information"]["message_count"] == n == bag.writes


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM])
def test_interrupted_run_leaves_a_complete_bag(tmp_path, sig):
    out = tmp_path / "bag"
    p = _start_run(out)
    _wait_for_bytes(mcap_path(out), 600_000)
    p.send_signal(sig)
    _, err = p.communicate(timeout=60)
    assert p.returncode == 130, err
    with open(mcap_path(out), "rb") as f:
        assert make_reader(f).get_summary() is not None
    info = yaml.safe_load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == sum(1 for _ in read_bag(out)) > 0


@pytest.mark.slow
def test_killed_run_is_readable_and_recoverable(tmp_path):
    out = tmp_path / "bag"
    p = _start_run(out)
    _wait_for_bytes(mcap_path(out), 600_000)
    p.send_signal(signal.SIGKILL)
    p.wait(timeout=30)
    partial = list(read_bag(out, complete=False))
    assert len(partial) > 1000
    for m in partial[:50] + partial[-50:]:
        decode(m.type, m.data)  # every message of the complete chunks decodes
    rep = recover(out)
    n = rep.kept
    assert n == len(partial) and not rep.dropped  # a chunk is written whole: no torn tail
    with open(mcap_path(out), "rb") as f:
        assert make_reader(f).get_summary().statistics.message_count == n
    info = yaml.safe_load((out / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["message_count"] == n


#: what each folder of rail_dyn may import (besides itself): the layers of docs/architecture.md
LAYERS = {"model": set(), "stepping": {"model"}, "wayside": {"model"},
          "validation": {"model", "stepping", "wayside", "service"}}
OUTSIDE = ("msg_adapters", "rclpy", "cyclonedds")  # the service and ros folders' only
FOLDERS = set(LAYERS) | {"service", "ros"}


def _imports(path: Path) -> list[str]:
    """Every module ``path`` imports (function-level ones too), as dotted absolute names."""
    pkg = list(path.relative_to(ROOT).with_suffix("").parts[:-1])
    out = []
    for ln in path.read_text().splitlines():
        words = ln.strip().split()
        if len(words) < 2 or words[0] not in ("import", "from"):
            continue
        name = words[1]
        if name.startswith("."):
            dots = len(name) - len(name.lstrip("."))
            base = pkg[:len(pkg) - dots + 1]
            rest = name.lstrip(".")
            if not rest:  # from . import a, b: modules of that package
                out += [".".join(base + [w.strip(",()")]) for w in words[3:]
                        if w.strip(",()") and w != "as"]
                continue
            name = ".".join(base + [rest])
        out.append(name)
    return out


def test_layers_import_only_downwards():
    """model knows nothing of stepping, the detector or ROS; stepping and the detector only of
    the model; only service/ and ros/ touch msg_adapters, rclpy or DDS (docs/architecture.md)."""
    seen = set()
    for folder, allowed in LAYERS.items():
        for p in (ROOT / "rail_dyn" / folder).rglob("*.py"):
            for name in _imports(p):
                seen.add(name)
                assert not name.startswith(OUTSIDE), (p, name)
                parts = name.split(".")
                if parts[0] == "rail_dyn" and len(parts) > 1 and parts[1] in FOLDERS:
                    assert parts[1] == folder or parts[1] in allowed, (p, name)
    # the parser sees relative imports: the checks ran on real import lines
    assert "rail_dyn.model.scenario" in seen and "rail_dyn.stepping.simulation" in seen
    for p in (ROOT / "rail_dyn").glob("*.py"):  # the package's own: the public API
        assert not any(n.startswith(OUTSIDE) for n in _imports(p)), p


@pytest.mark.slow
def test_example_bag_regenerates_byte_for_byte(tmp_path):
    """bags/wayside_wheel_flat was made by `make example-bag` (the reference kernel); running
    it again gives the same files, byte for byte (no clock time in them)."""
    ref = ROOT / "bags" / "wayside_wheel_flat"
    out = tmp_path / "wayside_wheel_flat"  # the same name: it is written into the files
    p = subprocess.run([sys.executable, "-m", "rail_dyn", "run", "wayside_wheel_flat",
                        "--set", "integrator.kernel=reference", "--out", str(out)],
                       capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert p.returncode == 0, p.stderr
    assert len(list(read_bag(ref))) > 10000
    names = sorted(f.name for f in ref.iterdir())
    assert names == sorted(f.name for f in out.iterdir())
    made_with = json.loads((ROOT / "bags" / "wayside_wheel_flat.made_with.json").read_text())
    if made_with == numeric_environment():
        for name in names:
            assert (ref / name).read_bytes() == (out / name).read_bytes(), name
        return
    # Other NumPy/SciPy/BLAS builds round differently (runs are byte-identical in
    # one environment, not across library releases): the same files, metadata, topics,
    # stamps and strings, and every number within 1e-9 of its topic's largest.
    assert (ref / "metadata.yaml").read_bytes() == (out / "metadata.yaml").read_bytes()
    mcap_name = next(n for n in names if n.endswith(".mcap"))
    a, b = _decoded_bag(ref / mcap_name), _decoded_bag(out / mcap_name)
    assert a.keys() == b.keys()
    for topic in a:
        (ta, sa, xa), (tb, sb, xb) = a[topic], b[topic]
        assert ta == tb and sa == sb, topic
        assert xa.shape == xb.shape, topic
        assert np.abs(xa - xb).max(initial=0.0) <= 1e-9 * np.abs(xa).max(initial=1.0), topic


def numeric_environment() -> dict:
    """What decides a run's round-off (recorded by `make example-bag`)."""
    import platform

    import scipy
    return {"numpy": np.__version__, "scipy": scipy.__version__,
            "machine": platform.machine()}


def _flatten(obj, nums, strs):
    if isinstance(obj, (bool, int, float)):
        nums.append(float(obj))
    elif isinstance(obj, str):
        strs.append(obj)
    elif isinstance(obj, (list, tuple)):
        for x in obj:
            _flatten(x, nums, strs)
    else:
        for name in obj.__slots__:
            _flatten(getattr(obj, name), nums, strs)


def _decoded_bag(path):
    """topic -> (log times, strings, numbers) of every message, decoded by mcap_ros2."""
    raw = {}
    with open(path, "rb") as f:
        for _, ch, m, d in make_reader(f, decoder_factories=[DecoderFactory()]
                                       ).iter_decoded_messages():
            nums, strs = [], []
            _flatten(d, nums, strs)
            t, s, x = raw.setdefault(ch.topic, ([], [], []))
            t.append(m.log_time)
            s.append(tuple(strs))
            x.append(nums)
    return {k: (t, s, np.array(x, dtype=float)) for k, (t, s, x) in raw.items()}
