"""The wayside site as data: where each sensor stands, on which rail, what a crib circuit
spans. Written into every bag (``wayside/site``) and handed to every detector, so that no
constant of the site lives in detector code: a crib's chainage and gauge length, the rail
mass between its gauges, come from the track the scenario sets.

A crib circuit between sleepers k and k+1 (spacing s) reads the load on the rail between
its two gauge sections, a quarter spacing from each sleeper (``system.crib_operator``):
from k s + s/4 to (k+1) s - s/4, centre (k + 1/2) s, gauge length s/2. No ROS here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Optional

import numpy as np

from .errors import ScenarioError
from .schema import param

__all__ = ["SiteSensor", "SiteLayout", "SiteParams", "SITE_PRESETS", "site_layout",
           "site_from_values", "generated_sensors", "with_preset", "DEFAULT_SITE",
           "wheel_coverage", "strike_circuits", "tread_spans"]

#: built-in sites: crib-circuit zones as wayside detectors in service lay them out
SITE_PRESETS = {
    "short_zone": {
        "values": {"kind": "crib_array", "first_sleeper": 1, "cribs": 6, "rails": "both"},
        "source": "six cribs between sleepers 1 and 7 on each rail: 3.6 m of track, more than "
                  "one 2.873 m wheel circumference (Battelle, US 4,701,866: an instrumented "
                  "length of at least one circumference); its circuits (half a bay each) "
                  "cover 1.82 m of rail, 63 % of a circumference"},
    "wild_long": {
        "values": {"kind": "crib_array", "first_sleeper": 1, "cribs": 12, "rails": "both"},
        "source": "12 crib circuits on each rail covering two wheel revolutions (the RDSO / "
                  "IIT Kanpur WILD, home.iitk.ac.in/~vyas/WILD/transducer.html; commercial "
                  "zones cover one to two revolutions per rail): 7.3 m of track at 0.6069 m; "
                  "its circuits cover 3.64 m of rail, 1.27 circumferences"},
}


@dataclass(frozen=True)
class SiteParams:
    """A site generated from a few numbers (a campaign can sweep them); the scenario's
    ``sensors`` list adds to it, and one of the same name replaces a generated one."""

    preset: str = param("", doc="a built-in site (its values under the ones given here): "
                        + ", ".join(SITE_PRESETS) + "; empty: none",
                        choices=("",) + tuple(SITE_PRESETS))
    kind: str = param("none", doc="none: only the sensors listed; crib_array: a crib circuit "
                      "(with its accelerometer) in each of `cribs` consecutive cribs from "
                      "`first_sleeper`, on `rails`", choices=("none", "crib_array"))
    first_sleeper: int = param(1, ge=0, le=1000, unit="-", doc="the first crib lies between "
                               "this sleeper and the next")
    cribs: int = param(6, ge=1, le=200, unit="-", doc="consecutive cribs instrumented, a rail")
    rails: str = param("both", choices=("both", "left", "right"), doc="instrumented rails")


@dataclass(frozen=True)
class SiteSensor:
    name: str
    kind: str                 # rail, sleeper, crib
    rail: str                 # left, right (a sleeper sensor: both)
    chainage_m: float         # a crib's centre, a rail sensor's place, a sleeper's axis
    sleeper_index: int = 0
    gauge_from_m: Optional[float] = None   # a crib's gauge sections (m of chainage)
    gauge_to_m: Optional[float] = None

    @property
    def gauge_length_m(self) -> float:
        return self.gauge_to_m - self.gauge_from_m if self.kind == "crib" else 0.0


@dataclass(frozen=True)
class SiteLayout:
    sleeper_spacing_m: float
    rail_mass_kg_per_m: float
    sensors: tuple
    sample_rate_hz: float = 0.0   # the acquisition's (outputs') rate; 0: not given
    #: the rail's finite-element length, m (a load within one element outside a crib's
    #: gauge section still reads partly on it; 0: not given, a quarter spacing)
    element_length_m: float = 0.0

    @property
    def element_m(self) -> float:
        return self.element_length_m or self.sleeper_spacing_m / 4

    def circuit_spans(self, rail: str) -> list[tuple[float, float, float, float]]:
        """Each crib circuit of ``rail`` as (from - h, from, to, to + h), m of chainage: a
        static load between its gauge sections reads fully on it, one within an element
        h beyond a section partly, as the section node's cubic shape function
        1 - 3s^2 + 2s^3 (s: the distance over h; the model's crib operator), none beyond."""
        h = self.element_m
        return [(c.gauge_from_m - h, c.gauge_from_m, c.gauge_to_m, c.gauge_to_m + h)
                for c in self.cribs if c.rail == rail]

    def sensor(self, name: str) -> Optional[SiteSensor]:
        return next((s for s in self.sensors if s.name == name), None)

    @property
    def cribs(self) -> tuple:
        return tuple(s for s in self.sensors if s.kind == "crib")

    def crib_chainage(self, name: str) -> float:
        s = self.sensor(name)
        if s is None or s.kind != "crib":
            raise ValueError(f"site: no crib circuit {name!r}; cribs: "
                             f"{', '.join(c.name for c in self.cribs) or 'none'}")
        return s.chainage_m

    def gauge_span(self, name: str) -> tuple[float, float]:
        """A crib's gauge sections' chainages (from, to), m."""
        self.crib_chainage(name)
        s = self.sensor(name)
        return (s.gauge_from_m, s.gauge_to_m)

    def segment_mass_kg(self, name: str) -> float:
        """The rail's mass between a crib's gauge sections."""
        s = self.sensor(name)
        return self.rail_mass_kg_per_m * s.gauge_length_m

    # ---- as key/values (the bag's wayside/site statuses), and back
    def as_values(self) -> list[tuple[str, dict]]:
        out = [("site", {"sleeper_spacing_m": f"{self.sleeper_spacing_m:.17g}",
                         "rail_mass_kg_per_m": f"{self.rail_mass_kg_per_m:.17g}",
                         "sample_rate_hz": f"{self.sample_rate_hz:.17g}",
                         "element_length_m": f"{self.element_length_m:.17g}",
                         "sensors": len(self.sensors)})]
        for s in self.sensors:  # (17 digits: the floats come back exactly)
            v = {"kind": s.kind, "rail": s.rail, "chainage_m": f"{s.chainage_m:.17g}",
                 "sleeper_index": s.sleeper_index}
            if s.kind == "crib":
                v.update(gauge_from_m=f"{s.gauge_from_m:.17g}",
                         gauge_to_m=f"{s.gauge_to_m:.17g}")
            out.append((s.name, v))
        return out


def with_preset(site: Mapping) -> dict:
    """A ``site:`` mapping with its preset's values under the ones given."""
    site = dict(site)
    name = site.get("preset") or ""
    if name:
        if name not in SITE_PRESETS:
            raise ScenarioError(f"site.preset: got {name!r}; allowed: "
                                f"{', '.join(SITE_PRESETS)}")
        site = {**SITE_PRESETS[name]["values"], **site}
    return site


def generated_sensors(site: SiteParams) -> list[dict]:
    """The sensors ``site`` stands for, as ``sensors:`` entries (crib_<k>_<rail>)."""
    if site.kind == "none":
        return []
    rails = ("left", "right") if site.rails == "both" else (site.rails,)
    return [{"name": f"crib_{k}_{r}", "kind": "crib", "rail": r, "sleeper_index": k}
            for r in rails for k in range(site.first_sleeper, site.first_sleeper + site.cribs)]


def site_layout(scenario, sample_rate_hz: float = 0.0) -> SiteLayout:
    """The site of ``scenario``: its sensors placed on its track, sampled at
    ``sample_rate_hz`` (the service's output rate)."""
    sp = scenario.track.sleeper.spacing_m
    r = scenario.track.rail
    sensors = []
    for s in scenario.sensors:
        if s.kind == "crib":
            k = s.sleeper_index
            sensors.append(SiteSensor(s.name, "crib", s.rail, (k + 0.5) * sp, k,
                                      k * sp + sp / 4, (k + 1) * sp - sp / 4))
        elif s.kind == "sleeper":
            sensors.append(SiteSensor(s.name, "sleeper", "both", s.sleeper_index * sp,
                                      s.sleeper_index))
        else:
            sensors.append(SiteSensor(s.name, "rail", s.rail, s.chainage_m))
    return SiteLayout(sp, r.mass_per_length, tuple(sensors), float(sample_rate_hz),
                      sp / scenario.track.elements_per_bay)


def site_from_values(statuses: Mapping[str, Mapping]) -> SiteLayout:
    """The layout from the ``wayside/site`` statuses (name -> values)."""
    head = statuses["site"]
    sensors = []
    for name, v in statuses.items():
        if name == "site":
            continue
        crib = v["kind"] == "crib"
        sensors.append(SiteSensor(name, v["kind"], v["rail"], float(v["chainage_m"]),
                                  int(v.get("sleeper_index", 0)),
                                  float(v["gauge_from_m"]) if crib else None,
                                  float(v["gauge_to_m"]) if crib else None))
    return SiteLayout(float(head["sleeper_spacing_m"]), float(head["rail_mass_kg_per_m"]),
                      tuple(sensors), float(head.get("sample_rate_hz", 0.0)),
                      float(head.get("element_length_m", 0.0)))


def circuit_weight(spans, x: np.ndarray) -> np.ndarray:
    """What a crib circuit reads of a unit static load at chainages ``x`` (m): the largest
    over ``spans`` (``SiteLayout.circuit_spans``, or the same in time or steps)."""
    x = np.asarray(x, dtype=float)
    w = np.zeros(x.shape)
    for p, a, b, q in spans:
        s = np.where(x < a, (a - x) / (a - p), np.where(x > b, (x - b) / (q - b), 0.0))
        here = np.where(s < 1.0, 1.0 - 3.0 * s**2 + 2.0 * s**3, 0.0)
        w = np.maximum(w, here)
    return w


def _default_site() -> SiteLayout:
    """The paper's track (0.6069 m spacing, 67.4 kg/m rail) with cribs 1-6 on both rails:
    what a bag recorded before sites were written into bags was measured on."""
    sp, m = 0.6069, 7850.0 * 85.9e-4
    cribs = [SiteSensor(f"crib_{k}_{side}", "crib", side, (k + 0.5) * sp, k,
                        k * sp + sp / 4, (k + 1) * sp - sp / 4)
             for side in ("left", "right") for k in range(1, 7)]
    return SiteLayout(sp, m, tuple(cribs))


#: for bags without a ``wayside/site`` topic (recorded before it existed)
DEFAULT_SITE = _default_site()


def tread_spans(layout: SiteLayout, rail: str, x0_m: float, distance_m: float,
                circumference_m: float) -> list[tuple[float, float]]:
    """The parts of a wheel's tread (m along it, 0 to the circumference) that rolled over
    the crib circuits of its ``rail`` (their gauge spans), merged: the wheel's contact point
    starting at chainage ``x0_m`` and travelling ``distance_m``; the tread point in contact
    at travel d is d modulo the circumference."""
    C = circumference_m
    spans = []
    for c in layout.cribs:
        if c.rail != rail:
            continue
        a, b = max(c.gauge_from_m - x0_m, 0.0), min(c.gauge_to_m - x0_m, distance_m)
        while a < b:  # split at whole turns of the wheel
            k = math.floor(a / C)
            if (k + 1) * C <= a:  # a/C rounded down across a whole turn
                k += 1
            end = min(b, (k + 1) * C)
            spans.append((a - k * C, end - k * C))
            a = end
    merged: list = []
    for a, b in sorted(spans):
        if merged and a <= merged[-1][1]:
            merged[-1] = (merged[-1][0], max(merged[-1][1], b))
        else:
            merged.append((a, b))
    return merged


def wheel_coverage(layout: SiteLayout, rail: str, x0_m: float, distance_m: float,
                   circumference_m: float) -> float:
    """The fraction of a wheel's circumference that rolled over the crib circuits of its
    ``rail`` (:func:`tread_spans`)."""
    spans = tread_spans(layout, rail, x0_m, distance_m, circumference_m)
    return min(1.0, sum(b - a for a, b in spans) / circumference_m)


def strike_circuits(layout: SiteLayout, rail: str, x0_m: float, distance_m: float,
                    circumference_m: float, first_contact_m: float) -> list[str]:
    """The crib circuits of ``rail`` inside whose gauge span a localised defect struck (its
    centre reaches the contact at travels first_contact_m + k circumference); empty: it
    struck outside every circuit (not observable at this site by a crib circuit)."""
    out = []
    d = first_contact_m
    while d <= distance_m:
        x = x0_m + d
        for c in layout.cribs:
            if c.rail == rail and c.gauge_from_m <= x <= c.gauge_to_m:
                out.append(c.name)
        d += circumference_m
    return out
