"""The simulator service core: steps a :class:`~rail_dyn.Simulation`, samples its outputs at
a rate in simulated time and turns them into ROS 2 messages (CDR bytes) for sinks.

Transport-agnostic: the rclpy node, the standalone runner (``rail-dyn run``) and the DDS
transport all drive this same loop, so they publish and record the same messages. A sink has
``open(topics)``, ``write(topic, data, stamp_ns)`` and ``close()``. This module may import
``msg_adapters``; the model modules never do.
"""

from __future__ import annotations

import math
import signal
import time
from dataclasses import dataclass
from typing import Callable, Optional, Sequence

import numpy as np

from msg_adapters import cdr
from msg_adapters import messages as mk
from msg_adapters.topics import (CRIBS, DIAGNOSTICS, SITE, SLEEPERS, STATUS, TRUTH_DEFECTS,
                                 WHEELS, Topic, resolve, simulator_topics)
from msg_adapters.typestore import serialize

from ..model.errors import ScenarioError, SimulationDiverged
from ..model.scenario import Scenario
from ..stepping.simulation import Simulation, as_block
from ..wayside.instrument import site_instruments
from .run_status import status_message

__all__ = ["SimulatorService", "RunSummary", "StopOnSignal", "sleeper_channel_names",
           "wheel_defects_message", "site_message",
           "service_topics", "SiteEncoders"]


class StopOnSignal:
    """SIGINT and SIGTERM ask a run to stop at the next sample (use as ``should_stop``): a
    signal raised as KeyboardInterrupt can land inside a bag writer while it writes a chunk,
    and that chunk is lost. A second signal stops at once (KeyboardInterrupt)."""

    def __init__(self, signals=(signal.SIGINT, signal.SIGTERM)):
        self.count = 0
        for sig in signals:  # SIGINT too: background jobs start with it ignored
            signal.signal(sig, self._handler)

    def _handler(self, signum, frame):
        self.count += 1
        if self.count > 1:
            raise KeyboardInterrupt

    def __call__(self) -> bool:
        return self.count > 0


def sleeper_channel_names(sensors) -> list[str]:
    """JointState names: one channel per instrumented sleeper and rail seat."""
    return [f"{s.name}/{side}" for s in sensors for side in ("left", "right")]


def service_topics(scenario: Scenario, namespace: str = "rail_dyn") -> dict[str, Topic]:
    """The topics a service of ``scenario`` publishes (cheap: no simulation set-up), so that a
    node can create its publishers, and subscribers discover them, before the set-up."""
    by_kind = {k: [s for s in scenario.sensors if s.kind == k]
               for k in ("rail", "sleeper", "crib")}
    return simulator_topics(namespace, [s.name for s in by_kind["rail"]], by_kind["sleeper"],
                            by_kind["crib"], train=scenario.train is not None)


def wheel_defects_message(scenario: Scenario, stamp_ns: int,
                          static_loads_n: Optional[Sequence[float]] = None) -> bytes:
    """``wayside/truth/wheel_defects``: a status a wheel (named as the scoring names it,
    ``evaluation.wheels``) with its defects' kind, size, depth, shape and place on the tread,
    and for one truck the times its contact point is in the measuring zone."""
    from ..evaluation.truth import defects_to_values
    from ..evaluation.wheels import scenario_wheels, windows_to_text
    statuses = []
    for i, w in enumerate(scenario_wheels(scenario)):
        values = {"axle": w.axle, "side": w.side}
        if static_loads_n is not None:
            values["nominal_n"] = f"{float(static_loads_n[i]):.9g}"
        if w.car is not None:
            values["car"] = w.car
        if math.isfinite(w.zone_enter_s):
            values.update(zone_enter_s=f"{w.zone_enter_s:.9f}",
                          zone_leave_s=f"{w.zone_leave_s:.9f}")
        values.update(defects_to_values(w.defects))
        if not math.isnan(w.coverage):  # what the site can see of this wheel
            values["coverage"] = f"{w.coverage:.6f}"
        if w.circuit_windows_s:
            values["circuit_windows_s"] = windows_to_text(w.circuit_windows_s)
        for i, where in enumerate(w.struck_in):
            if where is not None:
                values[f"defect_{i}.struck_in"] = where
        statuses.append({"level": "OK", "name": w.key, "hardware_id": "rail_dyn_truth",
                         "message": f"{len(w.defects)} defects", "values": values})
    return serialize("diagnostic_msgs/msg/DiagnosticArray",
                     mk.diagnostic_array(stamp_ns, statuses))


def site_message(scenario: Scenario, stamp_ns: int, every: int) -> bytes:
    """``wayside/site``: the site's layout (``model.site``), a status a sensor and one for
    the site (sleeper spacing, rail mass per metre, the sample rate: one output every
    ``every`` steps)."""
    from ..model.site import site_layout
    rate = 1.0 / (every * scenario.dt)
    statuses = [{"level": "OK", "name": name, "hardware_id": "rail_dyn_site",
                 "message": values.get("kind", "site"), "values": values}
                for name, values in site_layout(scenario, rate).as_values()]
    return serialize("diagnostic_msgs/msg/DiagnosticArray",
                     mk.diagnostic_array(stamp_ns, statuses))


class SiteEncoders:
    """The wayside sensors' messages of a block of samples: an IMU a rail or crib
    accelerometer, the sleepers' and the cribs' JointStates (shared by the one-truck service
    and the train's, ``train_service.py``)."""

    def __init__(self, scenario: Scenario, topics: dict):
        self.topics = topics
        self.rail_sensors = [s for s in scenario.sensors if s.kind == "rail"]
        self.sleeper_sensors = [s for s in scenario.sensors if s.kind == "sleeper"]
        self.crib_sensors = [s for s in scenario.sensors if s.kind == "crib"]
        self.imus = [(s, topics[f"wayside/{s.name}/imu/data_raw"], cdr.imu_accel(s.name))
                     for s in self.rail_sensors + self.crib_sensors]
        self.sleepers = cdr.joint_state("track", sleeper_channel_names(self.sleeper_sensors))
        self.cribs = cdr.joint_state("track", [s.name for s in self.crib_sensors], False,
                                     False)

    def messages(self, block: dict, ns: np.ndarray) -> list:
        """(topic, S messages, which samples carry one: None for all) per sensor topic."""
        out = []
        for s, topic, e in self.imus:
            acc = block[f"sensor.{s.name}.acceleration"]
            have = ~np.isnan(acc)  # no reading while the sensor is outside the window
            out.append((topic, e.many(ns, -acc), None if have.all() else have))  # z up
        if self.sleeper_sensors:
            # z up: displacement and velocity negated, force compression positive
            pos = np.concatenate([-block[f"sensor.{s.name}.displacement"]
                                  for s in self.sleeper_sensors], 1)
            vel = np.concatenate([-block[f"sensor.{s.name}.velocity"]
                                  for s in self.sleeper_sensors], 1)
            eff = np.concatenate([block[f"sensor.{s.name}.force"]
                                  for s in self.sleeper_sensors], 1)
            out.append((self.topics[SLEEPERS], self.sleepers.many(ns, pos, vel, eff), None))
        if self.crib_sensors:  # effort: load on the rail between the crib's gauges, N
            eff = np.stack([block[f"sensor.{s.name}.force"] for s in self.crib_sensors], 1)
            out.append((self.topics[CRIBS], self.cribs.many(ns, None, None, eff), None))
        return out


@dataclass
class RunSummary:
    steps: int
    sim_time_s: float
    wall_s: float
    messages: int
    peak_contact_force_n: list
    stopped_early: bool

    @property
    def steps_per_second(self) -> float:
        return self.steps / self.wall_s if self.wall_s > 0 else math.inf


class SimulatorService:
    """Owns a Simulation and the topic table; ``run`` is the publishing loop.

    Args:
        scenario: the validated scenario.
        namespace: topic namespace (relative names resolve under it), default ``rail_dyn``.
        output_rate_hz: sample rate in simulated time (>= this rate: every floor(1/(rate dt))
            steps); default 10 kHz, what a wayside detector needs.
        diagnostics_period_s: simulated time between diagnostics messages.
        wall_clock_diagnostics: put ``steps_per_second`` and ``real_time_factor`` (wall-clock
            measures) in the ``/diagnostics`` values. On for a live node (monitoring); off for a
            bag that identical inputs reproduce byte for byte (``rail-dyn run``'s default).
        source: the run status's ``hardware_id``, the simulator's fully qualified name
            (default ``<namespace>/rail_dyn_simulator``, the node's name there).
    """

    def __init__(self, scenario: Scenario, *, namespace: str = "rail_dyn",
                 output_rate_hz: float = 10_000.0, diagnostics_period_s: float = 0.01,
                 wall_clock_diagnostics: bool = True, source: Optional[str] = None):
        if not (output_rate_hz > 0 and math.isfinite(output_rate_hz)):
            raise ScenarioError(f"output_rate_hz: got {output_rate_hz!r}; allowed: > 0")
        if not (diagnostics_period_s > 0 and math.isfinite(diagnostics_period_s)):
            raise ScenarioError(f"diagnostics_period_s: got {diagnostics_period_s!r}; "
                                f"allowed: > 0")
        if output_rate_hz * scenario.dt > 1.0 + 1e-9:
            raise ScenarioError(f"output_rate_hz: got {output_rate_hz:g}; allowed: <= 1/dt_s = "
                                f"{1 / scenario.dt:,.0f} Hz (one sample a step at most)")
        self.scenario = scenario
        self.wall_clock_diagnostics = bool(wall_clock_diagnostics)
        self.rail_sensors = [s for s in scenario.sensors if s.kind == "rail"]
        self.sleeper_sensors = [s for s in scenario.sensors if s.kind == "sleeper"]
        self.crib_sensors = [s for s in scenario.sensors if s.kind == "crib"]
        self.topics = service_topics(scenario, namespace)
        self.source = source or resolve(namespace, "rail_dyn_simulator")
        self.sim = Simulation(scenario)
        self.every = max(1, math.floor(1.0 / (output_rate_hz * self.sim.dt)))
        self.instruments = site_instruments(scenario, self.every)
        #: steps between recorded samples: the outputs', or faster for the instruments' filter
        self.record_every = (self.instruments.record_every if self.instruments is not None
                             else self.every)
        self.diag_every = max(1, round(diagnostics_period_s / (self.every * self.sim.dt)))
        self.sleeper_names = sleeper_channel_names(self.sleeper_sensors)
        self._encoders = {
            "wheels": [(self.topics[f"wheels/{w}/contact_force"], cdr.wrench_stamped(
                f"{w}_contact")) for w in WHEELS]}
        self._site = SiteEncoders(scenario, self.topics)
        self._t0 = time.monotonic()

    @property
    def dt_ns(self) -> int:
        return self.scenario.dt_ns

    def stamp_ns(self) -> int:
        """Simulated time of the current step, exact: step counter x dt (ns)."""
        return self.sim.step_index * self.dt_ns

    def _measured(self, block: dict) -> dict:
        """The block through the instrument chain (its acquisition samples), where enabled."""
        return block if self.instruments is None else self.instruments.measure(block)

    def block_messages(self, block: dict) -> list[tuple[Topic, list, Optional[np.ndarray]]]:
        """The messages of a block of output samples (``Simulation.record`` arrays), per
        topic: (topic, S CDR messages, which samples carry one: None for all), encoded in
        bulk, in the order a sample's messages are published."""
        steps = np.asarray(block["step"], dtype=np.int64)
        if not steps.size:  # (a block of fast samples before the next acquisition sample)
            return []
        ns = steps * self.dt_ns
        enc = self._encoders
        out = [(self.topics["/clock"], [cdr.clock(int(x)) for x in ns], None)]
        force = block["contact_force"]
        for i, (topic, e) in enumerate(enc["wheels"]):
            out.append((topic, e.many(ns, force[:, i]), None))
        return out + self._site.messages(block, ns)

    def sample_messages(self, sample: dict) -> list[tuple[Topic, bytes]]:
        """The messages of one output sample (``Simulation.sample``), in publishing order."""
        block = as_block(sample)
        return [(topic, data[0]) for topic, data, have in self.block_messages(block)
                if have is None or have[0]]

    def status_writes(self, stamp_ns: Optional[int] = None, state: str = "stepping",
                      error: Optional[str] = None, samples: Optional[int] = None) -> list:
        """The run's status at the sample of ``stamp_ns`` (default: the current step), as
        (topic, bytes) for ``/diagnostics`` and the namespaced status topic."""
        wall = max(1e-9, time.monotonic() - self._t0)
        stamp_ns = self.stamp_ns() if stamp_ns is None else stamp_ns
        steps = stamp_ns // self.dt_ns
        t = steps * self.sim.dt
        values = {"sim_time_s": f"{t:.9f}", "dt_s": f"{self.sim.dt:.3e}", "steps": steps}
        if self.wall_clock_diagnostics:
            values.update(steps_per_second=f"{steps / wall:.1f}",
                          real_time_factor=f"{t / wall:.4g}")
        values["speed_kmh"] = f"{self.scenario.speed_kmh:g}"
        values["scenario"] = self.scenario.name
        if samples is not None:  # at the end: what a listener should have had, per topic
            values["samples_published"] = samples
        data = status_message(stamp_ns, source=self.source, state=state, values=values,
                              error=error)
        return [(self.topics[DIAGNOSTICS], data), (self.topics[STATUS], data)]

    def run(self, sinks: Sequence, *, distance: Optional[float] = None, pace: float = 0.0,
            progress: Optional[Callable[[float], None]] = None,
            should_stop: Callable[[], bool] = lambda: False,
            hold: Optional[Callable[[int], None]] = None) -> RunSummary:
        """Step to ``distance`` (default: the scenario's), publishing every output sample to
        every sink. ``pace`` > 0 holds simulated time to ``pace`` x wall time (1.0 = real
        time); 0 runs as fast as possible. ``hold(stamp_ns)``, after each published sample,
        may wait (flow control: the node's lock step with its consumers). ``should_stop`` is
        polled after each published sample; the run ends there (the kernel records ahead, in
        blocks of up to 256 samples, and what it ran beyond the last published sample is
        dropped)."""
        if pace < 0 or not math.isfinite(pace):
            raise ScenarioError(f"pace: got {pace!r}; allowed: >= 0 (0: as fast as possible)")
        sim = self.sim
        for s in sinks:
            s.open(list(self.topics.values()))
        n_total = int(round((distance or self.scenario.distance_m) / self.scenario.speed
                            / sim.dt))
        # compiled before the clock starts (DDS discovery goes on meanwhile): the first
        # sample is then not followed by a compile's pause, and a paced run keeps its pace
        sim.warm_up(self.record_every, ("sensors",))
        self._t0 = t0 = time.monotonic()
        count = 0
        k = 0
        stopped = False
        n_samples = n_total // self.every + 1
        tick = max(1, n_samples // 100)
        # samples a kernel call: long calls; short ones when paced, so that publishing keeps
        # to the pace within about a millisecond of simulated time
        piece = self.every * (max(1, int(1e-3 / (self.every * sim.dt))) if pace > 0 else 256)
        block = self._measured(as_block(sim.sample()))
        last = sim.step_index
        try:
            first_ns = int(block["step"][0]) * self.dt_ns if len(block["step"]) else 0
            data = wheel_defects_message(self.scenario, first_ns, sim.system.static_loads)
            site = site_message(self.scenario, first_ns, self.every)
            for s in sinks:
                s.write(self.topics[TRUTH_DEFECTS], data, first_ns)
                s.write(self.topics[SITE], site, first_ns)
            count += 2
            while True:
                ns_all = np.asarray(block["step"], dtype=np.int64) * self.dt_ns
                per_topic = self.block_messages(block)
                for i in range(ns_all.size):
                    ns = int(ns_all[i])
                    for topic, data, have in per_topic:
                        if have is None or have[i]:
                            for s in sinks:
                                s.write(topic, data[i], ns)
                            count += 1
                    if k % self.diag_every == 0:
                        for topic, data in self.status_writes(ns):
                            for s in sinks:
                                s.write(topic, data, ns)
                            count += 1
                    last = int(block["step"][i])
                    if progress is not None and k % tick == 0:
                        progress(min(1.0, last / max(1, n_total)))
                    k += 1
                    if hold is not None:
                        hold(ns)
                    if should_stop():  # after this sample (the kernel may have run ahead)
                        stopped = True
                        break
                left = n_total - sim.step_index
                if stopped or left <= 0:
                    break
                n = min(piece, left)
                if n % self.every and n > self.every:
                    n -= n % self.every  # the last sample at the end of the run
                if n >= self.every:
                    block = sim.record(n, self.record_every, ("sensors",))
                else:
                    sim.step(n)
                    block = {}
                if not block or int(block["step"][-1]) != sim.step_index:
                    block = _with_sample(block, sim.sample())
                block = self._measured(block)
                if pace > 0:
                    ahead = sim.t / pace - (time.monotonic() - t0)
                    if ahead > 0:
                        time.sleep(ahead)
            # an end-of-run status (also when interrupted), so live listeners know that the
            # run is over and how many samples it published
            end_ns = int(last) * self.dt_ns
            for topic, data in self.status_writes(end_ns, "stopped" if stopped else "finished",
                                                  samples=k):
                for s in sinks:
                    s.write(topic, data, end_ns)
                count += 1
        except SimulationDiverged as exc:  # the last good sample published: say why it ends
            for topic, data in self.status_writes(int(last) * self.dt_ns, error=str(exc),
                                                  samples=k):
                for s in sinks:
                    s.write(topic, data, int(last) * self.dt_ns)
            raise
        finally:
            for s in sinks:
                s.close()
        if progress is not None and not stopped:
            progress(1.0)
        return RunSummary(steps=last, sim_time_s=last * sim.dt,
                          wall_s=time.monotonic() - t0, messages=count,
                          peak_contact_force_n=[float(x) for x in sim.peak_force],
                          stopped_early=stopped)


def _with_sample(block: dict, sample: dict) -> dict:
    """``block`` with one more sample (a ``Simulation.sample`` dict) appended."""
    one = as_block(sample)
    if not block:
        return one
    return {k: np.concatenate([v, one[k]]) for k, v in block.items() if k in one}
