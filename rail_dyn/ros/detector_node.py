"""Wayside impact detector node: subscribes to the simulator's crib circuits (and their
accelerometers), runs the streaming detector core and publishes one DiagnosticStatus per wheel
passage on ``wayside/impacts``. Run it with ``use_sim_time:=true`` (the launch file does).
"""

import math
import sys

import rclpy
from rclpy.node import Node

from msg_adapters import messages as mk
from msg_adapters.qos import reliable
from msg_adapters.topics import CRIBS, IMPACTS, impacts_topic

from ..impact_detector import DetectorParams, StreamingDetector
from ..schema import build, describe
from .qos_map import msg_class, to_rclpy


class DetectorNode(Node):
    def __init__(self):
        super().__init__("impact_detector")
        self.declare_parameter("simulator_namespace", "/rail_dyn")
        vals = {}
        for name, default, unit, doc, source in describe(DetectorParams):
            self.declare_parameter(name, default)
            vals[name] = self.get_parameter(name).value
        self.params = build(DetectorParams, vals, "detector")
        ns = self.get_parameter("simulator_namespace").value.rstrip("/")
        self.ns = ns
        self.detector = None
        self.accel = {}
        self.imu_subs = []
        self.pub = self.create_publisher(msg_class("diagnostic_msgs/msg/DiagnosticArray"),
                                         IMPACTS, to_rclpy(impacts_topic("").qos))
        self.create_subscription(msg_class("sensor_msgs/msg/JointState"), f"{ns}/{CRIBS}",
                                 self.on_cribs, to_rclpy(reliable(1000)))

    def _subscribe_imus(self, names):
        for j, n in enumerate(names):
            self.imu_subs.append(self.create_subscription(
                msg_class("sensor_msgs/msg/Imu"), f"{self.ns}/wayside/{n}/imu/data_raw",
                lambda m, j=j: self.on_imu(j, m), to_rclpy(reliable(1000))))

    def on_imu(self, j, msg):
        ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        self.accel.setdefault(ns, [math.nan] * len(self.detector.names))[j] = \
            -msg.linear_acceleration.z
        if len(self.accel) > 5000:  # bounded: drop the oldest
            for k in sorted(self.accel)[:1000]:
                del self.accel[k]

    def on_cribs(self, msg):
        if self.detector is None:
            self.detector = StreamingDetector(list(msg.name), self.params)
            self._subscribe_imus(list(msg.name))
        ns = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        acc = self.accel.pop(ns, None)
        for w in self.detector.feed(ns * 1e-9, list(msg.effort), acc):
            self.publish(w, ns)

    def publish(self, w, ns):
        from msg_adapters.typestore import serialize
        data = serialize("diagnostic_msgs/msg/DiagnosticArray",
                         mk.diagnostic_array(ns, [w.as_status()]))
        self.pub.publish(data)
        log = self.get_logger().warning if w.level != "OK" else self.get_logger().info
        log(f"{w.wheel} {w.side}: {w.level}, peak {w.peak_n / 1e3:.1f} kN, "
            f"ratio {w.impact_ratio:.2f}")


def main(args=None):
    rclpy.init(args=args)
    node = DetectorNode()
    try:
        rclpy.spin(node)
    except KeyboardInterrupt:
        pass
    finally:
        if node.detector is not None:
            for w in node.detector.flush():
                node.publish(w, 0)
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())
