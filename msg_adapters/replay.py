"""Read the simulator's topics back out of a bag as NumPy arrays (for the detector and tests)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .bag import BagError, bag_topics, read_bag
from .topics import AEI, CRIBS, SLEEPERS, TRUTH_WHEELS, WHEELS
from .typestore import deserialize

__all__ = ["seat_forces", "crib_loads", "contact_forces", "namespace_of", "joint_efforts",
           "imu_accel_down", "is_train_bag", "train_truth", "aei_events"]


def _t(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def namespace_of(bag_dir: str | Path) -> str:
    """The simulator namespace of a bag: the prefix of its wheels/... topics, or a train's
    wayside/truth/... (from the bag's summary: no message is read)."""
    seen = bag_topics(bag_dir)
    for topic in seen:
        if "/wheels/" in topic and topic.endswith("/contact_force"):
            return topic.split("/wheels/")[0]
    for topic in seen:
        if topic.endswith("/" + TRUTH_WHEELS):
            return topic[:-len(TRUTH_WHEELS) - 1]
    listed = ", ".join(seen[:5]) + (", ..." if len(seen) > 5 else "")
    raise BagError(f"{bag_dir}: not a rail_dyn bag (no <namespace>/wheels/<wheel>/contact_force "
                   f"topic; it has {listed or 'no messages'}); record one with `rail-dyn run "
                   f"SCENARIO --out BAG` or the simulator node")


def _payloads(bag_dir, topics) -> dict[str, list[bytes]]:
    """The payloads of each of ``topics`` in log-time order, in one pass over the bag (each
    pass decompresses and parses every chunk: the topics share them)."""
    out: dict[str, list[bytes]] = {t: [] for t in topics}
    for m in read_bag(bag_dir, topics=list(topics)):
        out[m.topic].append(m.data)
    return out


def seat_forces(bag_dir: str | Path, namespace: str | None = None):
    """(t (n,), effort (n, channels) N, names) from ``<ns>/wayside/sleepers``."""
    return joint_efforts(bag_dir, SLEEPERS, namespace)


def crib_loads(bag_dir: str | Path, namespace: str | None = None):
    """(t (n,), load (n, cribs) N, names) from ``<ns>/wayside/cribs``."""
    return joint_efforts(bag_dir, CRIBS, namespace)


def joint_efforts(bag_dir, relative: str, namespace: str | None = None):
    ns = namespace if namespace is not None else namespace_of(bag_dir)
    t, rows, names = [], [], None
    for m in read_bag(bag_dir, topics=[f"{ns}/{relative}"]):
        js = deserialize("sensor_msgs/msg/JointState", m.data)
        names = list(js.name)
        t.append(_t(js.header.stamp))
        rows.append(np.asarray(js.effort, dtype=float))
    if names is None:
        raise BagError(f"{bag_dir}: no {ns}/{relative} messages: the scenario it was recorded "
                       f"from has no such sensors (the wayside scenarios have them, e.g. "
                       f"wayside_wheel_flat)")
    return np.array(t), np.array(rows), names


def contact_forces(bag_dir: str | Path, namespace: str | None = None):
    """(t (n,), force (n, 4) N) from the four ``wheels/<w>/contact_force`` topics (truth)."""
    ns = namespace if namespace is not None else namespace_of(bag_dir)
    topics = [f"{ns}/wheels/{w}/contact_force" for w in WHEELS]
    got = _payloads(bag_dir, topics)
    cols = []
    for topic in topics:
        msgs = [deserialize("geometry_msgs/msg/WrenchStamped", d) for d in got[topic]]
        cols.append((np.array([_t(m.header.stamp) for m in msgs]),
                     np.array([m.wrench.force.z for m in msgs])))
    return cols[0][0], np.stack([f for _, f in cols], 1)


def imu_accel_down(bag_dir: str | Path, sensor_names, namespace: str | None = None):
    """(t (n,), accel (n, sensors) m/s^2, positive down) of ``wayside/<name>/imu/data_raw``
    on a common time base (NaN where a sensor had no reading)."""
    ns = namespace if namespace is not None else namespace_of(bag_dir)
    topic = {name: f"{ns}/wayside/{name}/imu/data_raw" for name in sensor_names}
    got = _payloads(bag_dir, topic.values())
    series = {}
    for name in sensor_names:
        d = {}
        for data in got[topic[name]]:
            msg = deserialize("sensor_msgs/msg/Imu", data)
            d[msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec] = \
                -msg.linear_acceleration.z
        series[name] = d
    stamps = sorted(set().union(*[set(d) for d in series.values()])) if series else []
    out = np.full((len(stamps), len(sensor_names)), np.nan)
    index = {s: i for i, s in enumerate(stamps)}
    for j, name in enumerate(sensor_names):
        for s, v in series[name].items():
            out[index[s], j] = v
    return np.array(stamps) * 1e-9, out


def is_train_bag(bag_dir: str | Path) -> bool:
    """Whether the bag holds a train's passage (its truth topic, no wheel topics)."""
    return any(t.endswith("/" + TRUTH_WHEELS) for t in bag_topics(bag_dir))


def _statuses(bag_dir, relative, namespace):
    ns = namespace if namespace is not None else namespace_of(bag_dir)
    out = []
    for m in read_bag(bag_dir, topics=[f"{ns}/{relative}"]):
        arr = deserialize("diagnostic_msgs/msg/DiagnosticArray", m.data)
        for st in arr.status:
            out.append((_t(arr.header.stamp), st.name, {kv.key: kv.value for kv in st.values}))
    return out


def train_truth(bag_dir: str | Path, namespace: str | None = None) -> dict[str, dict]:
    """{car/axle/side: values} of a train bag's ``wayside/truth/wheels`` (true_peak_n,
    nominal_n, ... as strings)."""
    return {name: vals for _, name, vals in _statuses(bag_dir, TRUTH_WHEELS, namespace)}


def aei_events(bag_dir: str | Path, namespace: str | None = None) -> list[dict]:
    """The AEI reader's events of a train bag in order, each with its ``stamp_s``."""
    return [dict(vals, stamp_s=t) for t, _, vals in _statuses(bag_dir, AEI, namespace)]
