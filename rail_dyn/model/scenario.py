"""Scenarios: YAML files (or built-in names) -> a validated, frozen :class:`Scenario`.

A scenario names only what differs from the paper's parameter set (the defaults in
``params.py``). Top-level keys ``speed_kmh``, ``distance_m`` (travel to simulate) and ``dt_s``
(optional: absent or null applies ``dt = 1e-5 s x 54 / V[km/h]``, the reading of eq. 10 that
matches the paper's sentence). Everything is checked before any stepping.
"""

from __future__ import annotations

import copy
import json
import math
import re
import warnings
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Mapping, Optional

from .defects import RAIL_NAMES, WHEEL_DEFECTS, parse_defect, tread_interval, tread_overlap
from .errors import ScenarioError, ScenarioWarning
from .instruments import InstrumentParams
from .contact import DT_CONTACT_FRACTION, half_window, step_limit_s
from .params import ContactParams, IntegratorParams, TrackParams, VehicleParams
from .schema import build, param
from .site import SiteParams, generated_sensors, with_preset
from .yaml_input import builtin_or_path, load_yaml_file

#: ROS 2 name rules for one token (ros2-notes: alphanumerics and '_', no leading digit, no
#: repeated '_'); at most 100 characters
#: a sensor's name's length (a topic token; DDS topic names are at most 256 characters)
MAX_SENSOR_NAME = 64
_NAME = re.compile(r"[A-Za-z][A-Za-z0-9_]{0,99}")

__all__ = ["Scenario", "OutputParams", "Sensor", "load_scenario", "builtin_scenarios",
           "default_dt", "SCENARIO_DIR"]

SCENARIO_DIR = Path(__file__).parents[1] / "scenarios"
DT0_S = 1e-5      # reference step at 54 km/h (paper section 3)
V0_KMH = 54.0
#: the longest wheel flat, m. Measured at 100 km/h: a 0.3 m flat still runs (peak 8.5 static
#: loads), 0.35 m and longer diverge at the landing; 0.2 m leaves a margin and is three times
#: the freight condemning limit (63.5 mm, wayside-detector notes)
MAX_FLAT_LENGTH_M = 0.2


#: integrator.dt_rule 'accuracy': this many times the paper's step (docs/validation.md)
ACCURACY_STEP_FACTOR = 2


def default_dt(speed_kmh: float) -> float:
    """dt = dt0 * 54 / V: shorter steps at higher speed, as the paper's text says (eq. 10 as
    printed, dt0 * V / 54, contradicts its own sentence; see model notes)."""
    return DT0_S * V0_KMH / speed_kmh


@dataclass(frozen=True)
class OutputParams:
    rate_hz: Optional[float] = param(None, gt=0, unit="Hz", doc="output sample rate in "
                                     "simulated time; null: every step", source="")
    sleepers: bool = param(True, doc="record pad/ballast forces and displacements of every "
                           "sleeper in the window")


@dataclass(frozen=True, kw_only=True)
class Sensor:
    """A virtual wayside sensor fixed to the ground."""

    name: str = param(doc="sensor name (used in outputs and topic names)")
    kind: str = param(doc="'rail': displacement and acceleration of a rail at a chainage; "
                      "'sleeper': rail-seat displacements and forces of a sleeper; 'crib': a "
                      "crib shear circuit on one rail between sleeper_index and the next "
                      "sleeper: the vertical load on the rail between its two gauge sections "
                      "(a quarter spacing from each sleeper) and the rail acceleration at the "
                      "crib's centre (an accelerometer in the crib)",
                      choices=("rail", "sleeper", "crib"))
    rail: str = param("left", choices=RAIL_NAMES, doc="rail of a 'rail' or 'crib' sensor")
    chainage_m: float = param(0.0, unit="m", doc="chainage of a 'rail' sensor")
    sleeper_index: int = param(0, unit="-", doc="ground index of a 'sleeper' sensor's sleeper "
                               "(sleeper k lies at chainage k x spacing); a 'crib' lies "
                               "between this sleeper and the next")


@dataclass(frozen=True)
class Scenario:
    name: str = param("custom", doc="scenario name")
    description: str = param("", doc="free text")
    speed_kmh: float = param(54.0, gt=0, le=500, unit="km/h", doc="vehicle speed V")
    distance_m: float = param(3.0, gt=0, le=1e5, unit="m", doc="travel to simulate")
    dt_s: Optional[float] = param(None, gt=0, le=1e-4, unit="s", doc="time step; null: "
                                  "integrator.dt_rule's (the paper's 1e-5 x 54 / V[km/h] by "
                                  "default)", source="paper section 3, eq. 10")
    vehicle_start_m: float = param(0.0, unit="m", doc="chainage of the leading wheelset at t=0 "
                                   "(sleeper 0 is at chainage 0)")
    vehicle: VehicleParams = param(default_factory=VehicleParams, doc="vehicle")
    track: TrackParams = param(default_factory=TrackParams, doc="track")
    site: SiteParams = param(default_factory=SiteParams, doc="the wayside site: crib circuits "
                             "generated from a few numbers or a built-in preset (model/site.py); "
                             "the sensors list adds to them")
    contact: ContactParams = param(default_factory=ContactParams, doc="contact")
    integrator: IntegratorParams = param(default_factory=IntegratorParams, doc="integrator")
    output: OutputParams = param(default_factory=OutputParams, doc="outputs")
    instruments: InstrumentParams = param(
        default_factory=InstrumentParams, doc="the wayside sensors' instrument chain: noise, "
        "ADC, anti-aliasing, calibration (model/instruments.py); off by default")
    defects: tuple = param((), doc="wheel and rail defects (list of mappings with 'type')")
    sensors: tuple = param((), doc="wayside sensors (list of mappings with 'kind')")
    train: Optional[str] = param(None, doc="a whole train past the site instead of the one "
                                 "truck: a built-in train (rail_dyn/trains: short_mixed_5, "
                                 "unit_train_100), a train YAML file or a consist mapping "
                                 "in place (as a train file holds); vehicle_start_m is "
                                 "then its leading axle's chainage at t=0, distance_m must "
                                 "carry its last axle past the sensors, and wheel defects "
                                 "are the train's (car/axle/side)")
    train_defect_reach_m: float = param(
        8.0, ge=0, le=20, unit="m",
        doc="a train's groups of trucks whose wheels carry a flat or shelling are simulated "
            "from this far before the site to this far past it (others: 1 m), in a window "
            "that holds the whole site meanwhile, so that the rail waves of impacts that "
            "far away reach the sensors; 0: as the other groups",
        source="measured: an 80 mm flat striking 2.4 and 5.3 m before the site moved a "
               "crib's reading by 40 % of its peak when left out (docs/trains.md); 8 m is "
               "the site's influence-line reach (stepping/site_statics.REACH_M)")

    def load_train(self):
        """The scenario's :class:`~rail_dyn.model.consist.Train` (None without one)."""
        if self.train is None:
            return None
        from .consist import load_train, train_from_mapping
        if self.train.lstrip().startswith("{"):  # a consist given in place
            data = json.loads(self.train)
            return train_from_mapping(data, str(data.get("name", "train")))
        return load_train(self.train)

    # ---- derived values
    @property
    def speed(self) -> float:
        """Speed in m/s."""
        return self.speed_kmh / 3.6

    @property
    def dt(self) -> float:
        """Time step (s), rounded to a whole nanosecond so that time = step x dt is exact.
        Default: ``integrator.dt_rule``'s (the paper's rule, or ACCURACY_STEP_FACTOR times
        it), at most the contact's stability limit (``contact.step_limit_s``, which the
        paper's rule exceeds only below about 9 km/h)."""
        dt = (self.dt_s if self.dt_s is not None
              else min(self.rule_dt(), self._step_limit_s()))
        return max(1, round(dt * 1e9)) * 1e-9

    def rule_dt(self) -> float:
        """The step ``integrator.dt_rule`` gives at this speed, before the stability limit."""
        k = ACCURACY_STEP_FACTOR if self.integrator.dt_rule == "accuracy" else 1
        return k * default_dt(self.speed_kmh)

    @property
    def dt_ns(self) -> int:
        return round(self.dt * 1e9)

    def _step_limit_s(self) -> float:
        return step_limit_s(self.vehicle, self.contact, self.track)

    def wheel_defects(self, wheel: str) -> list:
        if self.track.single_rail:  # by symmetry: the left wheel's defects on both
            wheel = wheel.replace("_right", "_left")
        return [d for d in self.defects if isinstance(d, WHEEL_DEFECTS) and d.wheel == wheel]

    def rail_defects(self, rail: str) -> list:
        if self.track.single_rail:
            rail = "left"
        return [d for d in self.defects if not isinstance(d, WHEEL_DEFECTS) and d.rail == rail]

    def check(self, path: str = "") -> None:
        if self.train is not None:
            from .passage_plan import plan_train  # (it imports this module's neighbours)
            plan_train(self, self.load_train(), 1)
        R = self.vehicle.wheel_radius_m
        circ = 2 * math.pi * R
        sp = self.track.sleeper.spacing_m
        if self.track.pad.length_m > sp / 2 + 1e-12:
            raise ScenarioError(f"track.pad.length_m: got {self.track.pad.length_m}; allowed: "
                                f"<= half the sleeper spacing ({sp / 2:g} m, two rail elements)")
        need = math.ceil(self.vehicle.truck_wheelbase_m / sp) + 2 * 4 + 1
        if self.track.window_sleepers < need:
            raise ScenarioError(f"track.window_sleepers: got {self.track.window_sleepers}; "
                                f"allowed: >= {need} (the wheelbase plus 4 sleepers beyond each "
                                f"outer wheel; the paper uses 8)")
        if self.track.rail_centre_distance_m >= self.track.sleeper.length_m:
            raise ScenarioError(f"track.rail_centre_distance_m: got "
                                f"{self.track.rail_centre_distance_m}; allowed: < sleeper length "
                                f"({self.track.sleeper.length_m} m)")
        half = half_window(self.contact, self.defects)
        if half >= sp:
            raise ScenarioError(f"contact.half_window_m: got {half}; "
                                f"allowed: < sleeper spacing ({sp} m)")
        if self.track.elements_per_bay % 4:
            raise ScenarioError(f"track.elements_per_bay: got {self.track.elements_per_bay}; "
                                f"allowed: a multiple of 4 (the sleeper and "
                                f"the crib gauge sections a quarter spacing from it on nodes)")
        if self.track.single_rail:
            if not self.track.sleeper.rigid:
                raise ScenarioError("track.sleeper.rigid: got false with track.single_rail; "
                                    "allowed: true (a single rail sits on half of a rigid "
                                    "sleeper: a bending sleeper couples the two rails)")
            for i, d in enumerate(self.defects):
                side = getattr(d, "wheel", None) or getattr(d, "rail", "")
                if side.endswith("right"):
                    raise ScenarioError(f"defects[{i}]: got {side!r} with track.single_rail; "
                                        f"allowed: the left rail and left wheels (the single "
                                        f"rail; they act on both sides of the symmetric model)")
        for part in ("pad", "ballast"):
            prm = getattr(self.track, part)
            if (prm.loss_factor is None) != (prm.loss_factor_at_hz is None):
                given, missing = (("loss_factor", "loss_factor_at_hz")
                                  if prm.loss_factor is not None
                                  else ("loss_factor_at_hz", "loss_factor"))
                raise ScenarioError(
                    f"track.{part}.{missing}: got null with track.{part}.{given} = "
                    f"{getattr(prm, given)}; allowed: both or neither. A time-stepped model "
                    f"cannot have a loss factor that is the same at every frequency (it is not "
                    f"causal); it uses the viscous damping c = eta k / (2 pi f) that has the "
                    f"loss factor eta at the frequency f = loss_factor_at_hz")
        limit = self._step_limit_s()
        if self.dt > limit:
            raise ScenarioError(
                f"dt_s: got {self.dt:.3g}; allowed: <= {limit:.3g} s for this track and load. "
                f"The wheel/rail contact is explicit between steps: beyond "
                f"{DT_CONTACT_FRACTION:g}/omega_c (omega_c = sqrt(Hertz stiffness / rail element "
                f"mass) = {DT_CONTACT_FRACTION / limit:.4g} rad/s) the forces are wrong and then "
                f"grow without bound; null gives integrator.dt_rule's step (here "
                f"{min(self.rule_dt(), limit):.3g} s)")
        lo = self.vehicle_start_m - self.vehicle.truck_wheelbase_m - 1.0
        hi = self.vehicle_start_m + self.distance_m + 1.0
        taken: dict = {}
        for i, d in enumerate(self.defects):
            where = f"defects[{i}]"
            here = tread_interval(d, circ)
            for j, there in taken.get(getattr(d, "wheel", None), []) if here else ():
                if tread_overlap(here, there, circ):  # as a train's wheels are checked
                    raise ScenarioError(f"{where}: overlaps defects[{j}] on {d.wheel} (tread "
                                        f"{here[0]:.3f}-{here[1]:.3f} m and {there[0]:.3f}-"
                                        f"{there[1]:.3f} m of {circ:.3f} m); allowed: defects "
                                        f"apart on one wheel")
            if here is not None:
                taken.setdefault(d.wheel, []).append((i, here))
            if hasattr(d, "first_contact_m") and not d.first_contact_m < circ:
                raise ScenarioError(f"{where}.first_contact_m: got {d.first_contact_m}; allowed: "
                                    f"0 <= value < wheel circumference ({circ:.4f} m)")
            if hasattr(d, "first_contact_m") and d.first_contact_m > self.distance_m:
                warnings.warn(f"{where}: first contact at {d.first_contact_m:g} m of travel, "
                              f"beyond distance_m = {self.distance_m:g} m: the run never reaches "
                              f"this defect", ScenarioWarning, stacklevel=2)
            if hasattr(d, "length_m") and hasattr(d, "first_contact_m") \
                    and not d.length_m < min(R, 2 * (half - 0.005)):
                raise ScenarioError(f"{where}.length_m: got {d.length_m}; allowed: < "
                                    f"{min(R, 2 * half - 0.01):g} m (wheel "
                                    f"radius; contact window, contact.half_window_m)")
            if d.type == "wheel_flat" and d.length_m > MAX_FLAT_LENGTH_M:
                raise ScenarioError(f"{where}.length_m: got {d.length_m}; allowed: <= "
                                    f"{MAX_FLAT_LENGTH_M:g} m (the model diverges at the landing "
                                    f"of flats from 0.35 m; freight wheels are condemned at "
                                    f"63.5 mm)")
            if getattr(d, "depth_m", 0) >= 0.1 * R and d.type == "wheel_shelling":
                raise ScenarioError(f"{where}.depth_m: got {d.depth_m}; allowed: < {0.1 * R:g} m")
            if hasattr(d, "extent"):
                a, b = d.extent()
                if b < lo or a > hi:
                    raise ScenarioError(f"{where}: rail defect at chainage {a:g}..{b:g} m is "
                                        f"never reached; the wheels cover {lo:g}..{hi:g} m "
                                        f"(vehicle_start_m, distance_m)")
            if d.type == "wheel_roughness" \
                    and d.min_wavelength_m < 2 * self.contact.spring_spacing_m:
                raise ScenarioError(f"{where}.min_wavelength_m: got {d.min_wavelength_m}; "
                                    f"allowed: >= 2 x contact.spring_spacing_m")
        names = [s.name for s in self.sensors]
        for i, n in enumerate(names):  # a name becomes a topic token and a frame id
            if len(n) > MAX_SENSOR_NAME:
                raise ScenarioError(f"sensors[{i}].name: {len(n)} characters; allowed: at most "
                                    f"{MAX_SENSOR_NAME} (it becomes a topic token, "
                                    f"<ns>/wayside/<name>/imu/data_raw, and DDS limits a "
                                    f"topic name to 256)")
            if not _NAME.fullmatch(n) or "__" in n:
                raise ScenarioError(f"sensors[{i}].name: got {n!r}; allowed: letters, digits "
                                    f"and single underscores, starting with a letter (a "
                                    f"ROS 2 name token, e.g. crib_3_left)")
        for i, sn in enumerate(self.sensors):  # the detector locates a crib by its name
            want = f"crib_{sn.sleeper_index}_{sn.rail}"
            if sn.kind == "crib" and sn.name != want:
                raise ScenarioError(f"sensors[{i}].name: got {sn.name!r}; allowed for a crib: "
                                    f"crib_<sleeper_index>_<rail>, here {want!r} (the wayside "
                                    f"detector reads a crib's place from its name)")
        if len(set(names)) != len(names):
            raise ScenarioError(f"sensors: duplicate names in {names}")


def _merge(base: dict, top: dict) -> dict:
    out = dict(base)
    for k, v in top.items():
        out[k] = _merge(out[k], v) if isinstance(v, dict) and isinstance(out.get(k), dict) else v
    return out


def _set_dotted(data: dict, key: str, value: Any) -> None:
    parts = key.split(".")
    for p in parts:
        if p.startswith("-") and p[1:].isdigit():  # Python would count from the end
            raise IndexError(f"list index {p}: allowed: 0, 1, ...")
    node = data
    for i, p in enumerate(parts[:-1]):
        nxt = parts[i + 1]
        if isinstance(node, list):
            p = int(p)
            node = node[p]
            continue
        if p not in node or node[p] is None:
            node[p] = [] if nxt.isdigit() else {}
        node = node[p]
    last = parts[-1]
    if isinstance(node, list):
        node[int(last)] = value
    else:
        node[last] = value


def builtin_scenarios() -> list[str]:
    return sorted(p.stem for p in SCENARIO_DIR.glob("*.yaml"))


def scenario_from_mapping(data: Mapping[str, Any]) -> Scenario:
    data = dict(data)
    defects = data.pop("defects", None) or []
    sensors = data.pop("sensors", None) or []
    if not isinstance(defects, list):
        raise ScenarioError(f"defects: got {defects!r}; expected a list of defects")
    if not isinstance(sensors, list):
        raise ScenarioError(f"sensors: got {sensors!r}; expected a list of sensors")
    train = data.pop("train", None)  # checked with the sensors and defects (below)
    if isinstance(train, Mapping):  # a consist given in place: kept as its canonical JSON
        train = json.dumps(train, sort_keys=True)
    elif train is not None and not isinstance(train, str):
        raise ScenarioError(f"train: got {train!r}; allowed: a built-in train name, a "
                            f"train YAML path or a consist mapping ({{cars: [...], ...}})")
    if isinstance(data.get("site"), Mapping):
        data["site"] = with_preset(data["site"])
    base = build(Scenario, data)
    parsed = tuple(parse_defect(d, f"defects[{i}]") for i, d in enumerate(defects))
    sens = tuple(build(Sensor, s, f"sensors[{i}]") for i, s in enumerate(sensors))
    if base.site.kind != "none":  # generated first; a listed sensor of the same name wins
        listed = {s.name: s for s in sens}
        gen = [build(Sensor, g, "site") for g in generated_sensors(base.site)]
        names = {g.name for g in gen}
        sens = tuple(listed.get(g.name, g) for g in gen) + tuple(
            s for s in sens if s.name not in names)
    sc = replace(base, defects=parsed, sensors=sens, train=train)
    sc.check()
    return sc


def load_scenario(name_or_path: str | Path, overrides: Optional[Mapping[str, Any]] = None
                  ) -> Scenario:
    """Load a built-in scenario by name, or a YAML file, and apply dotted-key overrides.

    ``overrides`` maps dotted keys to values, e.g. ``{"speed_kmh": 160.0,
    "track.ballast.reading": "per_sleeper", "defects.0.length_m": 0.06}``.

    Raises:
        ScenarioError: unknown scenario, unreadable YAML, or any invalid field (the message
            names the field, the value and the allowed range).
    """
    path = builtin_or_path(name_or_path, SCENARIO_DIR)
    if not path.exists():
        raise ScenarioError(f"scenario {str(name_or_path)!r}: no such file or built-in scenario; "
                            f"built-in: {', '.join(builtin_scenarios())}")
    data = load_yaml_file(path)
    if data is None:
        raise ScenarioError(f"scenario {str(path)!r}: empty; allowed: a mapping of scenario "
                            f"fields (an empty one would silently run the defaults)")
    if not isinstance(data, dict):
        raise ScenarioError(f"scenario {str(path)!r}: expected a mapping at the top level")
    data = copy.deepcopy(data)
    data.setdefault("name", path.stem)
    seen = {path.stem}
    while "extends" in data:  # a scenario may build on another: deep merge, lists replaced
        base_name = data.pop("extends")
        if base_name in seen:
            raise ScenarioError(f"extends: {base_name!r} forms a cycle")
        seen.add(base_name)
        base_path = SCENARIO_DIR / f"{base_name}.yaml"
        if not base_path.exists():
            base_path = path.parent / str(base_name)
        if not base_path.exists():
            raise ScenarioError(f"extends: got {base_name!r}; allowed: a built-in scenario "
                                f"({', '.join(builtin_scenarios())}) or a YAML path")
        base = load_yaml_file(base_path) or {}
        if not isinstance(base, dict):
            raise ScenarioError(f"extends: {str(base_path)!r} holds a {type(base).__name__} at "
                                f"its top level; allowed: a scenario (a mapping of fields)")
        data = _merge(base, data)
    for key, value in (overrides or {}).items():
        try:
            _set_dotted(data, key, value)
        except (IndexError, ValueError, TypeError, AttributeError) as exc:
            raise ScenarioError(f"override {key!r}: no such field to set ({exc})") from exc
    return scenario_from_mapping(data)
