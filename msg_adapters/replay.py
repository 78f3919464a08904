"""Read the simulator's topics back out of a bag as NumPy arrays (for the detector and tests)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .bag import read_bag
from .topics import SLEEPERS, WHEELS
from .typestore import deserialize

__all__ = ["seat_forces", "contact_forces", "namespace_of"]


def _t(stamp) -> float:
    return stamp.sec + stamp.nanosec * 1e-9


def namespace_of(bag_dir: str | Path) -> str:
    """The simulator namespace of a bag: the prefix of its wheels/... topics."""
    for m in read_bag(bag_dir):
        if "/wheels/" in m.topic:
            return m.topic.split("/wheels/")[0]
    raise ValueError(f"{bag_dir}: no rail_dyn wheel topics in this bag")


def seat_forces(bag_dir: str | Path, namespace: str | None = None):
    """(t (n,), effort (n, channels) N, names) from ``<ns>/wayside/sleepers``."""
    ns = namespace if namespace is not None else namespace_of(bag_dir)
    t, rows, names = [], [], None
    for m in read_bag(bag_dir, topics=[f"{ns}/{SLEEPERS}"]):
        js = deserialize("sensor_msgs/msg/JointState", m.data)
        names = list(js.name)
        t.append(_t(js.header.stamp))
        rows.append(np.asarray(js.effort, dtype=float))
    if names is None:
        raise ValueError(f"{bag_dir}: no {ns}/{SLEEPERS} messages (no instrumented sleepers)")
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
