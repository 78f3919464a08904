"""ROS parameters of the simulator node, derived from the scenario schema (no rclpy here).

Every scalar scenario field is a parameter named by its dotted key (``speed_kmh``,
``track.ballast.reading``) with the scenario's value as default, its unit and doc as the
description and its bounds as the range; ``defects`` and ``sensors`` are YAML strings.
"""

from __future__ import annotations

import dataclasses
import typing
from dataclasses import dataclass
from typing import Any, Optional

import yaml

from ..model.scenario import Scenario
from ..model.schema import to_mapping

__all__ = ["ParamSpec", "scenario_params", "dataclass_params", "overrides_from", "allowed",
           "NODE_PARAMS", "DETECTOR_NODE_PARAMS"]


@dataclass(frozen=True)
class ParamSpec:
    name: str
    default: Any
    type: str                   # "double", "integer", "bool", "string"
    description: str
    lower: Optional[float] = None
    upper: Optional[float] = None
    choices: Optional[tuple] = None


#: node-level parameters (not scenario fields)
NODE_PARAMS = (
    ParamSpec("scenario", "paper_wheel_flat", "string", "built-in scenario name or YAML path"),
    ParamSpec("output_rate_hz", 10000.0, "double", "output sample rate in simulated time, Hz",
              lower=1.0, upper=1e7),
    ParamSpec("real_time_factor", 0.0, "double", "simulated seconds per wall-clock second "
              "(1.0: real time, 0.1: ten times slower, to watch); 0: as fast as the flow "
              "allows", lower=0.0, upper=100.0),
    ParamSpec("flow", "lockstep", "string", "lockstep: wait for the slowest consumer that "
              "acknowledges its progress on simulator/ack (the impact detector does; "
              "rail_dyn/ros/lockstep.py), so none loses a sample; drop: never wait, a slow "
              "subscriber loses samples and counts them by the gaps in their stamps",
              choices=("lockstep", "drop")),
    ParamSpec("lockstep_timeout_s", 10.0, "double", "stop waiting for a consumer in lock step "
              "that has not advanced for this long (wall clock), with a warning",
              lower=0.1, upper=3600.0),
    ParamSpec("record_bag", "", "string", "bag directory to record to; empty: no bag"),
    ParamSpec("workers", 1, "integer", "a train: processes that run its groups of trucks (the "
              "same messages to the bit as one); one truck: 1", lower=1, upper=256),
    ParamSpec("match_wait_s", 5.0, "double", "before the first sample, wait up to this long "
              "for the subscribers already in the graph to match the publishers (and the graph "
              "to be still for 1 s), so that they get the run from its first sample (volatile "
              "topics); 0: start at once",
              lower=0.0, upper=60.0),
    ParamSpec("foxglove", "", "string", "serve the run live to Foxglove: a WebSocket server "
              "at HOST:PORT (127.0.0.1:8765: this machine only) with every topic the node "
              "publishes and its detector's wayside/impacts; empty: none"),
    ParamSpec("foxglove_wait_s", 0.0, "double", "with foxglove: wait up to this long for a "
              "client to connect before the first sample", lower=0.0, upper=3600.0),
    ParamSpec("min_subscribers", 0, "integer", "within match_wait_s, also wait until at least "
              "this many subscribers have matched a wayside output (rail-dyn wayside passes "
              "the subscribers it sees on the cribs, its detector's among them: they are "
              "subscribed before the simulator starts, and a new participant may not yet see "
              "them in the graph)", lower=0, upper=1000),
)


def _kind(tp) -> str:
    origin = typing.get_args(tp)
    if type(None) in origin:
        tp = [a for a in origin if a is not type(None)][0]
    return {float: "double", int: "integer", bool: "bool", str: "string"}[tp]


def _walk(cls, obj, prefix=""):
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        name = prefix + f.name
        tp = hints[f.name]
        if f.name in ("defects", "sensors"):
            yield ParamSpec(name, yaml.safe_dump(to_mapping(getattr(obj, f.name)),
                                                 default_flow_style=True).strip(),
                            "string", f"{f.metadata.get('doc', '')} (YAML list)")
            continue
        if dataclasses.is_dataclass(tp):
            yield from _walk(tp, getattr(obj, f.name), name + ".")
            continue
        m = f.metadata
        value = getattr(obj, f.name)
        kind = _kind(tp)
        if value is None:  # optional: ROS parameters have no null; 0 / "" means "default"
            value = 0.0 if kind == "double" else ""
        lower = m.get("gt") if m.get("gt") is not None else m.get("ge")
        upper = m.get("lt") if m.get("lt") is not None else m.get("le")
        desc = "; ".join(x for x in (m.get("unit"), m.get("doc"), m.get("source")) if x)
        yield ParamSpec(name, value, kind, desc, lower, upper, m.get("choices"))


#: the detector node's own parameters (besides the detector core's)
DETECTOR_NODE_PARAMS = (
    ParamSpec("simulator_namespace", "", "string", "namespace of the simulator's topics "
              "(absolute, e.g. /rail_dyn); empty: this node's own namespace"),
    ParamSpec("detector", "crib", "string", "the detector: 'crib' (built-in, its parameters "
              "below), 'package.module:Class' or 'path/to/file.py:Class' "
              "(rail_dyn/wayside/detector_plugins.py)"),
    ParamSpec("detector_params", "", "string", "a plugin's parameters as a YAML mapping, "
              "e.g. '{threshold_n: 250000.0}' (the built-in takes its own parameters)"),
)


def allowed(spec: ParamSpec) -> str:
    """What a parameter accepts, in words (for error messages)."""
    kind = {"double": "a double (with a decimal point, e.g. 1.0)", "integer": "an integer",
            "bool": "true or false", "string": "a string"}[spec.type]
    if spec.choices:
        return f"one of {', '.join(spec.choices)}"
    lo = "" if spec.lower is None else f"{spec.lower:g} <= "
    hi = "" if spec.upper is None else f" <= {spec.upper:g}"
    return f"{kind}, {lo}value{hi}" if lo or hi else kind


def dataclass_params(cls, obj=None) -> list[ParamSpec]:
    """One ParamSpec per field of a schema dataclass (e.g. the detector's parameters)."""
    return list(_walk(cls, obj if obj is not None else cls()))


def _optional_names(cls=Scenario, prefix="") -> set[str]:
    """Dotted names of the scenario's optional fields (null in YAML; 0 or '' as parameters)."""
    out = set()
    hints = typing.get_type_hints(cls)
    for f in dataclasses.fields(cls):
        tp = hints[f.name]
        if dataclasses.is_dataclass(tp):
            out |= _optional_names(tp, prefix + f.name + ".")
        elif type(None) in typing.get_args(tp):
            out.add(prefix + f.name)
    return out


def scenario_params(scenario: Scenario) -> list[ParamSpec]:
    """One ParamSpec per scenario field, defaults from ``scenario``."""
    return list(_walk(Scenario, scenario))


def overrides_from(values: dict, scenario: Scenario) -> dict:
    """Parameter values -> load_scenario overrides (only what differs from the scenario)."""
    base = {p.name: p.default for p in scenario_params(scenario)}
    out = {}
    for name, value in values.items():
        if name not in base or value == base[name]:
            continue
        if name in ("defects", "sensors"):
            value = yaml.safe_load(value) or []
        elif name in _optional_names() and value in (0, 0.0, ""):
            value = None
        out[name] = value
    return out
