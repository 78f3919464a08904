"""A whole train past the wayside site, by groups of trucks.

Trucks interact through the rails only where their axles are close: the facing trucks of two
coupled cars (axles about 2 m apart) share a window, while the two trucks of one car (facing
axles about 10 m apart, where the rail's static deflection under one wheel has decayed below
1e-3 of its peak) do not. So the train is cut into groups of trucks whose facing axles are
closer than ``group_gap_m``; each group is its own :class:`~rail_dyn.Simulation` (one endless
window that follows it, its trucks block-diagonal, ``system.TruckPlacement``), started from
its static equilibrium rolling at the train's speed ``lead_m`` before the site and stopped
``tail_m`` after its last axle has left it. The track is linear, so what the wayside sensors
read is the sum of the groups' readings; outside its simulated stretch a group adds its
quasi-static reading (``site_statics.py``: its static loads through the sensors' influence
lines). Each group's leading axle is on the output grid, so groups of the same round trucks
have the same simulation, stepped once and replayed (:meth:`Passage.reuse_key`): cost grows
with the defective groups and the samples; memory holds about two groups' samples at a time
and a replay until its last group.

What a group leaves out: waves from the other groups (apart by at least ``group_gap_m``),
the track's dynamic state before its start and its own dynamics outside its stretch.
``test_trains.test_groups_match_one_long_fixed_track_carrying_the_whole_train`` measures the
first on the contact forces, ``test_site_statics`` the others on the site's readings, both
against one long fixed track.

This module knows nothing of ROS: it steps the plan of ``model/passage_plan.py`` (the groups,
every check before any work; :func:`plan_passage`) and yields the site's samples in time
order (:meth:`Passage.stream`).
"""

from __future__ import annotations

import math
import pickle
from dataclasses import dataclass, fields, replace
from functools import cached_property
from typing import Callable, Iterable, Iterator, Optional

import numpy as np

from ..model.consist import Train
from ..model.contact import half_window
from ..model.defects import WHEEL_DEFECTS
from ..model.passage_plan import Group, PassagePlan, group_reach, plan_train, wheel_key
from ..model.scenario import Scenario
from ..model.site import circuit_weight
from .simulation import Simulation
from .site_statics import SiteInfluence

__all__ = ["Passage", "WheelTruth", "plan_passage"]


@dataclass
class WheelTruth:
    """A wheel's passage over the measuring zone as the simulator computed it."""
    car: int
    axle: int
    side: str
    car_type: str
    load: str
    nominal_n: float      # static wheel load
    peak_n: float         # largest contact force, any step, over the measuring zone
    peak_time_s: float
    enter_s: float        # the wheel's contact point enters the zone
    leave_s: float
    #: what its rail's crib circuits read at most of its contact force alone, at the output
    #: samples (force x a circuit's static weight at its place: evaluation.wheels.circuit_peak;
    #: NaN: it never reached one)
    circuit_peak_n: float = math.nan

    @property
    def key(self) -> str:
        return wheel_key(self.car, self.axle, self.side)

    @property
    def ratio(self) -> float:
        return self.peak_n / self.nominal_n


@dataclass
class Passage(PassagePlan):
    """A planned passage (:class:`~rail_dyn.model.passage_plan.PassagePlan`) and its stepping:
    each group a :class:`~rail_dyn.Simulation`, the site's samples in time order."""

    @property
    def first_step(self) -> int:
        """The site's first sample: the run's start. Groups read quasi-statically until
        they are simulated (:meth:`quasi_static`)."""
        return 0

    @cached_property
    def influence(self) -> SiteInfluence:
        """The site's sensors' influence lines (``site_statics.py``)."""
        return SiteInfluence.of(self.scenario)

    def quasi_static(self, steps: np.ndarray, keys: Optional[set] = None,
                     groups: Optional[list] = None) -> dict:
        """The sensors' reading at global output ``steps`` of every group's (or ``groups``')
        wheels outside its simulated stretch (its static loads on the track at rest; the
        stretch's own samples are its simulation's): ``sensor.*`` fields as in
        :meth:`stream`."""
        si = self.influence
        lo, hi = si.x0, si.x0 + si.dx * (si.lines.shape[1] - 1)
        step_m = self.scenario.speed * self.dt
        total = np.zeros((steps.size, si.lines.shape[2]))
        for g in self.groups if groups is None else groups:
            offs = np.asarray(g.wheel_offsets_m())
            x0 = self.scenario.vehicle_start_m + g.lead_m
            # a group with no wheel within the tabulated reach at these steps adds nothing
            # (most groups, for any block of samples)
            if (not steps.size or x0 + step_m * steps[-1] < lo
                    or x0 + offs.min() + step_m * steps[0] > hi):
                continue
            x_lead = x0 + step_m * steps
            k0, n = self.starts[g.index], self.counts[g.index]
            sel = (((steps <= k0) | (steps > k0 + n)) & (x_lead >= lo)
                   & (x_lead + offs.min() <= hi))
            if not sel.any():
                continue
            rails = np.tile([0, 1], offs.size // 2)
            total[sel] += si.readings(x_lead[sel, None] + offs[None, :], rails,
                                      np.asarray(g.wheel_loads_n()))
        return {k: v for k, v in si.split(total).items() if keys is None or k in keys}

    def group_start_m(self, g: Group) -> float:
        """Chainage of the group's leading axle at its start."""
        return self.start_m[g.index]

    def simulation_inputs(self, g: Group) -> tuple:
        """What the group's :class:`~rail_dyn.Simulation` is made of: (scenario, trucks,
        roll offset). The roll offset (the wheels' angle at the start) matters only to a
        wheel's defect; without one it is 0, so that round groups of the same trucks have the
        same inputs."""
        sc = self.scenario
        if sc.contact.half_window_m is None:
            sc = replace(sc, contact=replace(sc.contact,
                                             half_window_m=self.group_half_window_m(g)))
        gsc = replace(sc, vehicle_start_m=self.group_start_m(g),
                      distance_m=self.travel(self.counts[g.index]),
                      defects=tuple(d for d in sc.defects if not isinstance(d, WHEEL_DEFECTS)),
                      track=replace(sc.track, window_sleepers=self.group_window_sleepers(g)))
        roll = self.travel(self.starts[g.index]) if _wheel_defects(g) else 0.0
        return gsc, g.placements, roll

    def simulation(self, g: Group) -> Simulation:
        """The group's simulation, set up at its start (static equilibrium, rolling:
        ``integrator.start_state`` 'auto')."""
        sc, trucks, roll = self.simulation_inputs(g)
        return Simulation(sc, trucks, roll_offset_m=roll)

    def reuse_key(self, g: Group, keys: Optional[set] = None) -> Optional[bytes]:
        """The group's run in bytes (its simulation's inputs, the recorded sensors), or None
        for a group whose wheels carry a defect (its own phase and place). The run is a
        deterministic function of them: groups with the same key record the same samples to
        the bit, so a train steps each coupling of round wheels once (a unit train's 100
        groups are a few)."""
        if _wheel_defects(g):
            return None
        return pickle.dumps((self.simulation_inputs(g), None if keys is None else sorted(keys)))

    def group_window_sleepers(self, g: Group) -> int:
        """The scenario's window, or for a group simulated beyond the default stretch (a
        flat or shelling: ``model.passage_plan.group_reach``) one long enough that the whole
        site, and a metre beyond it, lies inside the window that follows the group all the
        while: an impact's waves reach the sensors only inside the window."""
        sc = self.scenario
        lead, tail = group_reach(sc, g, self.lead_m, self.tail_m)
        n = sc.track.window_sleepers
        if (lead, tail) == (self.lead_m, self.tail_m):
            return n
        a = sc.track.sleeper.spacing_m
        span = g.span_m - g.trucks[0].vehicle.truck_wheelbase_m  # beyond one truck's
        need = 2 * (self.site[1] - self.site[0] + max(lead, tail) + g.span_m / 2 + 1.0) / a
        return max(n, math.ceil(need - max(0.0, span) / a))

    def group_half_window_m(self, g: Group) -> float:
        """The group's sub-spring half window: the default rule's 30 mm where its wheels
        have no flat or shelling (round and out-of-round wheels, most groups), else the
        train's longest defect's. Two windows, not one a defect length, so that the groups
        share two modal bases and their tables (the wheels' zone in the window depends on
        the window); the narrow one halves a window's sub-springs (the 100-car train's
        longest flat needs 465), which round wheels never reach (measured: truth peaks
        within 3e-9 of the wide window's on 30 cars; a pair window's kernel -9 % a step)."""
        local = [d for t in g.trucks for d in t.defects if hasattr(d, "first_contact_m")]
        return self.half_window_m if local else half_window(self.scenario.contact, [])

    def _zone_steps(self, g: Group, sim: Simulation) -> np.ndarray:
        """(wheels, 2) local steps, multiples of ``every``, at which each wheel's contact
        point enters and leaves the measuring zone."""
        V, dt, e = self.scenario.speed, self.dt, self.every
        x0 = sim.scenario.vehicle_start_m + sim.system.vehicle.x_offset
        lo, hi = self.zone
        enter = np.ceil((lo - x0) / (V * dt) / e).astype(np.int64) * e
        leave = np.floor((hi - x0) / (V * dt) / e).astype(np.int64) * e
        n = self.counts[g.index]
        return np.clip(np.stack([enter, leave], 1), 0, n)

    def run_group(self, g: Group, piece_samples: int = 256, keys: Optional[set] = None,
                  local: Optional[Iterable] = None) -> Iterator[tuple]:
        """Run group g: yields (block, None) per block of recorded samples (global steps),
        then (None, [WheelTruth]) at its end. ``local``: the group's :meth:`local_run`, or
        another group's with the same :meth:`reuse_key`, instead of stepping it."""
        k0 = self.starts[g.index]
        for blk, end in (self.local_run(g, piece_samples, keys) if local is None else local):
            if blk is not None:
                yield {**blk, "step": blk["step"] + k0}, None
            else:
                yield None, self._truths(g, k0, *end)

    def local_run(self, g: Group, piece_samples: int = 256,
                  keys: Optional[set] = None) -> Iterator[tuple]:
        """Step group g: yields (block, None) per block of recorded samples (the group's
        own steps from 0; the sensors ``keys``, or all), then (None, (zone steps, peaks,
        their steps, circuit peaks, static loads)) at its end. The truth peaks are per step:
        the kernel's running peak is reset at each wheel's entry into the zone and read at
        its exit (both on output steps); their time is the output sample's with the largest
        force."""
        sim = self.simulation(g)
        zs = self._zone_steps(g, sim)
        n, e = self.counts[g.index], self.every
        cuts = sorted({int(c) for c in zs.ravel()} | {0, n})
        nw = len(g.wheels)
        peak = np.full(nw, -np.inf)
        circuit = np.full(nw, -np.inf)
        spans = self._circuit_steps(g, sim)
        sampled = np.full(nw, -np.inf)
        at = np.zeros(nw, dtype=np.int64)
        for a, b in zip(cuts, cuts[1:]):
            sim.peak_force[:] = -np.inf
            inside = (zs[:, 0] <= a) & (zs[:, 1] >= b)  # the wheels in the zone throughout
            done = a
            while done < b:
                m = min(b - done, e * piece_samples)
                blk = sim.record(m, e, ("sensors",))
                done += m
                f = blk["contact_force"]
                j = np.argmax(f, 0)
                fmax = f[j, np.arange(nw)]
                later = inside & (fmax > sampled)
                sampled[later] = fmax[later]
                at[later] = blk["step"][j[later]]
                for i, sp in enumerate(spans):
                    w = circuit_weight(sp, blk["step"])
                    if (w > 0).any():
                        circuit[i] = max(circuit[i], float((f[:, i] * w).max()))
                yield _sensors(blk, keys), None
            better = inside & (sim.peak_force > peak)
            peak[better] = sim.peak_force[better]
        yield None, (zs, peak, at, circuit, sim.system.static_loads.copy())

    def _circuit_steps(self, g: Group, sim: Simulation) -> list:
        """Per wheel of the group, its rail's crib circuits (``SiteLayout.circuit_spans``) in
        the group's local steps."""
        V, dt = self.scenario.speed, self.dt
        x0 = sim.scenario.vehicle_start_m + np.asarray(sim.system.vehicle.x_offset)
        return [[tuple((x - x0[i]) / (V * dt) for x in span)
                 for span in self.site_layout.circuit_spans(side)]
                for i, (_, _, side) in enumerate(g.wheels)]

    @cached_property
    def site_layout(self):
        from ..model.site import site_layout
        return site_layout(self.scenario)

    def _truths(self, g, k0, zs, peak, at, circuit, loads) -> list:
        dt = self.dt
        out = []
        for i, (car, axle, side) in enumerate(g.wheels):
            c = self.train.cars[car - 1]
            out.append(WheelTruth(
                car, axle, side, c.type, c.load if c.mass_kg is None else "mass",
                float(loads[i]), float(peak[i]), float((k0 + at[i]) * dt),
                float((k0 + zs[i, 0]) * dt), float((k0 + zs[i, 1]) * dt),
                float(circuit[i]) if np.isfinite(circuit[i]) else math.nan))
        return out

    def stream(self, progress: Optional[Callable[[float], None]] = None,
               keys: Optional[set] = None, workers: int = 1,
               reuse: bool = True) -> Iterator[tuple]:
        """The site's samples in time order. Yields ("samples", block): every output step
        from the run's start to its end, ``step``, ``t``, the sensors' readings summed over
        the groups (``sensor.*``; a group not simulated at a step adds its quasi-static
        reading) and ``truth``: (group, sample indices into the block, contact forces (k, w))
        for each group simulated there; and ("group", (Group, [WheelTruth])) once a group has
        passed the site, after the samples up to its end.

        ``workers`` > 1: the groups run in that many worker processes
        (``parallel_groups.py``), their samples summed here in the same order as one
        process sums them, so the stream is the same to the last bit. ``reuse``: a group
        with the :meth:`reuse_key` of an earlier one replays its samples instead of stepping
        again (the same bits: ``reuse=False`` steps every group, to check it)."""
        buf = _SiteBuffer(self.first_step, self.every)
        total = sum(self.counts)
        done = 0
        runs = self._local_runs(keys, workers, reuse)
        for gi, (g, local) in enumerate(zip(self.groups, runs)):
            for blk, truths in self.run_group(g, keys=keys, local=local):
                if blk is not None:
                    buf.add(g.index, blk)
                    continue
                done += self.counts[gi]
                if progress is not None:
                    progress(done / total)
                # no later group starts before the earliest later start: what lies before it
                # is final
                limit = (min(self.starts[gi + 1:]) if gi + 1 < len(self.groups)
                         else self.steps + self.every)
                out = buf.take(limit, self.dt)
                if out is not None:
                    for k, v in self.quasi_static(out["step"], keys).items():
                        out[k] = out[k] + v if k in out else v
                    yield "samples", out
                yield "group", (g, truths)

    def replay_sources(self, keys: Optional[set] = None, reuse: bool = True) -> list:
        """Per group, the index of the group whose run it takes: itself where it is
        stepped, else the first earlier group with its :meth:`reuse_key`."""
        first: dict = {}
        out = []
        for i, g in enumerate(self.groups):
            k = self.reuse_key(g, keys) if reuse else None
            out.append(i if k is None else first.setdefault(k, i))
        return out

    def stepped_truck_steps(self, keys: Optional[set] = None) -> int:
        """The steps a run steps, a truck's step each (what it costs: replayed groups
        cost next to nothing)."""
        return sum(c * len(g.trucks) for i, (g, c, src) in
                   enumerate(zip(self.groups, self.counts, self.replay_sources(keys)))
                   if src == i)

    def _local_runs(self, keys, workers: int, reuse: bool) -> Iterator[Iterable]:
        """Each group's :meth:`local_run`, in group order: stepped here or in workers, or
        (``reuse``) an earlier group's with the same key, kept until the last group that
        takes it."""
        src = self.replay_sources(keys, reuse)
        last = {s: i for i, s in enumerate(src)}
        todo = [i for i, s in enumerate(src) if s == i]
        if workers > 1:
            from .parallel_groups import group_results
            stepped = group_results(self, todo, keys, workers)
        else:
            stepped = (self.local_run(self.groups[i], keys=keys) for i in todo)
        kept: dict = {}
        for i, s in enumerate(src):
            if s != i:
                run = kept[s]
            else:
                run = next(stepped)
                if last[s] != i:
                    run = kept[s] = _frozen(run)
            if last[s] == i:
                kept.pop(s, None)
            yield run

    def plan(self) -> "Passage":
        """This passage's plan alone, without what it has computed and cached (to send to a
        worker process)."""
        return Passage(**{f.name: getattr(self, f.name) for f in fields(PassagePlan)})


def _wheel_defects(g: Group) -> bool:
    return any(t.defects for t in g.trucks)


def _sensors(blk: dict, keys: Optional[set]) -> dict:
    """A recorded block's steps, contact forces and sensors (``keys``, or all)."""
    out = {"step": blk["step"], "contact_force": blk["contact_force"]}
    for k, v in blk.items():
        if k.startswith("sensor.") and (keys is None or k in keys):
            out[k] = np.nan_to_num(v)  # outside the group's window: nothing of it
    return out


def _frozen(run: Iterable) -> list:
    """A group's local run kept for the groups that replay it, read-only (a reader that
    changed it in place would change theirs)."""
    out = list(run)
    for blk, end in out:
        for v in (blk.values() if blk is not None else end):
            if isinstance(v, np.ndarray):
                v.flags.writeable = False
    return out


class _SiteBuffer:
    """Sensor readings summed over groups on the output-step grid from ``base``, and the
    groups' truth forces, until they are taken in time order."""

    def __init__(self, base: int, every: int):
        self.base, self.every = base, every
        self.sums: dict = {}
        self.size = 0
        self.truth: list = []  # (group, steps, forces)

    def add(self, group: int, blk: dict) -> None:
        idx = (blk["step"] - self.base) // self.every
        need = int(idx.max()) + 1
        for k, v in blk.items():
            if not k.startswith("sensor."):
                continue
            arr = self.sums.get(k)
            if arr is None or arr.shape[0] < need:
                grown = np.zeros((max(need, 2 * (0 if arr is None else arr.shape[0])),)
                                 + v.shape[1:])
                if arr is not None:
                    grown[:arr.shape[0]] = arr
                arr = self.sums[k] = grown
            np.add.at(arr, idx, v)
        self.size = max(self.size, need)
        self.truth.append((group, blk["step"], blk["contact_force"]))

    def take(self, limit: int, dt: float) -> Optional[dict]:
        """The samples of output steps before ``limit``."""
        n = max(0, -(-(limit - self.base) // self.every))
        if n == 0:
            return None
        steps = self.base + self.every * np.arange(n, dtype=np.int64)
        out = {"step": steps, "t": steps * dt}
        for k, arr in self.sums.items():
            if arr.shape[0] < n:
                arr = self.sums[k] = np.concatenate(
                    [arr, np.zeros((n - arr.shape[0],) + arr.shape[1:])])
            out[k] = arr[:n].copy()
            self.sums[k] = arr[n:].copy()
        keep, truth = [], []
        for g, st, f in self.truth:
            sel = st < limit
            if sel.any():
                truth.append((g, (st[sel] - self.base) // self.every, f[sel]))
            if (~sel).any():
                keep.append((g, st[~sel], f[~sel]))
        self.truth = keep
        out["truth"] = truth
        self.base += n * self.every
        self.size = max(0, self.size - n)
        return out


def plan_passage(scenario: Scenario, train: Train, every: int, **kw) -> Passage:
    """Check the train against the scenario and plan its passage (no simulation yet):
    :func:`~rail_dyn.model.passage_plan.plan_train`'s plan, ready to step."""
    plan = plan_train(scenario, train, every, **kw)
    return Passage(**{f.name: getattr(plan, f.name) for f in fields(PassagePlan)})
