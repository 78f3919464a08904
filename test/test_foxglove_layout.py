"""The shipped Foxglove layouts: current with `rail-dyn foxglove-layout`, and every panel's
message path names a topic the run publishes and a field its messages have (walked on the
example bag's messages as rosbags decodes them; a JointState index names the sensor the
series is labelled with)."""

import json
import re
import subprocess
import sys
from pathlib import Path

import pytest

from msg_adapters.bag import read_bag
from msg_adapters.foxglove_layout import layout_paths
from msg_adapters.topics import impacts_topic
from msg_adapters.typestore import deserialize
from rail_dyn.model.scenario import load_scenario
from rail_dyn.service.sim_service import service_topics

ROOT = Path(__file__).resolve().parents[1]
SHIPPED = sorted((ROOT / "config" / "foxglove").glob("*.json"))


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.stem)
def test_a_shipped_layout_is_what_the_command_writes(path):
    r = subprocess.run([sys.executable, "-m", "rail_dyn", "foxglove-layout", path.stem],
                       cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout == path.read_text(), f"regenerate: rail-dyn foxglove-layout {path.stem} " \
                                         f"--out {path.relative_to(ROOT)}"


def _split(path: str, topics) -> tuple[str, list]:
    """'/a/b.c.d[2]' -> ('/a/b', ['c', 'd', 2]) with the longest topic prefix."""
    topic = max((t for t in topics if path == t or path.startswith(t + ".")), key=len,
                default=None)
    assert topic is not None, f"{path}: no such topic"
    rest = path[len(topic) + 1:]
    parts = []
    for name, idx in re.findall(r"([A-Za-z_][A-Za-z0-9_]*)(?:\[(\d+)\])?", rest):
        parts.append(name)
        if idx:
            parts.append(int(idx))
    return topic, parts


def test_every_path_of_the_wayside_layout_reads_a_field_of_the_example_bag():
    layout = json.loads((ROOT / "config" / "foxglove" / "wayside_wheel_flat.json").read_text())
    first = {}
    for m in read_bag(ROOT / "bags" / "wayside_wheel_flat"):
        first.setdefault(m.topic, m)
    verdicts = impacts_topic("/rail_dyn").name  # the detector's, not in a simulator's bag
    labels = {p["value"]: p["label"] for cfg in layout["configById"].values()
              for p in cfg.get("paths", [])}
    seen = set()
    for pid, path in layout_paths(layout):
        if path == verdicts:
            continue
        topic, parts = _split(path, first)
        seen.add(topic)
        value = deserialize(first[topic].type, first[topic].data)
        msg = value
        for p in parts:
            if isinstance(p, int):
                assert p < len(value), f"{pid}: {path}: index {p} of {len(value)}"
                if parts[-1] == p and hasattr(msg, "name"):  # JointState: the named sensor
                    assert msg.name[p] == labels[path], (path, msg.name[p], labels[path])
                value = value[p]
            else:
                assert hasattr(value, p), f"{pid}: {path}: no field {p!r}"
                value = getattr(value, p)
        if parts:
            assert isinstance(float(value), float), path  # a number to plot
    # the four contact forces, both rails' cribs, accelerations and sleepers are drawn
    assert {t for t in seen if "contact_force" in t} == {
        f"/rail_dyn/wheels/{w}/contact_force" for w in ("w1_left", "w1_right", "w2_left",
                                                        "w2_right")}
    assert {"/rail_dyn/wayside/cribs", "/rail_dyn/wayside/sleepers"} <= seen
    assert any(t.endswith("/imu/data_raw") for t in seen)


def test_the_train_layout_reads_only_topics_a_train_run_publishes():
    layout = json.loads((ROOT / "config" / "foxglove" / "unit_train_100.json").read_text())
    names = {t.name for t in service_topics(load_scenario("unit_train_100"),
                                            "/rail_dyn").values()}
    names.add(impacts_topic("/rail_dyn").name)
    for pid, path in layout_paths(layout):
        _split(path, names)
    assert any(p.endswith("/wayside/truth/wheels") for _, p in layout_paths(layout))
