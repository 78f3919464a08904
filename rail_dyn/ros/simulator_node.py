"""rail_dyn simulator node: declares every scenario field as a parameter, then runs the
simulator service core, publishing its messages (rail_dyn's CDR bytes, as they are) and
optionally recording the same bytes to a bag, under the names they are published on (after
remapping). It steps in its own loop (no timers, no sim time for itself), stamps from the
integer step counter and, with ``flow:=lockstep``, keeps pace with its slowest acknowledging
consumer (``lockstep.py``).
``ros2 run rail_dyn rail_dyn_simulator --ros-args -r __ns:=/rail_dyn -p speed_kmh:=80.0``.
"""

import sys
import time

import rclpy
from rclpy.duration import Duration
from dataclasses import replace

from rclpy.node import Node
from rcl_interfaces.msg import SetParametersResult

from msg_adapters.bag import BagWriter

from ..model.errors import RailDynError, ScenarioError
from ..model.scenario import load_scenario
from ..service.sim_service import StopOnSignal, service_topics
from ..service.train_service import service_for
from .detector_node import SUMMARY_NAME
from .lockstep import Gate
from .param_table import NODE_PARAMS, overrides_from, scenario_params
from .params import declare_all, init_or_exit, make_node, refuse_unknown
from .qos_map import msg_class, to_rclpy


class RclpySink:
    """Publishes the service's serialized messages on publishers made beforehand."""

    def __init__(self, node: Node, topics):
        self.node = node
        self.pubs = {t.name: node.create_publisher(msg_class(t.type), t.name, to_rclpy(t.qos))
                     for t in topics}  # names already resolved against the node's namespace

    def open(self, topics):
        missing = [t.name for t in topics if t.name not in self.pubs]
        if missing:
            raise RuntimeError(f"no publisher for {missing}")

    def write(self, topic, data, stamp_ns):
        self.pubs[topic.name].publish(data)  # rclpy publishes serialized bytes as they are

    def close(self):
        pass

    def published_names(self) -> dict:
        """Our name -> the name it is published on (a ``-r from:=to`` remap applied)."""
        return {name: pub.topic_name for name, pub in self.pubs.items()}


class Renamed:
    """A sink that records each topic under another name (the bag: the remapped names)."""

    def __init__(self, sink, names: dict):
        self.sink, self.names = sink, names
        self._topics = {}

    def open(self, topics):
        self._topics = {t.name: replace(t, name=self.names.get(t.name, t.name))
                        for t in topics}
        self.sink.open(list(self._topics.values()))

    def write(self, topic, data, stamp_ns):
        self.sink.write(self._topics[topic.name], data, stamp_ns)

    def close(self):
        self.sink.close()


class _OpenAfter:
    """A sink the run does not close (the node closes it later)."""

    def __init__(self, sink):
        self.sink = sink

    def open(self, topics):
        self.sink.open(topics)

    def write(self, topic, data, stamp_ns):
        self.sink.write(topic, data, stamp_ns)

    def close(self):
        pass


#: after a run with the Foxglove server: how long it waits for the detector's verdicts
FOXGLOVE_VERDICTS_WAIT_S = 10.0


class SimulatorNode(Node):
    def __init__(self):
        super().__init__("rail_dyn_simulator")
        node_values = declare_all(self, NODE_PARAMS)
        name = node_values["scenario"]
        base = load_scenario(name)
        values = declare_all(self, scenario_params(base))
        refuse_unknown(self)  # a mistyped -p is an error, not a run with defaults
        self.scenario = load_scenario(name, overrides_from(values, base))  # validates
        self.add_on_set_parameters_callback(
            lambda params: SetParametersResult(
                successful=False, reason="rail_dyn parameters are fixed once the run starts; "
                                         "restart the node with new values"))
        self.bag_dir = node_values["record_bag"]
        self.pace = node_values["real_time_factor"]
        self.flow = node_values["flow"]
        self.match_wait_s = node_values["match_wait_s"]
        self.min_subscribers = int(node_values["min_subscribers"])
        workers = int(node_values["workers"])
        if workers > 1 and self.scenario.train is None:
            raise ScenarioError(f"workers: got {workers}; allowed: 1 for one truck (its run "
                                f"is one simulation; a train's groups run in parallel)")
        extra = {"workers": workers} if self.scenario.train is not None else {}
        if self.bag_dir:
            self.bag = BagWriter(self.bag_dir)  # refuses an existing directory, before set-up
        else:
            self.bag = None
        # publishers first: subscribers discover them during the set-up, and the run waits
        # for those in the graph to match (await_subscribers), so a detector started first
        # receives the run from its first sample
        self.sink = RclpySink(self, service_topics(self.scenario, self.get_namespace()).values())
        self.names = self.sink.published_names()
        self.service = service_for(self.scenario, namespace=self.get_namespace(),
                                   output_rate_hz=node_values["output_rate_hz"],
                                   source=self.get_fully_qualified_name(), **extra)
        self.gate = Gate(self, self.get_namespace(), self.service.every * self.scenario.dt_ns,
                         flow=self.flow, timeout_s=node_values["lockstep_timeout_s"])
        log = self.get_logger()
        log.info(f"{self.scenario.name}: V = {self.scenario.speed_kmh:g} km/h, "
                 f"dt = {self.scenario.dt:.4g} s, {len(self.service.topics)} topics, outputs "
                 f"every {self.service.every} steps, flow {self.flow}"
                 + (f", {self.pace:g} x real time" if self.pace else ""))
        renamed = {a: b for a, b in self.names.items() if a != b}
        if renamed:
            log.info("remapped: " + ", ".join(f"{a} -> {b}" for a, b in renamed.items()))
        from ..service.estimate import run_estimate
        log.info(run_estimate(self.scenario, node_values["output_rate_hz"]).line(
            record=self.bag is not None))
        log.info(f"recording to {self.bag_dir}" if self.bag else
                 "not recording (record_bag:=DIR records an MCAP bag)")
        self.fox = None
        if node_values["foxglove"]:  # the live view: our topics and the detector's verdicts
            from msg_adapters.foxglove_live import FoxgloveSink
            from msg_adapters.topics import impacts_topic
            verdicts = impacts_topic(self.get_namespace())
            self.fox = FoxgloveSink(node_values["foxglove"],
                                    wait_for_client_s=node_values["foxglove_wait_s"],
                                    extra_topics=(verdicts,), field="foxglove",
                                    say=lambda m: log.info(m))
            self.verdicts_done = False

            def relay(data: bytes) -> None:
                self.fox.relay(verdicts, data)
                if SUMMARY_NAME.encode() in data:  # the detector's end-of-run summary
                    self.verdicts_done = True
            self.create_subscription(msg_class(verdicts.type), verdicts.name, relay,
                                     to_rclpy(verdicts.qos), raw=True)

    def serve_verdicts(self, stop, timeout_s: float = FOXGLOVE_VERDICTS_WAIT_S) -> None:
        """After the run: relay the detector's verdicts to Foxglove until its run summary
        (a wheel's verdict comes once the zone is quiet, the last ones after the run's end),
        at most ``timeout_s``, then close the server."""
        t0 = time.monotonic()
        while (not self.verdicts_done and not stop() and rclpy.ok()
               and time.monotonic() - t0 < timeout_s):
            rclpy.spin_once(self, timeout_sec=0.05)
        self.fox.close()

    def await_subscribers(self, settle_s: float = 1.0) -> None:
        """Wait (up to ``match_wait_s``) until every subscriber the graph shows on a reliable
        output topic has matched its publisher and the graph has been still for ``settle_s``
        (a new participant learns the others within about that, also on a loaded machine):
        the modal set-up is 0.2 s with a cached basis, less than DDS discovery takes, and a
        volatile topic's samples published before matching are lost to that subscriber."""
        t0 = last_change = time.monotonic()
        seen = None
        pending: list = []
        while time.monotonic() - t0 < self.match_wait_s:
            counts, pending = [], []
            for name, pub in self.sink.pubs.items():
                if name == "/clock":  # best effort: nothing to wait for
                    continue
                graph = self.count_subscribers(name)
                counts.append(graph)
                if pub.get_subscription_count() < graph:
                    pending.append(name)
            if counts != seen:
                seen, last_change = counts, time.monotonic()
            matched = max((p.get_subscription_count() for n, p in self.sink.pubs.items()
                           if n != "/clock"), default=0)
            if (not pending and time.monotonic() - last_change >= settle_s
                    and matched >= self.min_subscribers and self.gate.announced()):
                break
            rclpy.spin_once(self, timeout_sec=0.02)  # consumers' hellos on simulator/ack
        if pending:
            self.get_logger().warning(f"starting with subscribers not yet matched on "
                                      f"{', '.join(pending)} (after {self.match_wait_s:g} s)")
        n = max((p.get_subscription_count() for p in self.sink.pubs.values()), default=0)
        ack = len(self.gate.consumers)
        self.get_logger().info(
            f"publishing ({n} subscribers matched" + (
                f"; in lock step with {ack}: the others get every sample only while they "
                f"keep up)" if self.flow == "lockstep" else
                "; flow drop: a subscriber slower than the run loses samples)"))


def main(args=None):
    # our own SIGINT/SIGTERM handling: stop at the next sample so that a recorded bag never
    # loses the chunk being written (rclpy's handler would raise wherever the signal lands)
    if not init_or_exit(args, "rail_dyn_simulator"):
        return 2
    stop = StopOnSignal()
    node = None
    try:
        node = make_node(SimulatorNode, "rail_dyn_simulator")
        if node is None:
            return 2
        sinks = [node.sink]
        if node.bag is not None:
            sinks.append(Renamed(node.bag, node.names))
        if node.fox is not None:  # kept open past the run: the verdicts come after it
            sinks.append(Renamed(_OpenAfter(node.fox), node.names))
        node.await_subscribers()
        node.gate.should_stop = stop

        spun = [0.0]

        def should_stop():  # polled after every sample
            now = time.monotonic()
            if now - spun[0] > 0.02:  # parameter services, graph events: 50 times a second
                spun[0] = now         # (a spin a sample cost more than the stepping)
                rclpy.spin_once(node, timeout_sec=0.0)
            return stop() or not rclpy.ok()
        try:
            summ = node.service.run(sinks, pace=node.pace, should_stop=should_stop,
                                    hold=node.gate.hold)
        except RailDynError as exc:  # diverged: the bag is closed, /diagnostics says why
            node.get_logger().error(str(exc))
            return 3
        log = node.get_logger()
        log.info(f"{'stopped' if summ.stopped_early else 'done'}: {summ.steps} steps, "
                 f"{summ.sim_time_s:.4f} s simulated, {summ.messages} messages, "
                 f"{summ.steps_per_second:,.0f} steps/s"
                 + (f", {node.gate.waited_s:.1f} s waiting for consumers in lock step"
                    if node.gate.waited_s >= 0.05 else ""))
        for line in node.gate.report(summ.steps * node.scenario.dt_ns):
            log.info(line)
        if node.bag is not None:
            log.info(f"bag: {node.bag_dir}")
        for pub in node.sink.pubs.values():  # reliable subscribers get the last samples
            pub.wait_for_all_acked(Duration(seconds=5.0))
        if node.fox is not None:
            node.serve_verdicts(stop)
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
