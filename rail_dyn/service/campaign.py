"""Campaigns (issue 14): a base scenario and the axes to sweep, expanded into independent
cases, each run and scored in memory (no bag unless asked) into one row per wheel passage.

A SPEC (YAML):

    base: wayside_wheel_flat            # a built-in scenario or a YAML path
    axes:                               # dotted scenario keys (as --set takes them)
      speed_kmh: [40.0, 80.0, 120.0]                  # a list
      defects.0.length_m: {range: [0.02, 0.1], num: 5}   # evenly spaced, ends included
      vehicle.car_body_mass_kg: {uniform: [30000.0, 60000.0]}   # a seeded draw a case
    repeat: 1                           # cases per grid point (draws differ)
    seed: 0                             # of the draws
    detector: crib                      # and detector_params: {...}
    record: {bags: false}

The grid axes (lists, ranges) form a Cartesian product; ``repeat`` copies of each point draw
the random axes. A case's id is a hash of its scenario overrides, so a resumed campaign
knows what it has done. Every case's scenario is built, and so checked, before any work:
an unknown axis, an empty range or a value out of a field's range fails with the field,
the value and what is allowed. This module knows no Dask: ``campaign_runner.py`` runs the
cases.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping, Optional

import numpy as np

from ..model.errors import ScenarioError
from ..model.scenario import load_scenario
from ..model.yaml_input import builtin_or_path, load_yaml_file

__all__ = ["CampaignSpec", "Case", "load_spec", "spec_from_mapping", "run_case",
           "builtin_campaigns", "CAMPAIGN_DIR"]

CAMPAIGN_DIR = Path(__file__).parents[1] / "campaigns"
_KEYS = {"base", "axes", "repeat", "seed", "detector", "detector_params", "record",
         "description", "output_rate_hz"}


@dataclass(frozen=True)
class Case:
    id: str
    index: int
    overrides: dict          # dotted key -> value


@dataclass(frozen=True)
class CampaignSpec:
    name: str
    base: str
    cases: tuple
    axes: tuple              # the swept keys, in the spec's order
    detector: str
    detector_params: dict
    bags: bool
    output_rate_hz: float
    description: str = ""


def builtin_campaigns() -> list[str]:
    return sorted(p.stem for p in CAMPAIGN_DIR.glob("*.yaml"))


def load_spec(source: str | Path) -> CampaignSpec:
    """A built-in campaign by name, or a SPEC YAML file."""
    p = builtin_or_path(source, CAMPAIGN_DIR)
    if not p.is_file():
        raise ScenarioError(f"campaign {str(source)!r}: no such file or built-in; built-ins: "
                            f"{', '.join(builtin_campaigns())}")
    data = load_yaml_file(p)
    if not isinstance(data, Mapping):
        raise ScenarioError(f"campaign {str(p)!r}: expected a mapping with base and axes")
    return spec_from_mapping(data, p.stem)


def _axis_values(key: str, spec: Any) -> tuple[str, list]:
    """('grid', values) or ('random', (kind, lo, hi)) of one axis."""
    where = f"axes.{key}"
    if isinstance(spec, list):
        if not spec:
            raise ScenarioError(f"{where}: got []; allowed: a non-empty list of values")
        return "grid", list(spec)
    if isinstance(spec, Mapping) and "range" in spec:
        lo_hi, num = spec.get("range"), spec.get("num")
        if (not isinstance(lo_hi, list) or len(lo_hi) != 2
                or not all(isinstance(x, (int, float)) for x in lo_hi)):
            raise ScenarioError(f"{where}.range: got {lo_hi!r}; allowed: [start, stop]")
        if isinstance(num, bool) or not isinstance(num, int) or num < 1:
            raise ScenarioError(f"{where}.num: got {num!r}; allowed: an integer >= 1 (an "
                                f"empty range sweeps nothing)")
        if lo_hi[1] < lo_hi[0]:
            raise ScenarioError(f"{where}.range: got {lo_hi}; allowed: start <= stop (empty "
                                f"range)")
        return "grid", [float(x) for x in np.linspace(lo_hi[0], lo_hi[1], num)]
    if isinstance(spec, Mapping) and "uniform" in spec:
        lo_hi = spec["uniform"]
        if (not isinstance(lo_hi, list) or len(lo_hi) != 2
                or not all(isinstance(x, (int, float)) for x in lo_hi) or lo_hi[1] < lo_hi[0]):
            raise ScenarioError(f"{where}.uniform: got {lo_hi!r}; allowed: [low, high], "
                                f"low <= high")
        return "random", ("uniform", float(lo_hi[0]), float(lo_hi[1]))
    raise ScenarioError(f"{where}: got {spec!r}; allowed: a list of values, {{range: [start, "
                        f"stop], num: N}} or {{uniform: [low, high]}}")


def case_id(base: str, overrides: Mapping) -> str:
    text = json.dumps({"base": base, "set": overrides}, sort_keys=True)
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def spec_from_mapping(data: Mapping, name: str = "campaign") -> CampaignSpec:
    unknown = set(data) - _KEYS
    if unknown:
        raise ScenarioError(f"campaign {name!r}: unknown keys {sorted(unknown)}; allowed: "
                            f"{', '.join(sorted(_KEYS))}")
    base = data.get("base")
    if not isinstance(base, str):
        raise ScenarioError(f"base: got {base!r}; allowed: a built-in scenario or a YAML path")
    axes = data.get("axes") or {}
    if not isinstance(axes, Mapping) or not axes:
        raise ScenarioError(f"axes: got {axes!r}; allowed: a mapping of scenario keys to "
                            f"values to sweep")
    repeat, seed = data.get("repeat", 1), data.get("seed", 0)
    for k, v, lo in (("repeat", repeat, 1), ("seed", seed, 0)):
        if isinstance(v, bool) or not isinstance(v, int) or v < lo:
            raise ScenarioError(f"{k}: got {v!r}; allowed: an integer >= {lo}")
    kinds = {k: _axis_values(k, v) for k, v in axes.items()}
    grid = [k for k, (kind, _) in kinds.items() if kind == "grid"]
    rand = [k for k, (kind, _) in kinds.items() if kind == "random"]
    rng = np.random.default_rng(seed)
    cases = []
    for point in itertools.product(*[kinds[k][1] for k in grid]):
        for _ in range(repeat):
            ov = dict(zip(grid, point))
            for k in rand:
                _, lo, hi = kinds[k][1]
                ov[k] = float(lo + (hi - lo) * rng.random())
            cases.append(ov)
    # every case's scenario built (validated) now: no case fails later on its inputs
    seen = {}
    for ov in cases:
        try:
            load_scenario(base, ov)
        except ScenarioError as exc:
            raise ScenarioError(f"campaign {name!r}, case {json.dumps(ov)}: {exc}") from None
        seen.setdefault(case_id(base, ov), ov)
    from ..wayside.detector_plugins import detector_spec
    det = str(data.get("detector", "crib"))
    det_params = dict(data.get("detector_params") or {})
    detector_spec(det, det_params)  # a bad detector or parameter fails here
    record = data.get("record") or {}
    if not isinstance(record, Mapping) or set(record) - {"bags"}:
        raise ScenarioError(f"record: got {record!r}; allowed: {{bags: true|false}}")
    rate = data.get("output_rate_hz", 10_000.0)
    if not isinstance(rate, (int, float)) or not rate > 0:
        raise ScenarioError(f"output_rate_hz: got {rate!r}; allowed: > 0")
    out = tuple(Case(cid, i, ov) for i, (cid, ov) in enumerate(seen.items()))
    return CampaignSpec(name, base, out, tuple(axes), det, det_params,
                        bool(record.get("bags", False)), float(rate),
                        str(data.get("description", "")))


def run_case(spec: CampaignSpec, case: Case, bag_dir: Optional[str] = None) -> dict:
    """Run one case and score its detector against the truth: {'rows': [one dict a wheel
    passage], 'meta': {...}}. Pure function of its inputs (the worker's entry point)."""
    from ..wayside.detector_plugins import detector_spec
    from ..wayside.impact_detector import DetectorParams
    from ..stepping.simulation import Simulation
    from ..wayside.instrument import site_instruments
    from .detect_replay import detect_arrays, score_arrays
    t0, c0 = time.perf_counter(), time.process_time()
    sc = load_scenario(spec.base, case.overrides)
    det = detector_spec(spec.detector, spec.detector_params)
    params = det.params if isinstance(det.params, DetectorParams) else DetectorParams()
    if sc.train is not None:
        return _train_case(spec, case, sc, params, det, bag_dir, t0, c0)
    sim = Simulation(sc)
    every = max(1, math.floor(1.0 / (spec.output_rate_hz * sim.dt)))
    inst = site_instruments(sc, every)  # the sensors as measured, where enabled
    rec_every = every if inst is None else inst.record_every
    n = int(round(sc.distance_m / sc.speed / sim.dt))
    cribs = [s.name for s in sc.sensors if s.kind == "crib"]
    blocks = []
    done = 0
    while done + every <= n:
        k = min(n - done, 4096 * every)
        k -= k % every
        blk = sim.record(k, rec_every, ("sensors",))
        done += k
        blk = {key: blk[key] for key in blk if key in ("step", "t", "contact_force")
               or key.startswith("sensor.")}
        blocks.append(blk if inst is None else inst.measure(blk))
    data = {k: np.concatenate([b[k] for b in blocks]) for k in blocks[0]} if blocks else {}
    rows = []
    if cribs and data:
        t = data["t"]
        loads = np.stack([data[f"sensor.{c}.force"] for c in cribs], 1)
        acc = np.stack([data[f"sensor.{c}.acceleration"] for c in cribs], 1)
        passages, rep = detect_arrays(t, loads, acc, cribs, params, det)
        rows = score_arrays(passages, rep, t, data["contact_force"], params)
    meta = {"case_id": case.id, "case_index": case.index, "steps": done,
            "dt_s": sim.dt, "kernel": sim.kernel, "wall_s": time.perf_counter() - t0,
            "cpu_s": time.process_time() - c0,
            "true_peak_kn_any": float(sim.peak_force.max()) / 1e3}
    if bag_dir is not None:
        from msg_adapters.bag import BagWriter

        from .sim_service import SimulatorService
        svc = SimulatorService(sc, output_rate_hz=spec.output_rate_hz,
                               wall_clock_diagnostics=False)
        svc.run([BagWriter(bag_dir)])
    return {"rows": rows, "meta": meta}


def _train_case(spec: CampaignSpec, case: Case, sc, params, det, bag_dir, t0, c0) -> dict:
    """:func:`run_case` for a train: its passage by groups, the site's sums (through the
    instruments where enabled) to the detector, each wheel named from the AEI consist and
    scored against its truth (``detect_replay.score_train_arrays``, as ``rail-dyn detect``
    does on the train's bag)."""
    from .detect_replay import detect_arrays, score_train_arrays
    from .train_service import TrainService
    svc = TrainService(sc, output_rate_hz=spec.output_rate_hz, wall_clock_diagnostics=False)
    cribs = [s.name for s in sc.sensors if s.kind == "crib"]
    keys = {f"sensor.{c}.{q}" for c in cribs for q in ("force", "acceleration")}
    truths, t, loads, acc = [], [], [], []
    for kind, item in svc.passage.stream(keys=keys):
        if kind == "group":
            truths += item[1]
            continue
        item = svc.measured(item)
        t.append(item["step"] * sc.dt)
        loads.append(np.stack([item[f"sensor.{c}.force"] for c in cribs], 1))
        acc.append(np.stack([item[f"sensor.{c}.acceleration"] for c in cribs], 1))
    rows = []
    if cribs and t:
        passages, _ = detect_arrays(np.concatenate(t), np.concatenate(loads),
                                    np.concatenate(acc), cribs, params, det)
        truth = {w.key: {"true_peak_n": w.peak_n, "nominal_n": w.nominal_n} for w in truths}
        rows = score_train_arrays(passages, truth, [v for _, v in svc.aei_events()], params)
    meta = {"case_id": case.id, "case_index": case.index, "steps": svc.passage.steps,
            "dt_s": sc.dt, "kernel": sc.integrator.resolved_kernel(),
            "wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0,
            "true_peak_kn_any": max([w.peak_n for w in truths], default=0.0) / 1e3}
    if bag_dir is not None:
        from msg_adapters.bag import BagWriter
        TrainService(sc, output_rate_hz=spec.output_rate_hz,
                     wall_clock_diagnostics=False).run([BagWriter(bag_dir)])
    return {"rows": rows, "meta": meta}
