"""The live Foxglove view, tested with Foxglove's own client: `rail-dyn run --foxglove` serves
every topic with its ROS 2 schema; @foxglove/ws-protocol's client (in Node) subscribes to all,
@foxglove/rosmsg2-serialization decodes them, and every message equals the bag's as rosbags
decodes it. A stalled client and one that leaves mid-run neither slow nor break the run: the
bag is the same to the byte as a run without the server. The npm packages install here from
test/foxglove_client/package-lock.json."""

import dataclasses
import json
import math
import os
import re
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytest.importorskip("foxglove", reason="the live view's package: pip install -e '.[foxglove]'")

from msg_adapters.bag import read_bag  # noqa: E402
from msg_adapters.typestore import deserialize  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
CLIENT = ROOT / "test" / "foxglove_client"
RUN = [sys.executable, "-m", "rail_dyn", "run", "wayside_wheel_flat", "--set",
       "distance_m=0.4", "--foxglove", "127.0.0.1:0", "--foxglove-wait", "120"]


@pytest.fixture(scope="module")
def client_js():
    if shutil.which("node") is None or shutil.which("npm") is None:
        pytest.skip("node and npm are needed for Foxglove's own client")
    if not (CLIENT / "node_modules" / "@foxglove" / "ws-protocol").is_dir():
        r = subprocess.run(["npm", "ci", "--no-audit", "--no-fund"], cwd=CLIENT,
                           capture_output=True, text=True, timeout=600)
        assert r.returncode == 0, r.stdout + r.stderr
    return CLIENT / "client.js"


def _serve(cmd, client_js, client_args=(), env=None):
    """Start the run; once its server is up, Foxglove's client on it. (run, client, out)"""
    run = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                           text=True, env=env)
    url, lines = None, []
    for line in run.stdout:
        lines.append(line)
        m = re.search(r"foxglove: (ws://[0-9.]+:\d+)", line)
        if m:
            url = m.group(1)
            break
    assert url, "".join(lines)
    client = subprocess.Popen(["node", str(client_js), url, *client_args],
                              stdout=subprocess.PIPE, text=True)
    return run, client, lines


def _plain(v):
    """A rosbags message as the JSON the client writes: dicts of fields, lists."""
    if dataclasses.is_dataclass(v):  # its fields, not its constants (upper case in ROS)
        return {f.name: _plain(getattr(v, f.name)) for f in dataclasses.fields(v)
                if f.name != "__msgtype__" and not f.name.isupper()}
    if hasattr(v, "tolist"):
        return v.tolist()
    if isinstance(v, (list, tuple)):
        return [_plain(x) for x in v]
    return v


def _same(a, b, where=""):
    if isinstance(a, dict):
        assert set(a) == set(b), where
        for k in a:
            _same(a[k], b[k], f"{where}.{k}")
    elif isinstance(a, list):
        assert len(a) == len(b), where
        for i, (x, y) in enumerate(zip(a, b)):
            _same(x, y, f"{where}[{i}]")
    elif isinstance(a, float):
        assert (math.isnan(a) and b is None) or a == b, (where, a, b)  # JSON: NaN -> null
    else:
        assert a == b, (where, a, b)


def test_foxglove_client_gets_every_topic_decoded_equal_to_the_bag(tmp_path, client_js):
    bag = tmp_path / "bag"
    # paced (0.02 x real time) so that Node's JSON writing keeps up without drops
    run, client, lines = _serve(RUN + ["--out", str(bag), "--real-time-factor", "0.02"],
                                client_js)
    out, _ = client.communicate(timeout=300)
    rest, _ = run.communicate(timeout=300)
    assert run.returncode == 0, "".join(lines) + rest
    events = [json.loads(x) for x in out.splitlines()]
    info = next(e for e in events if e.get("event") == "serverInfo")
    assert info["name"] == "rail_dyn" and "time" in info["capabilities"]
    channels = {e["topic"]: e for e in events if e.get("event") == "channel"}
    got = [e for e in events if "msg" in e]
    msgs = list(read_bag(bag))
    types = {}
    for m in msgs:
        types[m.topic] = m.type
    assert set(channels) == set(types)
    for topic, typ in types.items():  # as a bag's schema records name them
        assert channels[topic]["schemaName"] == typ
        assert (channels[topic]["encoding"], channels[topic]["schemaEncoding"]) == (
            "cdr", "ros2msg")
    assert len(got) == len(msgs), "a paced run with a keeping-up client loses nothing"
    by_key = {}
    for e in got:
        by_key.setdefault((e["topic"], int(e["logTime"])), []).append(e["msg"])
    for m in msgs:  # the log time is the stamp: simulated time, as /clock gives it
        mine = by_key[(m.topic, m.log_time_ns)]
        _same(_plain(deserialize(m.type, m.data)), mine.pop(0), m.topic)
    times = [int(e["timestamp"]) for e in events if e.get("event") == "time"]
    assert times == sorted(times) and times[-1] <= max(m.log_time_ns for m in msgs)
    assert any(e.get("event") == "close" for e in events)  # the server closed at the end


def test_a_stalled_or_vanished_client_never_slows_or_breaks_the_run(tmp_path, client_js):
    # 3 m: 23,000 messages, more than the socket's buffers hold beyond the SDK's backlog
    longer = [a if a != "distance_m=0.4" else "distance_m=3.0" for a in RUN]
    plain = tmp_path / "plain"
    r = subprocess.run(longer[:7] + ["--out", str(plain)], cwd=ROOT,
                       capture_output=True, text=True, timeout=300)
    assert r.returncode == 0, r.stderr
    for name, args in (("stalled", ["--stall-after", "50"]), ("vanished", ["--max", "50"])):
        bag = tmp_path / name
        run, client, lines = _serve(longer + ["--out", str(bag)], client_js, args)
        t0 = time.monotonic()
        rest, _ = run.communicate(timeout=300)
        text = "".join(lines) + rest
        assert run.returncode == 0, text
        if name == "stalled":
            # the SDK's outbox filled; it dropped the oldest and the run went on
            assert "a client fell behind by 1024 messages" in text, text
        assert time.monotonic() - t0 < 300
        client.kill()
        client.communicate()
        # the run's bag: the same messages to the byte as without the live view
        assert list(read_bag(bag)) == list(read_bag(plain)), name


def test_a_bad_address_or_a_taken_port_fails_before_any_work(tmp_path):
    r = subprocess.run([sys.executable, "-m", "rail_dyn", "run", "wayside_wheel_flat",
                        "--foxglove", "localhost:70000", "--out", str(tmp_path / "b")],
                       cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 2 and "--foxglove: got 'localhost:70000'" in r.stderr
    assert not (tmp_path / "b").exists()
    import socket
    with socket.socket() as s:  # a port another program holds
        s.bind(("127.0.0.1", 0))
        s.listen(1)
        port = s.getsockname()[1]
        r = subprocess.run([sys.executable, "-m", "rail_dyn", "run", "wayside_wheel_flat",
                            "--set", "distance_m=0.2", "--foxglove", f"127.0.0.1:{port}"],
                           cwd=ROOT, capture_output=True, text=True, timeout=120,
                           env=dict(os.environ))
    assert r.returncode == 2 and f"--foxglove 127.0.0.1:{port}: no server could start" in \
        r.stderr, r.stderr


@pytest.mark.xdist_group("dds")  # rclpy nodes: one worker for all DDS traffic (setup.cfg)
def test_rail_dyn_wayside_serves_its_detectors_verdicts_to_foxglove(tmp_path, client_js):
    pytest.importorskip("rclpy", reason="ROS 2 Jazzy's rclpy: pip install -e '.[ros]'")
    env = dict(os.environ, ROS_DOMAIN_ID=str(60 + os.getpid() % 40))
    run, client, lines = _serve(
        [sys.executable, "-m", "rail_dyn", "wayside", "wayside_wheel_flat", "--foxglove",
         "127.0.0.1:0", "--foxglove-wait", "120", "--out", str(tmp_path / "bag")],
        client_js, ["--topics", "/rail_dyn/wayside/impacts"], env=env)
    rest, _ = run.communicate(timeout=600)
    text = "".join(lines) + rest
    assert run.returncode == 0, text
    out, _ = client.communicate(timeout=60)
    got = [json.loads(x) for x in out.splitlines()]
    verdicts = [s for e in got if e.get("topic") == "/rail_dyn/wayside/impacts" and "msg" in e
                for s in e["msg"]["status"]]
    # the same verdicts the wayside monitor printed from DDS, each wheel once, then the summary
    said = re.findall(r"/rail_dyn/wayside/impacts: (axle_\d) (left|right) (OK|WARN|ERROR)",
                      text)
    assert len(said) == 4
    levels = {0: "OK", 1: "WARN", 2: "ERROR"}
    wheels = [(v["name"].split()[-2], v["name"].split()[-1], levels[v["level"]])
              for v in verdicts if v["name"].startswith("rail_dyn: wheel ")]
    assert sorted(wheels) == sorted(said)
    assert verdicts[-1]["name"] == "rail_dyn: wayside run summary"
