"""The wayside impact detector on live DDS topics (``rail-dyn detect --live``), no ROS install.

Subscribes to the simulator's crib circuits and to every ``wayside/*/imu/data_raw`` topic it
discovers (DDS built-in publication topic), from before the first sample, so accelerometers
and cribs are paired from the run's start (:class:`~rail_dyn.wayside_feed.CribFeed`: stamp
order, whatever the arrival order). Prints each wheel passage as it completes and a final
report equal to ``rail-dyn detect`` on a bag of the same run. Says what happened: joined late,
publisher finished, publisher lost (no end-of-run message).
"""

from __future__ import annotations

import math
import threading
import time
from typing import Callable, Optional

from cyclonedds.builtin import BuiltinDataReader, BuiltinTopicDcpsPublication
from cyclonedds.core import Listener
from cyclonedds.internal import InvalidSample
from msg_adapters.dds import DdsNode
from msg_adapters.qos import reliable
from msg_adapters.topics import CRIBS, SUBSCRIBER_DEPTH, Topic, resolve

from .impact_detector import DetectorParams, WheelPassage
from .wayside_feed import CribFeed

__all__ = ["LiveDetector"]


def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def _valid(samples):
    """Data samples only: a writer leaving delivers an InvalidSample (instance state)."""
    return [m for m in samples if not isinstance(m, InvalidSample)]


class LiveDetector:
    def __init__(self, namespace: str = "rail_dyn", params: Optional[DetectorParams] = None,
                 say: Callable[[str], None] = print):
        self.ns = namespace
        self.params = params or DetectorParams()
        self.say = say
        self.node = DdsNode("impact_detector", "/" + namespace.strip("/"))
        self.lock = threading.Lock()
        self.feed = CribFeed(self.params, say=say)
        self.finished = False
        self.publishers = 0
        self.lost = False
        self.last_data = time.monotonic()
        self.imu_readers: dict[str, object] = {}
        rel = reliable(SUBSCRIBER_DEPTH)
        self._imu_prefix = "rt" + resolve(namespace, "wayside/")
        self._pubs = BuiltinDataReader(self.node.dp, BuiltinTopicDcpsPublication)
        self.node.reader(Topic(resolve(namespace, CRIBS), "sensor_msgs/msg/JointState", rel),
                         Listener(on_data_available=self._on_cribs,
                                  on_subscription_matched=self._on_matched))
        self.node.reader(Topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray",
                               reliable(10)), Listener(on_data_available=self._on_diag))
        self.discover()

    @property
    def passages(self) -> list[WheelPassage]:
        return self.feed.passages

    @property
    def detector(self):
        return self.feed.detector

    # ---- accelerometer topics, as they appear
    def discover(self) -> None:
        """Subscribe to every ``<ns>/wayside/<sensor>/imu/data_raw`` published on the domain."""
        for p in self._pubs.take(N=1000):
            name = getattr(p, "topic_name", None) or ""
            if not (name.startswith(self._imu_prefix) and name.endswith("/imu/data_raw")):
                continue
            sensor = name[len(self._imu_prefix):-len("/imu/data_raw")]
            if sensor in self.imu_readers or "/" in sensor:
                continue
            topic = Topic(name[2:], "sensor_msgs/msg/Imu", reliable(SUBSCRIBER_DEPTH))
            self.imu_readers[sensor] = self.node.reader(
                topic, Listener(on_data_available=lambda r, n=sensor: self._on_imu(n, r)))

    # ---- DDS callbacks (cyclonedds listener threads)
    def _on_matched(self, reader, status) -> None:
        with self.lock:
            self.publishers = status.current_count
            if status.current_count_change > 0:
                self.say(f"publisher matched ({status.current_count})")
            elif status.current_count == 0 and not self.finished:
                self.lost = True
                last = self.feed.last_stamp
                t = last * 1e-9 if last is not None else math.nan
                self.say(f"publisher lost at sim time {t:.6f} s without an end-of-run message: "
                         f"the report covers what arrived")

    def _on_diag(self, reader) -> None:
        for msg in _valid(reader.take(N=100)):
            for st in msg.status:
                if st.message == "finished" and st.name == "rail_dyn: simulator":
                    with self.lock:
                        self.finished = True

    def _on_cribs(self, reader) -> None:
        for msg in _valid(reader.take(N=1000)):
            with self.lock:
                self.last_data = time.monotonic()
                self._say_all(self.feed.on_cribs(_ns(msg.header.stamp), list(msg.name),
                                                 msg.effort))

    def _on_imu(self, name: str, reader) -> None:
        for msg in _valid(reader.take(N=1000)):
            with self.lock:
                self._say_all(self.feed.on_accel(name, _ns(msg.header.stamp),
                                                 -msg.linear_acceleration.z))

    def _say_all(self, passages) -> None:
        for w in passages:
            self.say(f"{w.wheel} {w.side}: {w.level}, peak {w.peak_n / 1e3:.1f} kN, "
                     f"nominal {w.nominal_n / 1e3:.1f} kN, ratio {w.impact_ratio:.2f}")

    # ---- main loop
    def run(self, idle_timeout: float = 10.0, max_wait: float = 600.0) -> list[WheelPassage]:
        """Listen until the run finished (or the publisher was lost) and no data came for
        ``idle_timeout`` s, or nothing at all came for ``max_wait`` s; then report."""
        t0 = time.monotonic()
        while True:
            time.sleep(0.05)
            self.discover()
            with self.lock:
                quiet = time.monotonic() - self.last_data
                started = self.feed.detector is not None
                done = (self.finished or self.lost) and quiet > min(idle_timeout, 1.0)
                if done or (started and quiet > idle_timeout) or \
                        (not started and time.monotonic() - t0 > max_wait):
                    break
        with self.lock:
            self._say_all(self.feed.finish())
            if self.finished:
                self.say(f"publisher finished the run: {self.feed.samples} crib samples "
                         f"received")
        return sorted(self.feed.passages, key=lambda w: (w.wheel, w.side))
