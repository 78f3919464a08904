"""``rail-dyn wayside``: the node service as its users meet it, without ``ros2 launch`` (no
wheels exist for launch here). The equivalent of ``launch/wayside_demo.launch.py``: the rclpy
impact detector node and simulator node as separate processes in one namespace (detector first,
on sim time), the simulator recording an MCAP bag; this process subscribes to
``wayside/impacts`` and prints each wheel passage as it is published, then scores the bag
offline (``rail-dyn detect``) and checks that the live report equals it."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import rclpy
import yaml
from rclpy.node import Node
from rclpy.signals import SignalHandlerOptions

from msg_adapters.qos import reliable
from msg_adapters.topics import IMPACTS, STATUS, impacts_topic, resolve

from ..model.errors import RailDynError
from ..model.scenario import load_scenario
from ..service.sim_service import StopOnSignal
from .detector_node import SUMMARY_NAME
from .param_table import NODE_PARAMS, scenario_params
from .qos_map import msg_class, to_rclpy

__all__ = ["run_wayside", "simulator_params_file"]


def simulator_params_file(scenario_name: str, overrides: dict, path: Path, *,
                          record_bag: str = "", pace: float = 0.0,
                          output_rate_hz: float = 10_000.0, foxglove: str = "",
                          foxglove_wait_s: float = 0.0) -> Path:
    """A ROS params file for the simulator node (any namespace: ``/**``), each override typed
    as its parameter (``120`` for a double becomes 120.0; defects/sensors YAML strings)."""
    base = load_scenario(scenario_name)
    load_scenario(scenario_name, overrides)  # refuse bad values here, with the field's name
    specs = {p.name: p for p in scenario_params(base) + list(NODE_PARAMS)}
    params = {"scenario": scenario_name, "record_bag": record_bag,
              "real_time_factor": float(pace),
              "output_rate_hz": float(output_rate_hz)}
    if foxglove:
        params.update(foxglove=foxglove, foxglove_wait_s=float(foxglove_wait_s))
    for key, value in overrides.items():
        spec = specs.get(key)
        if spec is None:
            raise RailDynError(f"--set {key}: not a simulator parameter (indexed keys such as "
                               f"defects.0.length_m: give the whole defects list)")
        if spec.type == "double":
            value = float(value)
        elif spec.type == "string" and key in ("defects", "sensors"):
            value = yaml.safe_dump(value, default_flow_style=True).strip()
        params[key] = value
    path.write_text(yaml.safe_dump({"/**": {"rail_dyn_simulator": {"ros__parameters": params}}},
                                   sort_keys=False))
    return path


def _ros_args(namespace: str, *extra: str) -> list[str]:
    return ["--ros-args", "-r", f"__ns:={namespace}", *extra]


def run_wayside(scenario: str, overrides: dict, *, namespace: str = "/rail_dyn",
                out: str | None = None, pace: float = 0.0, rate_hz: float = 10_000.0,
                plots: str | None = None, foxglove: str = "", foxglove_wait_s: float = 0.0,
                say=print) -> int:
    """Returns the exit status: 0 when the live report equals the offline one."""
    from ..wayside.impact_detector import DetectorParams
    from ..service.detect_replay import replay, score_bag, unscored
    namespace = "/" + namespace.strip("/")
    if out is not None and Path(out).exists():
        raise RailDynError(f"--out {out}: exists; choose a new bag directory")
    tmp = Path(tempfile.mkdtemp(prefix="rail_dyn_wayside_"))
    bag = Path(out) if out else tmp / "bag"
    pfile = simulator_params_file(scenario, overrides, tmp / "simulator.params.yaml",
                                  record_bag=str(bag), pace=pace, output_rate_hz=rate_hz,
                                  foxglove=foxglove, foxglove_wait_s=foxglove_wait_s)
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    stop = StopOnSignal()
    node = Node("wayside_monitor", namespace=namespace)
    live: list[dict] = []
    summary: list[dict] = []

    def on_impacts(msg):
        for st in msg.status:
            values = {kv.key: kv.value for kv in st.values}
            if st.name == SUMMARY_NAME:
                summary.append(values)
                say(f"  {resolve(namespace, IMPACTS)}: {st.message}")
            else:
                live.append(values)
                say(f"  {resolve(namespace, IMPACTS)}: {values['wheel_id']} {values['side']} "
                    f"{('OK', 'WARN', 'ERROR', 'STALE')[st.level[0]]}, peak "
                    f"{values['peak_kn']} kN, ratio {values['impact_ratio']}")

    node.create_subscription(msg_class("diagnostic_msgs/msg/DiagnosticArray"), IMPACTS,
                             on_impacts, to_rclpy(impacts_topic("").qos))
    shown = {"at": None, "values": {}}

    def on_status(msg):  # progress, every 5 s of wall time
        for st in msg.status:
            shown["values"] = {kv.key: kv.value for kv in st.values}
        if shown["at"] is None:  # from the run's first status on
            shown["at"] = time.monotonic()
        elif time.monotonic() - shown["at"] > 5.0:
            shown["at"] = time.monotonic()
            v = shown["values"]
            say(f"  simulating: {float(v.get('sim_time_s', 0)):.3f} s of simulated time"
                + (f", {v['wheels_passed']} wheels passed" if "wheels_passed" in v else ""))

    node.create_subscription(msg_class("diagnostic_msgs/msg/DiagnosticArray"), STATUS,
                             on_status, to_rclpy(reliable(10)))
    py = [sys.executable, "-m"]
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    procs = []
    try:
        det = subprocess.Popen(py + ["rail_dyn.ros.detector_node"] + _ros_args(
            namespace, "-p", "use_sim_time:=true"), env=env)
        procs.append(det)
        say(f"  started impact_detector (pid {det.pid}) in {namespace}, waiting for its "
            f"subscription to {resolve(namespace, 'wayside/cribs')} ...")
        t0 = time.monotonic()
        while node.count_subscribers(resolve(namespace, "wayside/cribs")) < 1:
            rclpy.spin_once(node, timeout_sec=0.1)
            if det.poll() is not None:
                raise RailDynError(f"the impact detector exited ({det.returncode}) at start")
            if time.monotonic() - t0 > 60:
                raise RailDynError("the impact detector did not subscribe within 60 s")
        # the simulator, a new participant, waits until as many subscribers as this node
        # sees on the cribs (the detector, and any other listener started before) have
        # matched one of its topics: with 1, another listener seen first let a loaded
        # machine start the run before it had matched the detector
        n = node.count_subscribers(resolve(namespace, "wayside/cribs"))
        sim = subprocess.Popen(py + ["rail_dyn.ros.simulator_node"] + _ros_args(
            namespace, "--params-file", str(pfile), "-p", f"min_subscribers:={n}"), env=env)
        procs.append(sim)
        say(f"  started rail_dyn_simulator (pid {sim.pid}), recording {bag}")
        while sim.poll() is None and not stop():
            rclpy.spin_once(node, timeout_sec=0.1)
        if stop():
            say("  interrupted: stopping the nodes")
            return 130
        if sim.returncode != 0:
            say(f"  the simulator exited with {sim.returncode}")
            return sim.returncode
        # the detector's summary follows the run's last samples: in lock step it is at most
        # 0.1 s of simulated time behind; wait while it runs (a loaded machine is slow)
        said = time.monotonic()
        while not summary and det.poll() is None and not stop():
            rclpy.spin_once(node, timeout_sec=0.1)
            if time.monotonic() - said > 10:
                said = time.monotonic()
                say("  waiting for the detector's run summary ...")
        if not summary:
            say(f"  the detector exited ({det.returncode}) without a run summary"
                if det.poll() is not None else "  interrupted before the detector's summary")
    finally:
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
        node.destroy_node()
        if rclpy.ok():
            rclpy.shutdown()
    passages, det_core = replay(bag)
    rows = score_bag(bag, passages) or unscored(passages)
    say(f"scored report (the detector offline on {bag}, against the simulator's truth):")
    say(f"  {'wheel':13s} {'side':5s} {'level':6s} {'peak kN':>8s} {'true peak':>10s} "
        f"{'load':>5s} {'condition':11s} defects")

    def kn(v):
        return f"{'-':>8s}" if v is None else f"{v:8.1f}"
    for r in rows:
        say(f"  {r.get('key') or '(no wheel)':13s} {r['side']:5s} {r['level']:6s} "
            f"{kn(r.get('peak_kn'))} {kn(r.get('true_peak_kn')):>10s} "
            f"{r.get('true_load_level', ''):>5s} {r.get('true_condition', ''):11s} "
            f"{r.get('defects', '')}".rstrip())
    if plots:
        from msg_adapters.replay import contact_forces

        from ..service.plots import plot_wayside
        Path(plots).mkdir(parents=True, exist_ok=True)
        tt, truth = contact_forces(bag)
        p = plot_wayside(det_core.t, det_core.loads, det_core.names,
                         passages, tt, truth, Path(plots) / "wayside_detector.png",
                         DetectorParams().warn_n)
        say(f"  wrote {p}")
    offline = [w.as_status()["values"] for w in passages]
    key = (lambda v: (v["wheel_id"], v["side"]))
    # a train's live statuses also name the wheel as the AEI reader gives it (wheel_key)
    bare = [{k: v for k, v in x.items() if k != "wheel_key"} for x in live]
    same = sorted(bare, key=key) == sorted(offline, key=key)
    say(f"live report {'equals' if same else 'DIFFERS FROM'} the offline report "
        f"({len(live)} live, {len(offline)} offline wheel passages)")
    return 0 if same else 1
