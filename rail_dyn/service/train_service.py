"""The simulator service for a whole train: the passage's samples
(``passage.py``) as the same wayside messages as the one-truck service, plus the truth and
the AEI reader's messages, to the same sinks (bag, DDS, rclpy publishers).

Topics (``msg_adapters.topics``): /clock, the wayside sensors as for one truck, and instead of
a contact-force topic a wheel (their count would grow with the train):
``wayside/truth/contact_forces`` (JointState a sample: the wheels simulated then, named
``car/axle/side``, effort = contact force N, position = the wheel's chainage m),
``wayside/truth/wheels`` (DiagnosticArray, a status a wheel: its true peak over the crib
zone, nominal, ratio, the AAR/FRA level that peak deserves; published when its group has
passed), ``wayside/aei`` (DiagnosticArray: train start, each car as its leading axle reaches
the site with its type, load and axle count, train end: what an AEI tag reader gives), and
/diagnostics. This module may import ``msg_adapters``; the model never does.
"""

from __future__ import annotations

import math
import time
from typing import Callable, Optional, Sequence

import numpy as np

from msg_adapters import cdr
from msg_adapters import messages as mk
from msg_adapters.topics import (AEI, DIAGNOSTICS, SITE, STATUS, TRUTH_DEFECTS, TRUTH_FORCES,
                                 TRUTH_WHEELS, resolve)
from msg_adapters.typestore import serialize

from ..model.errors import ScenarioError
from ..model.passage_plan import wheel_key
from ..stepping.passage import Passage, plan_passage
from ..model.scenario import Scenario
from ..wayside.instrument import site_instruments
from .run_status import status_message
from .sim_service import (RunSummary, SiteEncoders, service_topics, site_message,
                          wheel_defects_message)

__all__ = ["TrainService", "service_for"]


def service_for(scenario: Scenario, **kwargs):
    """The service of a scenario: its train's (:class:`TrainService`) or its one truck's
    (``SimulatorService``); the keyword arguments are theirs."""
    if scenario.train is not None:
        return TrainService(scenario, **kwargs)
    from .sim_service import SimulatorService
    return SimulatorService(scenario, **kwargs)


class TrainService:
    """A train's passage published to sinks; the arguments as ``SimulatorService``'s."""

    def __init__(self, scenario: Scenario, *, namespace: str = "rail_dyn",
                 output_rate_hz: float = 10_000.0, diagnostics_period_s: float = 0.01,
                 wall_clock_diagnostics: bool = True, encoders: bool = True,
                 source: Optional[str] = None, workers: int = 1):
        """``encoders``: False for a passage read in memory (campaigns): no topics, no
        message encoders (``run`` then cannot publish). ``workers``: processes that run the
        groups of trucks (``stepping/parallel_groups.py``; the same messages to the bit)."""
        if scenario.train is None:
            raise ScenarioError("train: got null; TrainService runs a scenario with a train")
        if not (output_rate_hz > 0 and math.isfinite(output_rate_hz)):
            raise ScenarioError(f"output_rate_hz: got {output_rate_hz!r}; allowed: > 0")
        if output_rate_hz * scenario.dt > 1.0 + 1e-9:
            raise ScenarioError(f"output_rate_hz: got {output_rate_hz:g}; allowed: <= 1/dt_s = "
                                f"{1 / scenario.dt:,.0f} Hz (one sample a step at most)")
        if not (diagnostics_period_s > 0 and math.isfinite(diagnostics_period_s)):
            raise ScenarioError(f"diagnostics_period_s: got {diagnostics_period_s!r}; "
                                f"allowed: > 0")
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ScenarioError(f"workers: got {workers!r}; allowed: an integer >= 1")
        self.workers = workers
        self.scenario = scenario
        self.train = scenario.load_train()
        self.every = max(1, math.floor(1.0 / (output_rate_hz * scenario.dt)))
        self.instruments = site_instruments(scenario, self.every)
        #: the passage's samples: the outputs', or faster for the instruments' filter
        self.record_every = (self.instruments.record_every if self.instruments is not None
                             else self.every)
        self.passage: Passage = plan_passage(scenario, self.train, self.record_every)
        self.topics = service_topics(scenario, namespace) if encoders else {}
        self.source = source or resolve(namespace, "rail_dyn_simulator")
        self.diag_every = max(1, round(diagnostics_period_s / (self.every * scenario.dt)))
        self.wall_clock_diagnostics = bool(wall_clock_diagnostics)
        self._site = SiteEncoders(scenario, self.topics) if encoders else None
        self._truth_enc: dict = {}
        self.truths: list = []
        self.peak_n = 0.0
        self._t0 = time.monotonic()

    @property
    def dt_ns(self) -> int:
        return self.scenario.dt_ns

    # ---- messages
    def aei_events(self) -> list[tuple[int, dict]]:
        """(stamp ns, status) of the AEI reader: train start, each car's leading axle at the
        site's first sensor, train end (the last axle past the last)."""
        p, sc, tr = self.passage, self.scenario, self.train
        v = sc.speed
        first_axle = p.groups[0].trucks[0]
        x_axle0 = first_axle.centre_m + first_axle.vehicle.truck_wheelbase_m / 2

        def stamp(travel):
            return max(p.first_step, int(round(travel / v / sc.dt))) * self.dt_ns

        out = []
        x_site0, x_site1 = p.site
        t_start = x_site0 - sc.vehicle_start_m
        out.append((stamp(t_start), {"event": "train_start", "train": tr.name,
                                     "cars": tr.n_cars, "axles": 4 * tr.n_cars,
                                     "speed_kmh": f"{sc.speed_kmh:g}"}))
        for i, car in enumerate(tr.cars, start=1):
            trucks = [t for g in p.groups for t in g.trucks if t.car == i]
            lead = trucks[0].centre_m + trucks[0].vehicle.truck_wheelbase_m / 2 - x_axle0
            out.append((stamp(x_site0 - (sc.vehicle_start_m + lead)),
                        {"event": "car", "car": i, "type": car.type,
                         "load": car.load if car.mass_kg is None else f"{car.mass_kg:g} kg",
                         "axles": 4}))
        last = p.groups[-1]
        x_last = sc.vehicle_start_m + last.lead_m - last.span_m
        out.append((stamp(x_site1 - x_last), {"event": "train_end", "train": tr.name,
                                              "cars": tr.n_cars}))
        return sorted(out, key=lambda e: e[0])

    def _aei_message(self, stamp_ns: int, values: dict) -> bytes:
        name = {"train_start": "train start", "train_end": "train end"}.get(
            values["event"], f"car {values.get('car')}")
        status = {"level": "OK", "name": f"rail_dyn: aei {name}", "message": values["event"],
                  "hardware_id": "aei_reader",
                  "values": {k: str(v) for k, v in values.items()}}
        return serialize("diagnostic_msgs/msg/DiagnosticArray",
                         mk.diagnostic_array(stamp_ns, [status]))

    def truth_message(self, stamp_ns: int, truths: list) -> bytes:
        from ..evaluation.truth import ScoringParams, load_level
        statuses = []
        for w in truths:
            statuses.append({
                "level": load_level(w.peak_n, ScoringParams()), "name": w.key,
                "message": f"true peak {w.peak_n / 1e3:.1f} kN, nominal {w.nominal_n / 1e3:.1f}"
                           f" kN",
                "hardware_id": "rail_dyn_truth",
                "values": {"car": w.car, "axle": w.axle, "side": w.side,
                           "car_type": w.car_type, "load": w.load,
                           "true_peak_n": f"{w.peak_n:.6g}", "nominal_n": f"{w.nominal_n:.6g}",
                           "ratio": f"{w.ratio:.4f}", "peak_time_s": f"{w.peak_time_s:.6f}",
                           "enter_s": f"{w.enter_s:.6f}", "leave_s": f"{w.leave_s:.6f}",
                           "circuit_peak_n": f"{w.circuit_peak_n:.9g}"}})
        return serialize("diagnostic_msgs/msg/DiagnosticArray",
                         mk.diagnostic_array(stamp_ns, statuses))

    def _truth_encoder(self, names: tuple):
        enc = self._truth_enc.get(names)
        if enc is None:
            if len(self._truth_enc) > 8:
                self._truth_enc.clear()
            enc = self._truth_enc[names] = cdr.joint_state("track", list(names), True, False)
        return enc

    def measured(self, block: dict) -> dict:
        """The block through the instrument chain (its acquisition samples), where enabled;
        its truth forces kept at those samples (they stay clean)."""
        if self.instruments is None:
            return block
        keep = np.asarray(block["step"]) % self.every == 0
        pos = np.cumsum(keep) - 1
        truth = [(g, pos[idx[keep[idx]]], f[keep[idx]]) for g, idx, f in block["truth"]]
        out = self.instruments.measure({k: v for k, v in block.items() if k != "truth"})
        out["truth"] = [t for t in truth if t[1].size]
        return out

    def _truth_forces(self, block: dict, ns: np.ndarray) -> list:
        """One JointState a sample: the wheels simulated at it (one or two groups), encoded
        in runs of samples with the same groups."""
        S = ns.size
        groups = self.passage.groups
        parts: dict = {}
        for g, idx, f in block["truth"]:  # a group's samples come in several pieces
            parts.setdefault(g, []).append((idx, f))
        force = {g: (np.concatenate([p[0] for p in v]), np.concatenate([p[1] for p in v]))
                 for g, v in parts.items()}
        present = [[] for _ in range(S)]
        for g in sorted(force):
            for i in force[g][0]:
                present[int(i)].append(g)
        x0, v = self.scenario.vehicle_start_m, self.scenario.speed
        out: list = [None] * S
        i = 0
        while i < S:
            key = tuple(present[i])
            j = i
            while j < S and tuple(present[j]) == key:
                j += 1
            names, eff, pos = [], [], []
            t = ns[i:j] * 1e-9
            for g in key:
                grp = groups[g]
                idx, f = force[g]
                sel = (idx >= i) & (idx < j)
                eff.append(f[sel])
                pos.append(x0 + grp.lead_m + v * t[:, None]
                           + np.asarray(grp.wheel_offsets_m())[None, :])
                names += [wheel_key(*w) for w in grp.wheels]
            if key:
                enc = self._truth_encoder(tuple(names))
                out[i:j] = enc.many(ns[i:j], np.concatenate(pos, 1), None,
                                    np.concatenate(eff, 1))
            else:
                out[i:j] = [self._truth_encoder(())(int(x)) for x in ns[i:j]]
            i = j
        return out

    def status_message(self, stamp_ns: int, state: str = "stepping",
                       error: Optional[str] = None, samples: Optional[int] = None) -> bytes:
        """The run's status (``run_status``), for ``/diagnostics`` and the status topic."""
        wall = max(1e-9, time.monotonic() - self._t0)
        steps = stamp_ns // self.dt_ns
        t = steps * self.scenario.dt
        values = {"sim_time_s": f"{t:.9f}", "dt_s": f"{self.scenario.dt:.3e}", "steps": steps,
                  "train": self.train.name, "cars": self.train.n_cars,
                  "wheels_passed": len(self.truths)}
        if self.wall_clock_diagnostics:
            values.update(real_time_factor=f"{t / wall:.4g}")
        values["speed_kmh"] = f"{self.scenario.speed_kmh:g}"
        values["scenario"] = self.scenario.name
        if samples is not None:
            values["samples_published"] = samples
        return status_message(stamp_ns, source=self.source, state=state, values=values,
                              error=error)

    # ---- the loop
    def run(self, sinks: Sequence, *, progress: Optional[Callable[[float], None]] = None,
            should_stop: Callable[[], bool] = lambda: False, pace: float = 0.0,
            hold: Optional[Callable[[int], None]] = None) -> RunSummary:
        """Run the passage, writing every message to every sink in stamp order (a group's
        truth when it has passed, stamped with the last sample out); ``hold`` as
        ``SimulatorService.run``'s."""
        if pace < 0 or not math.isfinite(pace):
            raise ScenarioError(f"pace: got {pace!r}; allowed: >= 0 (0: as fast as possible)")
        for s in sinks:
            s.open(list(self.topics.values()))
        T = self.topics
        aei = self.aei_events()
        ai = 0
        count = 0
        k = 0
        last_ns = self.passage.first_step * self.dt_ns
        stopped = False
        self._t0 = t0 = time.monotonic()

        def write(topic, data, ns):
            nonlocal count
            for s in sinks:
                s.write(topic, data, ns)
            count += 1

        try:
            write(T[TRUTH_DEFECTS], wheel_defects_message(self.scenario, last_ns), last_ns)
            write(T[SITE], site_message(self.scenario, last_ns, self.every), last_ns)
            for kind, item in self.passage.stream(progress=progress, workers=self.workers):
                if kind == "group":
                    g, truths = item
                    self.truths += truths
                    self.peak_n = max([self.peak_n] + [w.peak_n for w in truths])
                    write(T[TRUTH_WHEELS], self.truth_message(last_ns, truths), last_ns)
                    continue
                item = self.measured(item)
                if not item["step"].size:
                    continue
                ns_all = item["step"] * self.dt_ns
                per_topic = [(T["/clock"], [cdr.clock(int(x)) for x in ns_all], None)]
                per_topic += self._site.messages(item, ns_all)
                per_topic.append((T[TRUTH_FORCES], self._truth_forces(item, ns_all), None))
                for i in range(ns_all.size):
                    ns = int(ns_all[i])
                    while ai < len(aei) and aei[ai][0] <= ns:
                        write(T[AEI], self._aei_message(ns, aei[ai][1]), ns)
                        ai += 1
                    for topic, data, have in per_topic:
                        if have is None or have[i]:
                            write(topic, data[i], ns)
                    if k % self.diag_every == 0:
                        data = self.status_message(ns)
                        write(T[DIAGNOSTICS], data, ns)
                        write(T[STATUS], data, ns)
                    k += 1
                    last_ns = ns
                    if hold is not None:
                        hold(ns)
                    if should_stop():
                        stopped = True
                        break
                if stopped:
                    break
                if pace > 0:
                    ahead = last_ns * 1e-9 / pace - (time.monotonic() - t0)
                    if ahead > 0:
                        time.sleep(ahead)
            if not stopped:
                while ai < len(aei):
                    write(T[AEI], self._aei_message(last_ns, aei[ai][1]), last_ns)
                    ai += 1
            # the end, also when interrupted: live listeners know the run is over
            data = self.status_message(last_ns, "stopped" if stopped else "finished",
                                       samples=k)
            write(T[DIAGNOSTICS], data, last_ns)
            write(T[STATUS], data, last_ns)
        finally:
            for s in sinks:
                s.close()
        if progress is not None and not stopped:
            progress(1.0)
        steps = last_ns // self.dt_ns
        return RunSummary(steps=steps, sim_time_s=steps * self.scenario.dt,
                          wall_s=time.monotonic() - t0, messages=count,
                          peak_contact_force_n=[self.peak_n], stopped_early=stopped)
