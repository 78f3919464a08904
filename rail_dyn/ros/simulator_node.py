"""rail_dyn simulator node: declares every scenario field as a parameter, then runs the
simulator service core, publishing its messages (pre-serialized CDR) and optionally recording
the same bytes to a bag. It steps in its own loop (no timers, no sim time for itself) and stamps
from the integer step counter. ``ros2 run rail_dyn simulator --ros-args -p speed_kmh:=80.0``.
"""

import sys

import rclpy
from rclpy.signals import SignalHandlerOptions
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.node import Node

from msg_adapters.bag import BagWriter

from ..errors import RailDynError
from ..scenario import load_scenario
from ..sim_service import SimulatorService, StopOnSignal
from .param_table import NODE_PARAMS, overrides_from, scenario_params
from .qos_map import msg_class, to_rclpy


def _descriptor(spec) -> ParameterDescriptor:
    d = ParameterDescriptor(description=spec.description, read_only=True)
    if spec.choices:
        d.additional_constraints = "one of: " + ", ".join(spec.choices)
    if spec.type == "double" and (spec.lower is not None or spec.upper is not None):
        d.floating_point_range = [FloatingPointRange(
            from_value=float(spec.lower if spec.lower is not None else -1e300),
            to_value=float(spec.upper if spec.upper is not None else 1e300), step=0.0)]
    if spec.type == "integer" and (spec.lower is not None or spec.upper is not None):
        d.integer_range = [IntegerRange(
            from_value=int(spec.lower if spec.lower is not None else -2**62),
            to_value=int(spec.upper if spec.upper is not None else 2**62), step=1)]
    return d


class RclpySink:
    """Publishes the service's pre-serialized messages on the node's publishers."""

    def __init__(self, node: Node):
        self.node = node
        self.pubs = {}

    def open(self, topics):
        for t in topics:  # names already resolved against the node's namespace
            self.pubs[t.name] = self.node.create_publisher(msg_class(t.type), t.name,
                                                           to_rclpy(t.qos))

    def write(self, topic, data, stamp_ns):
        self.pubs[topic.name].publish(data)  # rclpy publishes serialized bytes as they are

    def close(self):
        pass


class SimulatorNode(Node):
    def __init__(self):
        super().__init__("rail_dyn_simulator")
        for spec in NODE_PARAMS:
            self.declare_parameter(spec.name, spec.default, _descriptor(spec))
        name = self.get_parameter("scenario").value
        base = load_scenario(name)
        values = {}
        for spec in scenario_params(base):
            self.declare_parameter(spec.name, spec.default, _descriptor(spec))
            values[spec.name] = self.get_parameter(spec.name).value
        self.scenario = load_scenario(name, overrides_from(values, base))  # validates
        self.add_on_set_parameters_callback(
            lambda params: SetParametersResult(
                successful=False, reason="rail_dyn parameters are fixed once the run starts; "
                                         "restart the node with new values"))
        self.service = SimulatorService(
            self.scenario, namespace=self.get_namespace(),
            output_rate_hz=self.get_parameter("output_rate_hz").value)
        self.get_logger().info(f"{self.scenario.name}: V = {self.scenario.speed_kmh:g} km/h, "
                               f"dt = {self.service.sim.dt:.4g} s, {len(self.service.topics)} "
                               f"topics, outputs every {self.service.every} steps")


def main(args=None):
    # our own SIGINT/SIGTERM handling: stop at the next sample so that a recorded bag never
    # loses the chunk being written (rclpy's handler would raise wherever the signal lands)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    stop = StopOnSignal()
    node = None
    try:
        try:
            node = SimulatorNode()
        except RailDynError as exc:
            print(f"rail_dyn simulator: bad parameter: {exc}", file=sys.stderr)
            return 2
        sinks = [RclpySink(node)]
        bag = node.get_parameter("record_bag").value
        if bag:
            sinks.append(BagWriter(bag))

        def should_stop():
            rclpy.spin_once(node, timeout_sec=0.0)  # parameter services, graph events
            return stop() or not rclpy.ok()
        summ = node.service.run(sinks, pace=node.get_parameter("pace").value,
                                should_stop=should_stop)
        node.get_logger().info(f"{'stopped' if summ.stopped_early else 'done'}: {summ.steps} "
                               f"steps, {summ.sim_time_s:.4f} s simulated, {summ.messages} "
                               f"messages, {summ.steps_per_second:,.0f} steps/s")
        return 130 if stop() else 0
    except KeyboardInterrupt:
        return 130
    finally:
        if node is not None:
            node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()


if __name__ == "__main__":
    sys.exit(main())
