"""Read the simulator's topics back out of a bag as NumPy arrays (for the detector and tests)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .bag import BagError, read_bag
from .topics import CRIBS, SLEEPERS, WHEELS
from .typestore import deserialize

__all__ = ["seat_forces", "crib_loads", "contact_forces", "namespace_of", "joint_efforts",
           "imu_accel_down"]


def _t(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def namespace_of(bag_dir: str | Path) -> str:
    """The simulator namespace of a bag: the prefix of its wheels/... topics."""
    seen = set()
    for m in read_bag(bag_dir):
        if "/wheels/" in m.topic and m.topic.endswith("/contact_force"):
            return m.topic.split("/wheels/")[0]
        seen.add(m.topic)
    listed = ", ".join(sorted(seen)[:5]) + (", ..." if len(seen) > 5 else "")
    raise BagError(f"{bag_dir}: not a rail_dyn bag (no <namespace>/wheels/<wheel>/contact_force "
                   f"topic; it has {listed or 'no messages'}); record one with `rail-dyn run "
                   f"SCENARIO --out BAG` or the simulator node")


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
    cols = {}
    for i, w in enumerate(WHEELS):
        ts, fs = [], []
        for m in read_bag(bag_dir, topics=[f"{ns}/wheels/{w}/contact_force"]):
            msg = deserialize("geometry_msgs/msg/WrenchStamped", m.data)
            ts.append(_t(msg.header.stamp))
            fs.append(msg.wrench.force.z)
        cols[i] = (np.array(ts), np.array(fs))
    t = cols[0][0]
    return t, np.stack([cols[i][1] for i in range(4)], 1)


def imu_accel_down(bag_dir: str | Path, sensor_names, namespace: str | None = None):
    """(t (n,), accel (n, sensors) m/s^2, positive down) of ``wayside/<name>/imu/data_raw``
    on a common time base (NaN where a sensor had no reading)."""
    ns = namespace if namespace is not None else namespace_of(bag_dir)
    series = {}
    for name in sensor_names:
        d = {}
        for m in read_bag(bag_dir, topics=[f"{ns}/wayside/{name}/imu/data_raw"]):
            msg = deserialize("sensor_msgs/msg/Imu", m.data)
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
