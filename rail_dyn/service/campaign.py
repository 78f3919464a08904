"""Campaigns: a base scenario and the axes to sweep, expanded into independent
cases, each run and scored in memory (no bag unless asked) into one row per wheel passage.

A SPEC (YAML):

    base: wayside_wheel_flat            # a built-in scenario or a YAML path
    axes:                               # dotted scenario keys (as --set takes them)
      speed_kmh: [40.0, 80.0, 120.0]                  # a list
      defects.0.length_m: {range: [0.02, 0.1], num: 5}   # evenly spaced, ends included
      vehicle.car_body_mass_kg: {uniform: [30000.0, 60000.0]}   # a seeded draw a case
    repeat: 1                           # cases per grid point (draws differ)
    seed: 0                             # of the draws
    detectors:                          # every one scores the same simulated passage
      - {name: crib}
      - {name: examples/peak_load_detector.py:PeakLoadDetector, label: peak,
         params: {warn_n: 250000.0}}
    scoring: {warn_n: 289132.4}         # the truths' limits (evaluation.truth.ScoringParams)
    record: {bags: false}

(``detector: NAME`` with ``detector_params: {...}`` is one detector.) The grid axes (lists,
ranges) form a Cartesian product; ``repeat`` copies of each point draw the random axes. An
axis ``detector.<label>.<param>`` sweeps a detector's parameter: its values are variants of
that detector scored on each case's one simulated passage (simulate once, score N). A case's
id is a hash of its scenario overrides, its detector variants (names, parameters, a file
plugin's source) and the scoring, so a resumed campaign knows what it has done and never
keeps another detector's rows. Every case's scenario is built, and so checked, before any work:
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

__all__ = ["CampaignSpec", "Case", "load_spec", "override_spec", "spec_from_mapping", "run_case",
           "builtin_campaigns", "CAMPAIGN_DIR"]

CAMPAIGN_DIR = Path(__file__).parents[1] / "campaigns"
_KEYS = {"base", "axes", "repeat", "seed", "detector", "detector_params", "detectors",
         "scoring", "record", "description", "output_rate_hz", "set", "traffic"}
#: what a traffic day sets on each case (a campaign's axes or set may not)
_TRAFFIC_SETS = ("train", "speed_kmh", "distance_m")
#: the prefix of a detector-parameter axis: detector.<label>.<param>
DETECTOR_AXIS = "detector."


@dataclass(frozen=True)
class DetectorVariant:
    """One detector with its parameters, as a campaign scores it: ``label`` names it in
    rows and plots; ``source``: a file plugin's text, shipped to the workers."""
    label: str
    name: str
    params: tuple            # sorted (key, value) pairs
    source: Optional[str] = None
    swept: tuple = ()        # the parameters a detector axis set, sorted (key, value) pairs

    def signature(self) -> dict:
        return {"label": self.label, "name": self.name, "params": dict(self.params),
                "source_sha1": (hashlib.sha1(self.source.encode()).hexdigest()
                                if self.source is not None else None)}

    def spec(self):
        from ..wayside.detector_plugins import detector_spec
        return detector_spec(self.name, dict(self.params), self.source,
                             path=f"detectors.{self.label}.params")


@dataclass(frozen=True)
class Case:
    id: str
    index: int
    overrides: dict          # dotted key -> value
    tags: Optional[dict] = None   # a traffic day's train: its columns in the rows


@dataclass(frozen=True)
class CampaignSpec:
    name: str
    base: str
    cases: tuple
    axes: tuple              # the swept scenario keys, in the spec's order
    detectors: tuple         # DetectorVariant, every one scored on each case's passage
    scoring: dict
    bags: bool
    output_rate_hz: float
    description: str = ""
    cpu_s: float = 0.0       # the cases' estimated CPU time (``estimate.py``)
    day: Optional[dict] = None   # a traffic day in figures (``traffic.describe_day``)

    @property
    def detector(self) -> str:
        """The detectors' labels, comma-separated."""
        return ", ".join(v.label for v in self.detectors)


def builtin_campaigns() -> list[str]:
    return sorted(p.stem for p in CAMPAIGN_DIR.glob("*.yaml"))


def load_spec(source: str | Path, allow_long: bool = False,
              overrides: Optional[Mapping[str, Any]] = None) -> CampaignSpec:
    """A built-in campaign by name, or a SPEC YAML file; ``allow_long``: past the case
    count that is refused by default (``estimate.MAX_CAMPAIGN_CASES``); ``overrides``: spec
    keys to change (:func:`override_spec`)."""
    p = builtin_or_path(source, CAMPAIGN_DIR)
    if not p.is_file():
        raise ScenarioError(f"campaign {str(source)!r}: no such file or built-in; built-ins: "
                            f"{', '.join(builtin_campaigns())}")
    data = load_yaml_file(p)
    if not isinstance(data, Mapping):
        raise ScenarioError(f"campaign {str(p)!r}: expected a mapping with base and axes")
    return spec_from_mapping(override_spec(data, overrides or {}), p.stem,
                             allow_long=allow_long)


#: the spec's blocks whose keys a dotted override reaches into (set/axes keys are themselves
#: dotted scenario keys: ``set.integrator.dt_rule`` is set's key ``integrator.dt_rule``)
_BLOCKS = ("set", "axes", "traffic", "scoring", "record")


def override_spec(data: Mapping, overrides: Mapping[str, Any]) -> dict:
    """The spec with ``overrides`` applied: ``seed``, ``repeat`` (top-level keys), or
    ``traffic.cars``, ``set.integrator.dt_rule``, ``axes.speed_kmh`` (a block's key)."""
    out = {k: (dict(v) if isinstance(v, Mapping) else v) for k, v in data.items()}
    for key, value in overrides.items():
        head, _, rest = key.partition(".")
        if head in _BLOCKS and rest:
            block = out.get(head)
            if block is not None and not isinstance(block, dict):
                raise ScenarioError(f"--set {key}: the spec's {head} is not a mapping")
            out[head] = dict(block or {}, **{rest: value})
        elif head in _KEYS and not rest:
            out[head] = value
        else:
            raise ScenarioError(f"--set {key}: not a campaign key; allowed: "
                                f"{', '.join(sorted(_KEYS - set(_BLOCKS)))}, or "
                                f"{'/'.join(_BLOCKS)}.KEY (e.g. traffic.cars=300)")
    return out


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


def case_id(base: str, overrides: Mapping, detectors: tuple = (),
            scoring: Mapping | None = None) -> str:
    """A case's identity: its scenario, the detectors that score it and the scoring."""
    text = json.dumps({"base": base, "set": overrides,
                       "detectors": [v.signature() for v in detectors],
                       "scoring": dict(scoring or {})}, sort_keys=True)
    return hashlib.sha1(text.encode()).hexdigest()[:16]


def _detector_variants(data: Mapping, det_axes: Mapping) -> tuple:
    """The spec's detectors (``detectors:`` or ``detector:``/``detector_params:``), each
    expanded over its ``detector.<label>.<param>`` axes; all checked now."""
    from ..wayside.detector_plugins import plugin_source
    if "detectors" in data and ("detector" in data or "detector_params" in data):
        raise ScenarioError("detectors: given with detector/detector_params; allowed: one of "
                            "the two (detectors: a list of {name, label, params})")
    if "detectors" in data:
        raw = data["detectors"]
        if not isinstance(raw, list) or not raw:
            raise ScenarioError(f"detectors: got {raw!r}; allowed: a non-empty list of "
                                f"{{name: ..., label: ..., params: {{...}}}}")
    else:
        raw = [{"name": data.get("detector", "crib"),
                "params": data.get("detector_params") or {}}]
    entries, labels = [], set()
    for i, e in enumerate(raw):
        where = f"detectors[{i}]"
        if not isinstance(e, Mapping) or set(e) - {"name", "label", "params"} \
                or not isinstance(e.get("name"), str):
            raise ScenarioError(f"{where}: got {e!r}; allowed: {{name: NAME, label: LABEL, "
                                f"params: {{...}}}} (name required)")
        name = e["name"]
        label = e.get("label") or (name if ":" not in name else name.rpartition(":")[2])
        if not isinstance(label, str) or not label.replace("_", "").replace("-", "").isalnum():
            raise ScenarioError(f"{where}.label: got {label!r}; allowed: letters, digits, _ "
                                f"and -")
        if label in labels:
            raise ScenarioError(f"{where}.label: got {label!r} twice; allowed: one label per "
                                f"detector (give each its own label)")
        labels.add(label)
        params = e.get("params") or {}
        if not isinstance(params, Mapping):
            raise ScenarioError(f"{where}.params: got {params!r}; allowed: a mapping")
        entries.append((label, name, dict(params)))
    unknown = sorted(set(det_axes) - labels)
    if unknown:
        raise ScenarioError(f"axes.detector.{unknown[0]}: no detector labelled {unknown[0]!r}; "
                            f"labels: {', '.join(sorted(labels))}")
    out = []
    for label, name, params in entries:
        source = plugin_source(name)
        swept = det_axes.get(label, {})
        keys = list(swept)
        for point in itertools.product(*[swept[k] for k in keys]):
            p = dict(params, **dict(zip(keys, point)))
            tag = label + "".join(f"[{k}={v:g}]" if isinstance(v, (int, float)) else
                                  f"[{k}={v}]" for k, v in zip(keys, point))
            v = DetectorVariant(tag, name, tuple(sorted(p.items())), source,
                                tuple(sorted(zip(keys, point))))
            v.spec()  # a bad detector, parameter or value fails here
            out.append(v)
    return tuple(out)


def spec_from_mapping(data: Mapping, name: str = "campaign",
                      allow_long: bool = False) -> CampaignSpec:
    unknown = set(data) - _KEYS
    if unknown:
        raise ScenarioError(f"campaign {name!r}: unknown keys {sorted(unknown)}; allowed: "
                            f"{', '.join(sorted(_KEYS))}")
    base = data.get("base")
    if not isinstance(base, str):
        raise ScenarioError(f"base: got {base!r}; allowed: a built-in scenario or a YAML path")
    fixed = data.get("set") or {}
    if not isinstance(fixed, Mapping):
        raise ScenarioError(f"set: got {fixed!r}; allowed: a mapping of dotted scenario keys "
                            f"to values, set on every case")
    traffic = data.get("traffic")
    axes = data.get("axes") or {}
    if not isinstance(axes, Mapping) or not (axes or traffic is not None):
        raise ScenarioError(f"axes: got {axes!r}; allowed: a mapping of scenario keys to "
                            f"values to sweep (or a traffic: block, a day of trains)")
    if traffic is not None:
        for k in list(axes) + list(fixed):
            if k in _TRAFFIC_SETS:
                where = "axes" if k in axes else "set"
                raise ScenarioError(f"{where}.{k}: given with traffic:; allowed: other keys "
                                    f"(the traffic draws each train, its speed and its run's "
                                    f"distance)")
    repeat, seed = data.get("repeat", 1), data.get("seed", 0)
    for k, v, lo in (("repeat", repeat, 1), ("seed", seed, 0)):
        if isinstance(v, bool) or not isinstance(v, int) or v < lo:
            raise ScenarioError(f"{k}: got {v!r}; allowed: an integer >= {lo}")
    det_axes: dict = {}
    for k in [k for k in axes if str(k).startswith(DETECTOR_AXIS)]:
        parts = k.split(".")
        if len(parts) != 3:
            raise ScenarioError(f"axes.{k}: got the key {k!r}; allowed: "
                                f"detector.<label>.<param> (a detector parameter to sweep)")
        kind, values = _axis_values(k, axes[k])
        if kind != "grid":
            raise ScenarioError(f"axes.{k}: got {axes[k]!r}; allowed: a list or a range "
                                f"(detector variants are scored on every case; no random "
                                f"draws)")
        det_axes.setdefault(parts[1], {})[parts[2]] = values
    axes = {k: v for k, v in axes.items() if not str(k).startswith(DETECTOR_AXIS)}
    if not axes and traffic is None:
        raise ScenarioError("axes: only detector axes; allowed: at least one scenario key to "
                            "sweep (e.g. speed_kmh)")
    kinds = {k: _axis_values(k, v) for k, v in axes.items()}
    grid = [k for k, (kind, _) in kinds.items() if kind == "grid"]
    rand = [k for k, (kind, _) in kinds.items() if kind == "random"]
    from .estimate import MAX_CAMPAIGN_CASES, START_S, run_estimate
    day = None
    if traffic is not None:
        from ..model.traffic import day_trains, describe_day, traffic_spec
        day = day_trains(traffic_spec(traffic))
    n_cases = math.prod(len(kinds[k][1]) for k in grid) * repeat * (len(day) if day else 1)
    if n_cases > MAX_CAMPAIGN_CASES and not allow_long:  # before checking a single one
        raise ScenarioError(f"axes: {n_cases:,} cases; allowed without --allow-long: "
                            f"{MAX_CAMPAIGN_CASES:,} (checking them alone takes ~35 ms each, "
                            f"{n_cases * 0.035 / 60:,.0f} min, before any runs)")
    rate = data.get("output_rate_hz", 10_000.0)
    if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not rate > 0:
        raise ScenarioError(f"output_rate_hz: got {rate!r}; allowed: > 0")
    rng = np.random.default_rng(seed)
    cases = []
    for point in itertools.product(*[kinds[k][1] for k in grid]):
        for _ in range(repeat):
            ov = dict(fixed, **dict(zip(grid, point)))
            for k in rand:
                _, lo, hi = kinds[k][1]
                ov[k] = float(lo + (hi - lo) * rng.random())
            cases.append(ov)
    tags: list = [None] * len(cases)
    if day is not None:  # every point of the axes sees the whole day
        cases, tags = _day_cases(base, name, cases, day)
    variants = _detector_variants(data, det_axes)
    from ..evaluation.truth import scoring_params
    scoring = data.get("scoring")
    scoring_params(scoring)  # a bad limit or a block that is not a mapping fails here
    scoring = dict(scoring or {})
    # every case's scenario built (validated) now: no case fails later on its inputs
    seen, tag_of = {}, {}
    cpu_s = START_S
    for ov, tag in zip(cases, tags):
        try:
            sc = load_scenario(base, ov)
            if rate * sc.dt > 1.0 + 1e-9:
                raise ScenarioError(f"output_rate_hz: got {rate:g}; allowed: <= 1/dt_s = "
                                    f"{1 / sc.dt:,.0f} Hz (one sample a step at most)")
            if sc.instruments.enabled:  # an oversample the output rate cannot give
                from ..wayside.instrument import record_every
                record_every(max(1, math.floor(1.0 / (rate * sc.dt))),
                             sc.instruments.oversample)
        except ScenarioError as exc:
            raise ScenarioError(f"campaign {name!r}, case {json.dumps(ov)}: {exc}") from None
        if case_id(base, ov, variants, scoring) not in seen:
            # a case in memory, and once more through the encoders when it records a bag;
            # the workers' start-up (estimate.START_S) is paid once, not a case
            cpu_s += run_estimate(sc, rate, in_memory=True).cpu_s - START_S
            if (data.get("record") or {}).get("bags"):
                cpu_s += run_estimate(sc, rate).cpu_s - START_S
        seen.setdefault(case_id(base, ov, variants, scoring), ov)
        tag_of.setdefault(case_id(base, ov, variants, scoring), tag)
    record = data.get("record") or {}
    if not isinstance(record, Mapping) or set(record) - {"bags"}:
        raise ScenarioError(f"record: got {record!r}; allowed: {{bags: true|false}}")
    out = tuple(Case(cid, i, ov, tag_of[cid]) for i, (cid, ov) in enumerate(seen.items()))
    return CampaignSpec(name, base, out, tuple(axes), variants, dict(scoring),
                        bool(record.get("bags", False)), float(rate),
                        str(data.get("description", "")), cpu_s,
                        dict(describe_day(day), hours=traffic_spec(traffic).hours)
                        if day is not None else None)


def _day_cases(base: str, name: str, points: list, day: list) -> tuple[list, list]:
    """Each point of the axes with each train of the day: the train, its speed and the
    distance that carries it past the site set on the point's overrides."""
    from ..model.consist import train_from_mapping
    from ..model.passage_plan import train_distance_m
    cases, tags = [], []
    for ov in points:
        try:
            sc = load_scenario(base, ov)
        except ScenarioError as exc:
            raise ScenarioError(f"campaign {name!r}, case {json.dumps(ov)}: {exc}") from None
        if sc.train is None:
            raise ScenarioError(f"base: got {base!r}, a scenario of one truck; allowed with "
                                f"traffic: a train's scenario (train: ..., e.g. "
                                f"unit_train_100), whose site and start the day's trains take")
        for t in day:
            run = dict(ov, train=t.train, speed_kmh=t.speed_kmh)
            need = train_distance_m(sc, train_from_mapping(t.train, t.train["name"]))
            run["distance_m"] = math.ceil(need * 10) / 10 + 1.0
            cases.append(run)
            tags.append(t.tags())
    return cases, tags


def run_case(spec: CampaignSpec, case: Case, bag_dir: Optional[str] = None) -> dict:
    """Run one case once and score every detector variant of the spec on its passage
    against the same truth: {'rows': [one dict a wheel (and phantom) a detector], 'meta':
    {...}}. Pure function of its inputs (the worker's entry point). In memory: the samples
    go from the kernel to the detectors as arrays, never through message encoders."""
    from ..evaluation.truth import scoring_params
    t0, c0 = time.perf_counter(), time.process_time()
    sc = load_scenario(spec.base, case.overrides)
    scoring = scoring_params(spec.scoring)
    dets = [(v, v.spec()) for v in spec.detectors]
    if sc.train is not None:
        run = _train_arrays(spec, sc)
    else:
        run = _truck_arrays(spec, sc)
    sim_cpu = time.process_time() - c0
    from ..model.site import site_layout
    every = max(1, math.floor(1.0 / (spec.output_rate_hz * sc.dt)))
    run["site"] = site_layout(sc, 1.0 / (every * sc.dt))  # what detectors place circuits by
    rows, det_cpu = _score_variants(dets, run, scoring)
    meta = {"case_id": case.id, "case_index": case.index, "steps": run["steps"],
            "dt_s": run["dt_s"], "kernel": run["kernel"],
            "wall_s": time.perf_counter() - t0, "cpu_s": time.process_time() - c0,
            "sim_cpu_s": sim_cpu, "detect_cpu_s": sum(det_cpu.values()),
            "speed_kmh": sc.speed_kmh,
            "true_peak_kn_any": run["true_peak_kn_any"]}
    if bag_dir is not None:
        from msg_adapters.bag import BagWriter

        from .train_service import service_for
        service_for(sc, output_rate_hz=spec.output_rate_hz,
                    wall_clock_diagnostics=False).run([BagWriter(bag_dir)])
    return {"rows": rows, "meta": meta}


def _score_variants(dets, run: dict, scoring) -> tuple[list, dict]:
    """Every detector variant on the run's crib samples, scored against its truth wheels."""
    from ..evaluation.scoring import score
    from ..wayside.detect_arrays import detect_arrays
    from ..wayside.impact_detector import DetectorParams
    rows, cpu = [], {}
    for v, ds in dets:
        c1 = time.process_time()
        passages = []
        if run["cribs"] and run["t"].size:
            params = ds.params if isinstance(ds.params, DetectorParams) else DetectorParams()
            passages, _ = detect_arrays(run["t"], run["loads"], run["acc"], run["cribs"],
                                        params, ds, run.get("site"))
        for r in score(passages, run["wheels"], run["key_of"], scoring):
            r["detector"] = v.label
            r["detector_name"] = v.name
            r.update({f"detector.{k}": val for k, val in v.swept})
            rows.append(r)
        cpu[v.label] = time.process_time() - c1
    return rows, cpu


def _truck_arrays(spec: CampaignSpec, sc) -> dict:
    """One truck's run: the crib samples (through the instruments where enabled), the
    contact forces and the truth wheels."""
    from ..evaluation.scoring import truck_wheel_key
    from ..evaluation.wheels import scenario_wheels, truck_truth
    from ..stepping.simulation import Simulation
    from ..wayside.instrument import site_instruments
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
    t = data.get("t", np.zeros(0))
    wheels = (truck_truth(scenario_wheels(sc), t, data["contact_force"],
                          sim.system.static_loads) if data and sc.sensors else [])
    out = {"cribs": cribs, "t": t, "wheels": wheels, "key_of": truck_wheel_key,
           "steps": done, "dt_s": sim.dt, "kernel": sim.kernel,
           "true_peak_kn_any": float(sim.peak_force.max()) / 1e3}
    if cribs and data:
        out["loads"] = np.stack([data[f"sensor.{c}.force"] for c in cribs], 1)
        out["acc"] = np.stack([data[f"sensor.{c}.acceleration"] for c in cribs], 1)
    return out


def _train_arrays(spec: CampaignSpec, sc) -> dict:
    """A train's passage by groups: the site's sums (through the instruments where enabled),
    the truth wheels and the AEI reader's consist that names the detected wheels."""
    from ..evaluation.wheels import train_truth
    from ..wayside.aei import AxleNames
    from .train_service import TrainService
    svc = TrainService(sc, output_rate_hz=spec.output_rate_hz, wall_clock_diagnostics=False,
                       encoders=False)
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
    names = AxleNames()
    for _, v in svc.aei_events():
        names.add(v)
    out = {"cribs": cribs, "t": np.concatenate(t) if t else np.zeros(0),
           "wheels": train_truth(sc, truths), "key_of": names.key,
           "steps": svc.passage.steps, "dt_s": sc.dt,
           "kernel": sc.integrator.resolved_kernel(),
           "true_peak_kn_any": max([w.peak_n for w in truths], default=0.0) / 1e3}
    if cribs and t:
        out["loads"], out["acc"] = np.concatenate(loads), np.concatenate(acc)
    return out
