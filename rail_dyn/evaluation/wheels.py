"""The wheels of a scenario as the scoring names them, with their defects, and for one truck
the times its wheels' contact points are in the measuring zone (a train's passage computes
its own: ``stepping.passage.WheelTruth``).

Names: one truck ``axle_1/left`` ... ``axle_2/right`` (axle 1 leading); a train
``<car>/<axle>/<side>`` (cars from the locomotive end, axles 1-4 within a car).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Optional, Sequence

import numpy as np

from ..model.params import WHEEL_NAMES, VehicleParams
from .truth import DefectTruth, defect_truths

__all__ = ["ScenarioWheel", "scenario_wheels", "truck_key", "truck_truth", "train_truth",
           "circuit_windows", "circuit_peak",
           "wheels_from_values", "truth_from_values"]


@dataclass(frozen=True)
class ScenarioWheel:
    key: str
    side: str
    axle: int
    defects: tuple[DefectTruth, ...]
    car: Optional[int] = None
    zone_enter_s: float = math.nan   # one truck: its contact point enters the zone
    zone_leave_s: float = math.nan
    #: the fraction of its circumference that rolled over its rail's crib circuits (NaN:
    #: not computed, a train's wheels)
    coverage: float = math.nan
    #: per defect: the circuits inside whose gauge span it struck ('' for none: not
    #: observable at this site; None for a distributed defect, or not computed)
    struck_in: tuple = ()
    #: one truck: its rail's crib circuits in time (``circuit_windows``; a train's passage
    #: computes its own)
    circuit_windows_s: tuple = ()
    #: its contact point's chainage at travel 0, m (NaN: not known, a wheel read from a bag)
    start_m: float = math.nan


def truck_key(model_wheel: str) -> str:
    """'w2_right' (the model's name) -> 'axle_2/right'."""
    ws, side = model_wheel.split("_")
    return f"axle_{ws[1:]}/{side}"


def scenario_wheels(scenario) -> list[ScenarioWheel]:
    """Every wheel of the scenario's truck or train, in order of passage (left before right)."""
    if scenario.train is not None:
        return _train_wheels(scenario)
    from ..model.passage_plan import measuring_zone
    from ..model.site import site_layout, strike_circuits, wheel_coverage
    v = scenario.vehicle
    lo, hi = measuring_zone(scenario) if scenario.sensors else (math.nan, math.nan)
    layout = site_layout(scenario)
    circ = 2 * math.pi * v.wheel_radius_m
    out = []
    for name in WHEEL_NAMES:
        axle = int(name[1])
        side = name.split("_")[1]
        off = 0.0 if axle == 1 else -v.truck_wheelbase_m
        here = [d for d in scenario.defects if getattr(d, "wheel", None) == name]
        x0 = scenario.vehicle_start_m + off
        struck = tuple(",".join(strike_circuits(layout, side, x0, scenario.distance_m, circ,
                                                d.first_contact_m))
                       if hasattr(d, "first_contact_m") and layout.cribs else None
                       for d in here)
        out.append(ScenarioWheel(truck_key(name), side, axle,
                                 defect_truths(here, v.wheel_radius_m),
                                 zone_enter_s=(lo - x0) / scenario.speed,
                                 zone_leave_s=(hi - x0) / scenario.speed,
                                 coverage=(wheel_coverage(layout, side, x0, scenario.distance_m,
                                                          circ) if layout.cribs else math.nan),
                                 struck_in=struck,
                                 circuit_windows_s=circuit_windows(layout, side, x0,
                                                                   scenario.speed),
                                 start_m=x0))
    return out


def _train_wheels(scenario) -> list[ScenarioWheel]:
    """A train's wheels; where the scenario has crib circuits, each wheel's coverage and
    where its defects strike, from its chainage in the planned passage (a wheel rolls
    ``d / R`` at travel d from the run's start, whatever group simulates it)."""
    from ..model.passage_plan import truck_groups
    from ..model.site import site_layout, strike_circuits, wheel_coverage
    train = scenario.load_train()
    radius = VehicleParams().wheel_radius_m
    mine: dict = {}
    for (car, axle, side), d in train.defects:
        mine.setdefault((car, axle, side), []).append(d)
    layout = site_layout(scenario)
    circ = 2 * math.pi * scenario.vehicle.wheel_radius_m
    start: dict = {}
    if layout.cribs:
        for g in truck_groups(train):
            for w, off in zip(g.wheels, g.wheel_offsets_m()):
                start[w] = scenario.vehicle_start_m + g.lead_m + off
    far = max((c.gauge_to_m for c in layout.cribs), default=0.0)
    out = []
    for car in range(1, train.n_cars + 1):
        for axle in range(1, 5):
            for side in ("left", "right"):
                here = mine.get((car, axle, side), ())
                x0 = start.get((car, axle, side))
                cover, struck = math.nan, tuple(None for _ in here)
                if x0 is not None:
                    dist = far - x0 + 1.0  # past the last circuit
                    cover = wheel_coverage(layout, side, x0, dist, circ)
                    struck = tuple(",".join(strike_circuits(layout, side, x0, dist, circ,
                                                            d.first_contact_m))
                                   if hasattr(d, "first_contact_m") else None for d in here)
                out.append(ScenarioWheel(f"{car}/{axle}/{side}", side, axle,
                                         defect_truths(here, radius), car, coverage=cover,
                                         struck_in=struck,
                                         start_m=math.nan if x0 is None else x0))
    return out


def circuit_windows(layout, rail: str, x0_m: float, speed_m_s: float) -> tuple:
    """Each crib circuit of its ``rail`` (``SiteLayout.circuit_spans``) in time, s: when a
    wheel whose contact point starts at chainage ``x0_m`` at t = 0 reaches it."""
    return tuple(tuple((x - x0_m) / speed_m_s for x in span)
                 for span in layout.circuit_spans(rail))


def windows_to_text(windows) -> str:
    return ";".join(":".join(f"{x:.9f}" for x in w) for w in windows)


def windows_from_text(text: str) -> tuple:
    return tuple(tuple(float(x) for x in w.split(":")) for w in text.split(";")
                 if w.count(":") == 3)


def circuit_peak(t, force, windows) -> float:
    """What a crib circuit reads at most of this wheel's contact force alone: the largest
    over the samples of force x the circuit's static weight at the wheel's place
    (``model.site.circuit_weight``: 1 between a circuit's gauge sections, falling to 0 over
    the element beyond each; ``windows`` its circuits in time). The truth against which a
    detector's attribution and cross-talk are measured; NaN if it never reached one."""
    from ..model.site import circuit_weight
    w = circuit_weight(windows, np.asarray(t))
    if not (w > 0).any():
        return math.nan
    return float(np.max(np.asarray(force)[w > 0] * w[w > 0]))


def truck_truth(ws: list, t, force, static_loads_n) -> list:
    """One truck's :class:`~rail_dyn.evaluation.scoring.TruthWheel` list from its wheels
    (:func:`scenario_wheels`, or :func:`wheels_from_values` of a bag) and a run's samples
    (``t`` s, ``force`` (S, 4) contact forces N, the model's wheel order): each wheel's
    largest force while its contact point was in the measuring zone."""
    from .scoring import TruthWheel, zone_peaks
    force = np.asarray(force)
    peaks = zone_peaks(np.asarray(t), force, [w.zone_enter_s for w in ws],
                       [w.zone_leave_s for w in ws])
    return [TruthWheel(w.key, w.side, w.axle, float(p), float(n), w.defects,
                       coverage=w.coverage, struck_in=w.struck_in,
                       circuit_peak_n=circuit_peak(t, force[:, i], w.circuit_windows_s))
            for i, (w, p, n) in enumerate(zip(ws, peaks, static_loads_n)) if not math.isnan(p)]


def wheels_from_values(values: dict) -> tuple[list, list]:
    """(ScenarioWheel list, static loads N) of one truck from a bag's
    ``wayside/truth/wheel_defects`` values ({name: values}), in the model's wheel order."""
    from .truth import defects_from_values
    ws, loads = [], []
    for name in WHEEL_NAMES:
        key = truck_key(name)
        v = values.get(key, {})
        found = defects_from_values(v)
        struck = _struck_from_values(v)
        ws.append(ScenarioWheel(key, name.split("_")[1], int(name[1]), found,
                                zone_enter_s=float(v.get("zone_enter_s", "nan")),
                                zone_leave_s=float(v.get("zone_leave_s", "nan")),
                                coverage=float(v.get("coverage", "nan")), struck_in=struck,
                                circuit_windows_s=windows_from_text(
                                    v.get("circuit_windows_s", ""))))
        loads.append(float(v.get("nominal_n", "nan")))
    return ws, loads


def _struck_from_values(v: dict) -> tuple:
    from .truth import defects_from_values
    return tuple(v.get(f"defect_{i}.struck_in") for i in range(len(defects_from_values(v))))


def truth_from_values(defects: dict, train_wheels: Optional[dict] = None,
                      aei: Sequence = (), t=None, force=None) -> tuple[list, object]:
    """(TruthWheel list, passage namer) from what a bag or a live listener received: the
    ``wayside/truth/wheel_defects`` values ({name: values}); a train's
    ``wayside/truth/wheels`` values and AEI events; or one truck's contact forces (``t`` s,
    ``force`` (S, 4) N)."""
    from ..wayside.aei import AxleNames
    from .scoring import TruthWheel, truck_wheel_key
    from .truth import defects_from_values
    if train_wheels:
        wheels = []
        for key, v in train_wheels.items():
            car, axle, side = key.split("/")
            d = defects.get(key, {})
            wheels.append(TruthWheel(key, side, int(axle), float(v["true_peak_n"]),
                                     float(v["nominal_n"]),
                                     defects_from_values(defects.get(key, {})), int(car),
                                     v.get("car_type", ""), v.get("load", ""),
                                     coverage=float(d.get("coverage", "nan")),
                                     struck_in=_struck_from_values(d),
                                     circuit_peak_n=float(v.get("circuit_peak_n", "nan"))))
        wheels.sort(key=lambda w: (w.car, w.axle, w.side))
        names = AxleNames()
        for e in aei:
            names.add(e)
        return wheels, names.key
    ws, loads = wheels_from_values(defects)
    return truck_truth(ws, t, force, loads), truck_wheel_key


def train_truth(scenario, wheel_truths) -> list:
    """A train's TruthWheel list from its passage's ``WheelTruth`` records (the wheels that
    passed the site), with each wheel's defects."""
    from .scoring import TruthWheel
    mine = {w.key: w for w in scenario_wheels(scenario)}
    out = []
    for w in wheel_truths:
        s = mine.get(w.key)
        out.append(TruthWheel(w.key, w.side, w.axle, float(w.peak_n), float(w.nominal_n),
                              s.defects if s else (), w.car, w.car_type, w.load,
                              coverage=s.coverage if s else math.nan,
                              struck_in=s.struck_in if s else (),
                              circuit_peak_n=w.circuit_peak_n))
    return sorted(out, key=lambda w: (w.car, w.axle, w.side))
