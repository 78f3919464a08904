"""A day of traffic at a site: a seeded mix of unit and manifest trains.

A :class:`TrafficSpec` (a campaign's ``traffic:`` block) is drawn into the day's trains, each
a consist mapping as a train file holds (``consist.train_from_mapping``) with its own seeded
defect population, a speed and an arrival time. Trains are drawn until their cars reach
``cars``; the draw is reproducible from ``seed`` alone, and train i's consist, defects and
speed are the same in a 300-car and a 3,000-car day (its arrival time is not).

What the mix leaves out: locomotives (their wheels are not the fleet a wheel impact load
detector screens, and no locomotive type is modelled), car types other than the built-in
ones, and a train's speed changing while it passes the site (a few seconds).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np

from .consist import CAR_TYPES, check_draws
from .schema import build, param

__all__ = ["TrafficSpec", "DayTrain", "traffic_spec", "day_trains", "describe_day"]


@dataclass(frozen=True, kw_only=True)
class TrafficSpec:
    """The day's traffic: how many cars, the mix of trains, their speeds, the wheels'
    defects. Sources: unit trains of 100-120 cars and manifest trains of mixed loads are the
    North American heavy-haul pattern; the fractions and the speed distribution are
    assumptions to change per line."""

    cars: int = param(3000, ge=1, le=100_000, unit="-",
                      doc="cars in the day: trains are drawn until their cars reach this")
    seed: int = param(0, ge=0, unit="-", doc="random seed of the whole day")
    hours: float = param(24.0, gt=0, le=24 * 366, unit="h",
                         doc="the day's length: arrival times are uniform over it")
    unit_fraction: float = param(0.6, ge=0, le=1, unit="-",
                                 doc="share of trains that are unit trains (one car type, all "
                                     "loaded or all empty); the others are manifest trains",
                                 source="assumption: a heavy-haul line")
    unit_cars: tuple[int, ...] = param((100, 120), ge=1, le=1000, unit="-",
                                       doc="[min, max] cars of a unit train (uniform)",
                                       source="assumption: North American unit coal trains")
    manifest_cars: tuple[int, ...] = param((50, 100), ge=1, le=1000, unit="-",
                                           doc="[min, max] cars of a manifest train (uniform)",
                                           source="assumption")
    unit_loaded_fraction: float = param(0.5, ge=0, le=1, unit="-",
                                        doc="share of unit trains that run loaded",
                                        source="a unit train returns empty: half of each")
    manifest_loaded_fraction: float = param(0.7, ge=0, le=1, unit="-",
                                            doc="share of a manifest train's cars loaded "
                                                "(each car drawn)", source="assumption")
    car_type: str = param("coal_286k", choices=tuple(CAR_TYPES),
                          doc="the cars' type (consist.CAR_TYPES)")
    speed_kmh_mean: float = param(70.0, gt=0, le=300, unit="km/h",
                                  doc="mean of the speed's normal distribution",
                                  source="assumption: FRA class 4 track (freight <= 60 mph)")
    speed_kmh_sd: float = param(12.0, ge=0, le=100, unit="km/h",
                                doc="standard deviation of the speed", source="assumption")
    speed_kmh_range: tuple[float, ...] = param((40.0, 97.0), gt=0, le=300, unit="km/h",
                                               doc="[min, max]: the normal truncated to it "
                                                   "(redrawn outside)",
                                               source="assumption; 97 km/h = 60 mph")
    flat_fraction: float = param(0.01, ge=0, le=1, unit="-", doc="share of wheels with a "
                                 "fresh flat", source="assumption: ~1-2 % of wheels in "
                                 "service carry a detectable flat")
    flat_length_m: tuple[float, ...] = param((0.02, 0.08), gt=0, le=0.2, unit="m",
                                             doc="[min, max] of flat lengths (uniform); "
                                                 "63.5 mm is the freight wheel's limit")
    shelling_fraction: float = param(0.005, ge=0, le=1, unit="-",
                                     doc="share of wheels with shelling", source="assumption")
    out_of_round_fraction: float = param(0.01, ge=0, le=1, unit="-",
                                         doc="share of wheels out of round (first order)",
                                         source="assumption")

    def check(self, path: str) -> None:
        check_draws(self, path, ("unit_cars", "manifest_cars", "speed_kmh_range",
                                 "flat_length_m"), "the defect fractions")


def traffic_spec(data: Any, path: str = "traffic") -> TrafficSpec:
    spec = build(TrafficSpec, data, path)
    spec.check(path)
    return spec


@dataclass(frozen=True)
class DayTrain:
    """One train of the day: its place in the day and its consist mapping."""

    index: int                # 0-based, in order of arrival
    kind: str                 # 'unit' or 'manifest'
    n_cars: int
    loaded_cars: int
    speed_kmh: float
    hour: float               # arrival at the site, hours from the day's start
    train: dict               # the consist, as a train file holds it

    def tags(self) -> dict:
        """The train's columns in a campaign's rows."""
        return {"train_index": self.index, "train_kind": self.kind, "cars": self.n_cars,
                "loaded_cars": self.loaded_cars, "hour": self.hour}


def _runs(loads: list[str], car_type: str) -> list[dict]:
    """Consecutive cars of one load as one ``repeat`` entry."""
    out: list[dict] = []
    for load in loads:
        if out and out[-1]["load"] == load:
            out[-1]["repeat"] += 1
        else:
            out.append({"type": car_type, "load": load, "repeat": 1})
    return out


def _speed(rng, s: TrafficSpec) -> float:
    lo, hi = s.speed_kmh_range
    for _ in range(1000):
        v = s.speed_kmh_mean + s.speed_kmh_sd * rng.standard_normal()
        if lo <= v <= hi:
            return round(float(v), 1)
    return round(float(min(max(s.speed_kmh_mean, lo), hi)), 1)


def day_trains(s: TrafficSpec) -> list[DayTrain]:
    """The day's trains, in order of arrival."""
    drawn, total = [], 0
    while total < s.cars:
        # train i's own stream: the same train whatever the day's length
        rng = np.random.default_rng([s.seed, 0, len(drawn)])
        unit = bool(rng.random() < s.unit_fraction)
        lo, hi = s.unit_cars if unit else s.manifest_cars
        n = int(rng.integers(lo, hi + 1))
        if unit:
            loads = ["loaded" if rng.random() < s.unit_loaded_fraction else "empty"] * n
        else:
            loads = ["loaded" if u < s.manifest_loaded_fraction else "empty"
                     for u in rng.random(n)]
        speed = _speed(rng, s)
        pop_seed = int(rng.integers(0, 2**31 - 1))
        drawn.append((unit, n, loads, speed, pop_seed))
        total += n
    hours = np.sort(np.random.default_rng([s.seed, 1]).random(len(drawn)) * s.hours)
    out = []
    for i, ((unit, n, loads, speed, pop_seed), h) in enumerate(zip(drawn, hours)):
        kind = "unit" if unit else "manifest"
        loaded = sum(x == "loaded" for x in loads)
        train = {"name": f"day_{i + 1:03d}_{kind}",
                 "description": f"train {i + 1} of the day: {kind}, {n} cars ({loaded} "
                                f"loaded), {speed:g} km/h, {_clock(float(h))}",
                 "cars": _runs(loads, s.car_type),
                 "population": {"seed": pop_seed, "flat_fraction": s.flat_fraction,
                                "flat_length_m": list(s.flat_length_m),
                                "shelling_fraction": s.shelling_fraction,
                                "out_of_round_fraction": s.out_of_round_fraction}}
        out.append(DayTrain(i, kind, n, loaded, speed, round(float(h), 4), train))
    return out


def _clock(hour: float) -> str:
    h = int(hour) % 24
    m = int(math.floor((hour - int(hour)) * 60))
    return f"{h:02d}:{m:02d}"


def describe_day(trains: list[DayTrain]) -> Mapping[str, Any]:
    """The day in figures (what ``rail-dyn campaign`` says before it starts)."""
    return {"trains": len(trains), "unit": sum(t.kind == "unit" for t in trains),
            "cars": sum(t.n_cars for t in trains),
            "loaded_cars": sum(t.loaded_cars for t in trains),
            "wheels": 8 * sum(t.n_cars for t in trains)}
