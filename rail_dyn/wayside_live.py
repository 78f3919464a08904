"""The wayside impact detector on live DDS topics (``rail-dyn detect --live``), no ROS install.

Subscribes to the simulator's crib circuits and crib accelerometers, feeds the streaming
detector in stamp order (a crib sample waits for its accelerometer samples, as the bag replay
pairs them by stamp), prints each wheel passage as it completes and a final report equal to
``rail-dyn detect`` on a bag of the same run. Says what happened: joined late, publisher
finished, publisher lost (no end-of-run message).
"""

from __future__ import annotations

import math
import threading
import time
from typing import Callable, Optional

import numpy as np

from cyclonedds.core import Listener
from msg_adapters.dds import DdsNode
from msg_adapters.qos import reliable
from msg_adapters.topics import CRIBS, Topic, resolve

from .impact_detector import DetectorParams, StreamingDetector, WheelPassage

__all__ = ["LiveDetector"]


def _ns(stamp) -> int:
    return stamp.sec * 1_000_000_000 + stamp.nanosec


class LiveDetector:
    def __init__(self, namespace: str = "rail_dyn", params: Optional[DetectorParams] = None,
                 say: Callable[[str], None] = print):
        self.ns = namespace
        self.params = params or DetectorParams()
        self.say = say
        self.node = DdsNode("impact_detector", "/" + namespace.strip("/"))
        self.lock = threading.Lock()
        self.detector: Optional[StreamingDetector] = None
        self.pending: dict[int, np.ndarray] = {}
        self.accel: dict[int, list] = {}
        self.passages: list[WheelPassage] = []
        self.first_stamp = None
        self.last_stamp = None
        self.samples = 0
        self.finished = False
        self.publishers = 0
        self.ever_matched = False
        self.lost = False
        self.last_data = time.monotonic()
        rel = reliable(1000)
        self.node.reader(Topic(resolve(namespace, CRIBS), "sensor_msgs/msg/JointState", rel),
                         Listener(on_data_available=self._on_cribs,
                                  on_subscription_matched=self._on_matched))
        self.node.reader(Topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray",
                               reliable(10)), Listener(on_data_available=self._on_diag))
        self.imu_readers = []

    # ---- DDS callbacks (cyclonedds listener threads)
    def _on_matched(self, reader, status) -> None:
        with self.lock:
            self.publishers = status.current_count
            if status.current_count_change > 0:
                self.ever_matched = True
                self.say(f"publisher matched ({status.current_count})")
            elif status.current_count == 0 and not self.finished:
                self.lost = True
                t = self.last_stamp * 1e-9 if self.last_stamp is not None else math.nan
                self.say(f"publisher lost at sim time {t:.6f} s without an end-of-run message: "
                         f"the report covers what arrived")

    def _on_diag(self, reader) -> None:
        for msg in reader.take(N=100):
            for st in msg.status:
                if st.message == "finished":
                    with self.lock:
                        self.finished = True

    def _on_cribs(self, reader) -> None:
        for msg in reader.take(N=1000):
            with self.lock:
                if self.detector is None:
                    self._start(list(msg.name), _ns(msg.header.stamp))
                s = _ns(msg.header.stamp)
                self.pending[s] = np.asarray(msg.effort, dtype=float)
                self.last_stamp = s if self.last_stamp is None else max(self.last_stamp, s)
                self.last_data = time.monotonic()
                self._drain(final=False)

    def _on_imu(self, j: int, reader) -> None:
        for msg in reader.take(N=1000):
            with self.lock:
                s = _ns(msg.header.stamp)
                self.accel.setdefault(s, [math.nan] * len(self.detector.names))[j] = \
                    -msg.linear_acceleration.z
                self._drain(final=False)

    # ---- detector feeding, in stamp order
    def _start(self, names, stamp) -> None:
        self.detector = StreamingDetector(names, self.params)
        self.first_stamp = stamp
        if stamp > 0:
            self.say(f"joined late: first sample at sim time {stamp * 1e-9:.6f} s; earlier "
                     f"samples are not kept by the publisher (volatile QoS)")
        rel = reliable(1000)
        for j, n in enumerate(names):
            topic = Topic(resolve(self.ns, f"wayside/{n}/imu/data_raw"), "sensor_msgs/msg/Imu",
                          rel)
            self.imu_readers.append(self.node.reader(
                topic, Listener(on_data_available=lambda r, j=j: self._on_imu(j, r))))

    def _drain(self, final: bool) -> None:
        n = len(self.detector.names) if self.detector else 0
        for s in sorted(self.pending):
            acc = self.accel.get(s)
            complete = acc is not None and not any(math.isnan(a) for a in acc)
            if not (complete or final):
                break
            load = self.pending.pop(s)
            self.accel.pop(s, None)
            self.samples += 1
            if acc is None:
                acc = [math.nan] * n
            for w in self.detector.feed(s * 1e-9, load, acc):
                self.passages.append(w)
                self.say(f"{w.wheel} {w.side}: {w.level}, peak {w.peak_n / 1e3:.1f} kN, "
                         f"nominal {w.nominal_n / 1e3:.1f} kN, ratio {w.impact_ratio:.2f}")

    # ---- main loop
    def run(self, idle_timeout: float = 10.0, max_wait: float = 600.0) -> list[WheelPassage]:
        """Listen until the run finished (or the publisher was lost) and no data came for
        ``idle_timeout`` s, or nothing at all came for ``max_wait`` s; then report."""
        t0 = time.monotonic()
        while True:
            time.sleep(0.05)
            with self.lock:
                quiet = time.monotonic() - self.last_data
                done = (self.finished or self.lost) and quiet > min(idle_timeout, 1.0)
                if done or (self.detector is not None and quiet > idle_timeout) or \
                        (self.detector is None and time.monotonic() - t0 > max_wait):
                    break
        with self.lock:
            if self.detector is not None:
                self._drain(final=True)
                for w in self.detector.flush():
                    self.passages.append(w)
            if self.finished:
                self.say(f"publisher finished the run: {self.samples} crib samples received")
        return sorted(self.passages, key=lambda w: (w.wheel, w.side))
