"""Trains: a consist of cars, each on two trucks, and the defects of its wheels.

The model is the paper's 10-DOF vehicle per truck: each truck carries half of its car's body
(mass and roll), its own two wheelsets and two sideframes. What that leaves out: the car
body's pitch and bending, and the coupler forces. For wheel/rail impact neither matters: the
impact lasts milliseconds and is decided by the unsprung wheelset, the contact and the track,
while the body's pitch (about 1-2 Hz) and the couplers only redistribute the static load
between trucks, which each truck's half-body mass already fixes.

Wheels are addressed as wayside systems report them: car (1 = the leading car), axle 1-4
within the car (1 = its leading axle in the direction of travel), side left/right. Axles 1-2
are the car's leading truck (its wheelsets w1, w2), 3-4 the trailing one. Chainages are
measured from the leading coupler face of the train at the start, negative behind it.

This module knows nothing of the stepping or of ROS: it turns a consist (YAML or built-in)
into a validated, frozen :class:`Train`, lists its trucks with their vehicle parameters and
defects (:meth:`Train.trucks`), and draws a seeded random defect population.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Mapping, Optional

import numpy as np

from .defects import (DEFECT_TYPES, WHEEL_DEFECTS, parse_defect, tread_interval,
                      tread_overlap)
from .errors import ScenarioError
from .params import VehicleParams
from .schema import build, param
from .yaml_input import load_yaml_file

__all__ = ["CarType", "Car", "DefectPopulation", "Train", "TruckSpec", "load_train",
           "builtin_trains", "CAR_TYPES", "LB_KG", "TRAIN_DIR"]

TRAIN_DIR = Path(__file__).parents[1] / "trains"
LB_KG = 0.45359237
FT_M = 0.3048
SIDES = ("left", "right")


@dataclass(frozen=True, kw_only=True)
class CarType:
    """A freight car: its length, truck centres and weights. The truck's own masses
    (wheelsets, sideframes) and suspensions are the paper's (VehicleParams defaults)."""

    name: str = param(doc="car type name")
    length_over_couplers_m: float = param(gt=0, unit="m", doc="length over the coupler "
                                          "pulling faces")
    truck_centres_m: float = param(gt=0, unit="m", doc="distance between the truck centres")
    light_weight_kg: float = param(gt=0, unit="kg", doc="empty car, trucks included")
    gross_rail_load_kg: float = param(gt=0, unit="kg", doc="loaded car, trucks included")
    source: str = param("", doc="where the numbers come from")

    def truck_mass_kg(self) -> float:
        v = VehicleParams()
        return 2 * v.wheelset_mass_kg + 2 * v.sideframe_mass_kg

    def half_body_mass_kg(self, total_kg: float) -> float:
        """Half of the car body (everything above the primary suspension, bolsters and
        lading included) of a car of ``total_kg``."""
        return (total_kg - 2 * self.truck_mass_kg()) / 2


#: Built-in car types. coal_286k: a 286,000 lb GRL aluminium coal hopper, 53 ft 1 in over the
#: couplers, load limit 236,600 lb (so 49,400 lb light), as MRC Rail lists its coal hoppers
#: (mrc-rail.com/project/coal-hopper); truck centres 40 ft 6 in are an assumption (typical of
#: 53 ft coal cars; not in that listing). paper_car: the paper's vehicle (Appendix A: half
#: body 56,900 kg) on the same car dimensions.
CAR_TYPES = {
    "coal_286k": CarType(
        name="coal_286k", length_over_couplers_m=(53 + 1 / 12) * FT_M,
        truck_centres_m=40.5 * FT_M, light_weight_kg=49_400 * LB_KG,
        gross_rail_load_kg=286_000 * LB_KG,
        source="MRC Rail coal hopper listing (53 ft 1 in, GRL 286,000 lb, load limit 236,600 "
               "lb); truck centres 40 ft 6 in assumed"),
    "paper_car": CarType(
        name="paper_car", length_over_couplers_m=(53 + 1 / 12) * FT_M,
        truck_centres_m=40.5 * FT_M, light_weight_kg=49_400 * LB_KG,
        gross_rail_load_kg=2 * 56_900 + 2 * (2 * 1300 + 2 * 500),
        source="paper Appendix A (half car body 56,900 kg); dimensions as coal_286k"),
}


@dataclass(frozen=True, kw_only=True)
class Car:
    """One car of the consist."""

    type: str = param("coal_286k", choices=tuple(CAR_TYPES), doc="car type")
    load: str = param("loaded", choices=("loaded", "empty"),
                      doc="'loaded' (the gross rail load) or 'empty' (the light weight)")
    mass_kg: Optional[float] = param(None, gt=0, unit="kg", doc="the car's total mass, "
                                     "trucks included, instead of load")

    def total_mass_kg(self) -> float:
        ct = CAR_TYPES[self.type]
        if self.mass_kg is not None:
            return self.mass_kg
        return ct.gross_rail_load_kg if self.load == "loaded" else ct.light_weight_kg


@dataclass(frozen=True, kw_only=True)
class DefectPopulation:
    """A seeded random population of wheel defects over the whole train. Each wheel draws
    independently: a flat with probability flat_fraction (length uniform in flat_length_m,
    fresh), shelling with shelling_fraction, out-of-round with out_of_round_fraction; the
    position on the tread is uniform. Off when all fractions are 0."""

    seed: int = param(0, ge=0, unit="-", doc="random seed")
    flat_fraction: float = param(0.0, ge=0, le=1, unit="-", doc="share of wheels with a flat",
                                 source="assumption: off; ~1-2 % of wheels in service carry a "
                                        "detectable flat")
    flat_length_m: tuple[float, ...] = param((0.02, 0.08), gt=0, le=0.2, unit="m",
                                             doc="range [min, max] of flat lengths")
    shelling_fraction: float = param(0.0, ge=0, le=1, unit="-", doc="share with shelling")
    shelling_depth_m: tuple[float, ...] = param((0.2e-3, 1.0e-3), gt=0, le=0.01, unit="m",
                                                doc="range [min, max] of shelling depths")
    out_of_round_fraction: float = param(0.0, ge=0, le=1, unit="-",
                                         doc="share with an out-of-round (eccentric) wheel")
    out_of_round_amplitude_m: tuple[float, ...] = param((0.1e-3, 0.5e-3), gt=0, le=5e-3,
                                                        unit="m", doc="range of radius "
                                                        "amplitudes (first order)")

    def check(self, path: str) -> None:
        check_draws(self, path, ("flat_length_m", "shelling_depth_m",
                                 "out_of_round_amplitude_m"), "the fractions")

    def draw(self, n_cars: int, circumference_m: float) -> list[dict]:
        """The population as consist defect mappings, reproducible from ``seed``."""
        rng = np.random.default_rng(self.seed)
        out = []
        cuts = np.cumsum([self.flat_fraction, self.shelling_fraction,
                          self.out_of_round_fraction])
        for car in range(1, n_cars + 1):
            for axle in range(1, 5):
                for side in SIDES:
                    u, pos, size = rng.random(3)  # always three draws: stable streams
                    where = {"car": car, "axle": axle, "side": side}
                    at = float(pos * circumference_m)
                    if u < cuts[0]:
                        lo, hi = self.flat_length_m
                        out.append({**where, "type": "wheel_flat", "shape": "fresh",
                                    "length_m": lo + size * (hi - lo), "first_contact_m": at})
                    elif u < cuts[1]:
                        lo, hi = self.shelling_depth_m
                        out.append({**where, "type": "wheel_shelling",
                                    "depth_m": lo + size * (hi - lo), "first_contact_m": at})
                    elif u < cuts[2]:
                        lo, hi = self.out_of_round_amplitude_m
                        out.append({**where, "type": "out_of_round", "orders": [1],
                                    "amplitudes_m": [lo + size * (hi - lo)],
                                    "phases_deg": [float(pos * 360.0)]})
        return out


def check_draws(spec, path: str, ranges: tuple, what: str) -> None:
    """A seeded draw's spec: each of ``ranges`` a [min, max] pair, and its flat, shelling and
    out-of-round fractions (``what`` names them in the message) adding to at most 1."""
    for name in ranges:
        lo_hi = getattr(spec, name)
        if len(lo_hi) != 2 or lo_hi[0] > lo_hi[1]:
            raise ScenarioError(f"{path}.{name}: got {list(lo_hi)}; allowed: [min, max] "
                                f"with min <= max")
    total = spec.flat_fraction + spec.shelling_fraction + spec.out_of_round_fraction
    if total > 1:
        raise ScenarioError(f"{path}: {what} add to {total:g}; allowed: <= 1 (a wheel draws "
                            f"at most one defect)")


@dataclass(frozen=True)
class TruckSpec:
    """One truck of the train, as the single-truck model needs it."""

    car: int                  # 1-based
    truck: int                # 1 leading, 2 trailing within the car
    centre_m: float           # chainage of the truck centre at the start (m, <= 0)
    vehicle: VehicleParams    # the paper's truck with this car's half body
    defects: tuple            # wheel defects with wheel = w1_left ... w2_right

    def axle(self, wheelset: int) -> int:
        """The car's axle number (1-4) of this truck's wheelset 1 or 2."""
        return 2 * (self.truck - 1) + wheelset


@dataclass(frozen=True)
class Train:
    name: str
    description: str
    cars: tuple
    defects: tuple            # ((car, axle, side), defect) pairs, defect.wheel placeholder
    population: Optional[DefectPopulation]

    @property
    def n_cars(self) -> int:
        return len(self.cars)

    def car_type(self, i: int) -> CarType:
        return CAR_TYPES[self.cars[i - 1].type]

    def length_m(self) -> float:
        return sum(CAR_TYPES[c.type].length_over_couplers_m for c in self.cars)

    def car_front_m(self, i: int) -> float:
        """Chainage of car i's leading coupler face at the start."""
        return -sum(CAR_TYPES[c.type].length_over_couplers_m for c in self.cars[:i - 1])

    def trucks(self) -> list[TruckSpec]:
        """Every truck, leading first, with its vehicle parameters and wheel defects."""
        out = []
        for i, car in enumerate(self.cars, start=1):
            ct = CAR_TYPES[car.type]
            half = ct.half_body_mass_kg(car.total_mass_kg())
            vehicle = replace(VehicleParams(), car_body_mass_kg=half)
            lead = self.car_front_m(i) - (ct.length_over_couplers_m - ct.truck_centres_m) / 2
            for truck, centre in ((1, lead), (2, lead - ct.truck_centres_m)):
                mine = []
                for (c, axle, side), d in self.defects:
                    if c == i and (axle + 1) // 2 == truck:
                        ws = 1 if axle % 2 else 2
                        mine.append(replace(d, wheel=f"w{ws}_{side}"))
                out.append(TruckSpec(i, truck, centre, vehicle, tuple(mine)))
        return out

    def check_run(self, distance_m: float, site_m: float, margin_m: float = 5.0) -> None:
        """The run must carry the whole train past the site: its last axle beyond it."""
        need = site_m + self.length_m() + margin_m
        if distance_m < need:
            raise ScenarioError(f"distance_m: got {distance_m:g}; allowed: >= {need:.1f} m for "
                                f"this train ({self.n_cars} cars, {self.length_m():.1f} m) to "
                                f"pass the site at {site_m:g} m (+{margin_m:g} m)")


def _wheel_key(d: Mapping, path: str, n_cars: int) -> tuple[int, int, str]:
    for key in ("car", "axle", "side"):
        if key not in d:
            raise ScenarioError(f"{path}.{key}: missing; a train's wheel defect names its "
                                f"wheel as car (1-{n_cars}), axle (1-4) and side (left, right)")
    car, axle, side = d["car"], d["axle"], d["side"]
    if isinstance(car, bool) or not isinstance(car, int) or not 1 <= car <= n_cars:
        raise ScenarioError(f"{path}.car: got {car!r}; allowed: an integer 1-{n_cars} (the "
                            f"train's cars, 1 = the leading car)")
    if isinstance(axle, bool) or not isinstance(axle, int) or not 1 <= axle <= 4:
        raise ScenarioError(f"{path}.axle: got {axle!r}; allowed: 1-4 (the car's axles, 1 = "
                            f"its leading axle)")
    if side not in SIDES:
        raise ScenarioError(f"{path}.side: got {side!r}; allowed: left, right")
    return car, axle, side


def train_from_mapping(data: Mapping, name: str = "train") -> Train:
    if not isinstance(data, Mapping):
        raise ScenarioError(f"train {name!r}: expected a mapping with 'cars'")
    unknown = set(data) - {"name", "description", "cars", "defects", "population"}
    if unknown:
        raise ScenarioError(f"train {name!r}: unknown keys {sorted(unknown)}; allowed: "
                            f"name, description, cars, defects, population")
    name = str(data.get("name", name))
    cars_in = data.get("cars")
    if not isinstance(cars_in, list) or not cars_in:
        raise ScenarioError(f"cars: got {cars_in!r}; allowed: a non-empty list of cars "
                            f"({{type: ..., load: ...}}, or {{repeat: N, ...}})")
    cars = []
    for i, c in enumerate(cars_in):
        path = f"cars[{i}]"
        if not isinstance(c, Mapping):
            raise ScenarioError(f"{path}: got {c!r}; expected a mapping")
        c = dict(c)
        n = c.pop("repeat", 1)
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= 1000:
            raise ScenarioError(f"{path}.repeat: got {n!r}; allowed: an integer 1-1000")
        car = build(Car, c, path)
        ct = CAR_TYPES[car.type]
        lo, hi = 2 * ct.truck_mass_kg(), 1.1 * ct.gross_rail_load_kg
        if car.mass_kg is not None and not lo < car.mass_kg <= hi:
            raise ScenarioError(f"{path}.mass_kg: got {car.mass_kg:g}; allowed for a "
                                f"{car.type}: {lo:g} < mass <= {hi:g} kg (its two trucks; "
                                f"1.1x its gross rail load)")
        cars += [car] * n
    pop = None
    if data.get("population") is not None:
        pop = build(DefectPopulation, data["population"], "population")
    R = VehicleParams().wheel_radius_m
    circ = 2 * math.pi * R
    raw = list(data.get("defects") or [])
    if pop is not None:
        raw += pop.draw(len(cars), circ)
    defects, taken = [], {}
    for i, d in enumerate(raw):
        path = f"defects[{i}]"
        if not isinstance(d, Mapping):
            raise ScenarioError(f"{path}: got {d!r}; expected a mapping")
        key = _wheel_key(d, path, len(cars))
        body = {k: v for k, v in d.items() if k not in ("car", "axle", "side")}
        cls = DEFECT_TYPES.get(body.get("type")) if isinstance(body.get("type"), str) else None
        if cls is not None and cls not in WHEEL_DEFECTS:
            raise ScenarioError(f"{path}.type: got {d.get('type')!r}; allowed on a train's "
                                f"wheel: wheel_flat, wheel_shelling, out_of_round, "
                                f"wheel_roughness (rail defects belong to the track)")
        body["wheel"] = "w1_left"  # placeholder: the truck's wheel is set by Train.trucks
        defect = parse_defect(body, path)
        here = tread_interval(defect, circ)
        for j, other in taken.get(key, []):
            there = tread_interval(other, circ)
            if here is not None and there is not None and tread_overlap(here, there, circ):
                raise ScenarioError(f"{path}: overlaps defects[{j}] on car {key[0]} axle "
                                    f"{key[1]} {key[2]} (tread {here[0]:.3f}-{here[1]:.3f} m "
                                    f"and {there[0]:.3f}-{there[1]:.3f} m of "
                                    f"{circ:.3f} m); allowed: defects apart on one wheel")
        taken.setdefault(key, []).append((i, defect))
        defects.append((key, defect))
    return Train(name=name, description=str(data.get("description", "")), cars=tuple(cars),
                 defects=tuple(defects), population=pop)


def builtin_trains() -> list[str]:
    return sorted(p.stem for p in TRAIN_DIR.glob("*.yaml"))


def load_train(source: str | Path) -> Train:
    """A built-in train by name, or a YAML file."""
    p = Path(source)
    if not p.suffix:
        cand = TRAIN_DIR / f"{source}.yaml"
        if not cand.is_file():
            raise ScenarioError(f"train {str(source)!r}: not a built-in; built-ins: "
                                f"{', '.join(builtin_trains())}")
        p = cand
    if not p.is_file():
        raise ScenarioError(f"train {str(source)!r}: no such file; built-ins: "
                            f"{', '.join(builtin_trains())}")
    return train_from_mapping(load_yaml_file(p), p.stem)
