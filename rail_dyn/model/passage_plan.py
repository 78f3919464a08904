"""The plan of a train's passage past the wayside site, before any stepping: the
train cut into groups of trucks that share a window, each group's first step and step count,
and every check of the train against the scenario (``stepping/passage.py`` steps the plan;
``Scenario.check`` runs the checks at load time).

Trucks interact through the rails only where their axles are close: the facing trucks of two
coupled cars (axles about 2 m apart) share a window, while the two trucks of one car (facing
axles about 10 m apart, where the rail's static deflection under one wheel has decayed below
1e-3 of its peak) do not. So the train is cut into groups of trucks whose facing axles are
closer than ``group_gap_m``; each group is simulated from ``lead_m`` before the site until
``tail_m`` after its last axle has left it (and read quasi-statically outside that stretch:
``stepping/site_statics.py``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

from .consist import Train, TruckSpec
from .defects import WHEEL_DEFECTS
from .errors import ScenarioError
from .params import WHEEL_NAMES
from .contact import half_window
from .system import TruckPlacement

__all__ = ["Group", "PassagePlan", "plan_train", "train_distance_m", "site_extent",
           "measuring_zone", "truck_groups", "wheel_key", "GROUP_GAP_M", "LEAD_M", "TAIL_M"]

#: facing axles closer than this share a window (coupled cars: ~2 m; one car's trucks ~10 m)
GROUP_GAP_M = 6.0
#: a group is simulated from its leading axle this far before the site (its first sensor)
#: until its trailing axle is this far beyond it (its last). Outside that stretch the
#: sensors read its wheels quasi-statically (``stepping/site_statics.py``: a load cell reads
#: 12-14 % of its peak from a wheel 1 m beyond the site), and it starts rolling
#: (``integrator.start_state``), so neither its start nor its end steps the readings: 1 m
#: keeps them within 0.8 % of one long fixed track's (smooth wheels; 3 m without the
#: quasi-static reading: 2 %), 0.5 m doubles that (docs/trains.md)
LEAD_M = 1.0
TAIL_M = 1.0


def wheel_key(car: int, axle: int, side: str) -> str:
    """A wheel's name as wayside systems report it: ``car/axle/side``, e.g. ``37/3/right``."""
    return f"{car}/{axle}/{side}"


@dataclass(frozen=True)
class Group:
    """Trucks that share one window: ``lead_m`` is the chainage of the group's leading axle
    relative to the train's leading axle (<= 0); ``wheels`` the (car, axle, side) of each
    model wheel (4 a truck, WHEEL_NAMES order)."""
    index: int
    trucks: tuple
    lead_m: float
    placements: tuple
    wheels: tuple

    @property
    def span_m(self) -> float:
        last = self.trucks[-1]
        return -self.placements[-1].offset_m + last.vehicle.truck_wheelbase_m

    def wheel_offsets_m(self):
        """Each model wheel's chainage relative to the group's leading axle (m, <= 0)."""
        return [x for p in self.placements
                for x in (p.offset_m, p.offset_m, p.offset_m - p.vehicle.truck_wheelbase_m,
                          p.offset_m - p.vehicle.truck_wheelbase_m)]

    def wheel_loads_n(self):
        """Each model wheel's static load (N)."""
        return [p.vehicle.static_wheel_load() for p in self.placements for _ in range(4)]


def _lead_axle(t: TruckSpec) -> float:
    return t.centre_m + t.vehicle.truck_wheelbase_m / 2


def truck_groups(train: Train, gap_m: float = GROUP_GAP_M) -> list[Group]:
    """The train's trucks in groups whose facing axles are closer than ``gap_m``."""
    trucks = train.trucks()
    first = _lead_axle(trucks[0])
    runs: list[list[TruckSpec]] = [[trucks[0]]]
    for prev, t in zip(trucks, trucks[1:]):
        gap = (prev.centre_m - prev.vehicle.truck_wheelbase_m / 2) - _lead_axle(t)
        if gap < gap_m:
            runs[-1].append(t)
        else:
            runs.append([t])
    groups = []
    for i, run in enumerate(runs):
        lead = _lead_axle(run[0])
        placements, wheels = [], []
        for t in run:
            # to the nanometre: the same coupling gives the same offsets to the bit wherever
            # it is in the train (not differences of chainages a kilometre long), so the
            # groups' simulations are equal where their trucks are (``Passage.reuse_key``)
            off = round(_lead_axle(t) - lead, 9)
            placements.append(TruckPlacement(t.vehicle, off, t.defects))
            for w in WHEEL_NAMES:
                ws, side = int(w[1]), w.split("_")[1]
                wheels.append((t.car, t.axle(ws), side))
        groups.append(Group(i, tuple(run), lead - first, tuple(placements), tuple(wheels)))
    return groups


def site_extent(scenario) -> tuple[float, float]:
    """Chainages (m) of the site's first and last sensor: what every wheel must pass."""
    a = scenario.track.sleeper.spacing_m
    xs = []
    for s in scenario.sensors:
        if s.kind == "rail":
            xs.append(s.chainage_m)
        elif s.kind == "sleeper":
            xs.append(s.sleeper_index * a)
        else:
            xs += [s.sleeper_index * a, (s.sleeper_index + 1) * a]
    if not xs:
        raise ScenarioError("sensors: got none; allowed for a train: at least one wayside "
                            "sensor (the passage is simulated around the site they define)")
    return min(xs), max(xs)


def measuring_zone(scenario) -> tuple[float, float]:
    """Where a wheel's true peak counts: the cribs' extent (the detector's zone), else the
    site's."""
    a = scenario.track.sleeper.spacing_m
    cribs = [s.sleeper_index for s in scenario.sensors if s.kind == "crib"]
    if cribs:
        return min(cribs) * a, (max(cribs) + 1) * a
    return site_extent(scenario)


@dataclass
class PassagePlan:
    """A planned passage (``stepping.passage.Passage`` steps it): the groups, each with its
    first global step and its step count (both multiples of the output interval ``every``);
    ``steps``: the whole run's; ``start_m``: each group's leading axle's chainage at its
    first step (the groups' ``lead_m`` are on the output grid: :func:`plan_train`)."""
    scenario: "Scenario"  # noqa: F821 (model.scenario imports this module)
    train: Train
    groups: list
    every: int
    starts: list
    counts: list
    start_m: list
    steps: int
    zone: tuple
    site: tuple
    lead_m: float
    tail_m: float
    half_window_m: float

    @property
    def dt(self) -> float:
        return self.scenario.dt

    def travel(self, step) -> float:
        return self.scenario.speed * step * self.dt


def has_local_defects(g: Group) -> bool:
    """Whether a group's wheels carry a flat or shelling (an impact's rail waves)."""
    return any(hasattr(d, "first_contact_m") for t in g.trucks for d in t.defects)


def group_reach(scenario, g: Group, lead_m: float = LEAD_M, tail_m: float = TAIL_M
                ) -> tuple[float, float]:
    """(lead, tail) of a group's simulated stretch, m before the site's first sensor and
    past its last: ``scenario.train_defect_reach_m`` for a group with a flat or shelling
    (its impacts' waves reach the site from there), else ``lead_m`` and ``tail_m``."""
    reach = scenario.train_defect_reach_m
    if has_local_defects(g) and reach > 0:
        return max(lead_m, reach), max(tail_m, reach)
    return lead_m, tail_m


#: a group does not start with a flat or shelling this close to its wheel's contact (m along
#: the tread beyond the defect's half length): the rolling start's velocities come from static
#: states 10 mm either side, and across a defect they set the car rolling (measured: wheel
#: loads 300 / 100 kN for a static 163 kN, a start on an 80 mm flat)
START_CLEAR_M = 0.1


def _clear_start(g: Group, travel_m: float, radius_m: float) -> float:
    """The travel at which the group starts: ``travel_m``, or earlier (not below 0) until no
    flat or shelling of its wheels is in contact there (a wheel at travel d has its tread
    point d / R in contact, its defect's centre at first_contact_m)."""
    C = 2 * math.pi * radius_m
    local = [d for t in g.trucks for d in t.defects if hasattr(d, "first_contact_m")]
    d = travel_m
    for _ in range(50):
        near = [x for x in local
                if abs((d - x.first_contact_m + C / 2) % C - C / 2)
                < x.length_m / 2 + START_CLEAR_M]
        if not near or d <= 0.0:
            return max(0.0, d)
        d -= START_CLEAR_M
    return max(0.0, d)


def train_distance_m(scenario, train: Train, *, gap_m: float = GROUP_GAP_M,
                     lead_m: float = LEAD_M, tail_m: float = TAIL_M) -> float:
    """The shortest ``distance_m`` that carries every group of the train past the site."""
    site = site_extent(scenario)
    return max(site[1] + group_reach(scenario, g, lead_m, tail_m)[1]
               - (scenario.vehicle_start_m + g.lead_m - g.span_m)
               for g in truck_groups(train, gap_m))


def plan_train(scenario, train: Train, every: int, *, gap_m: float = GROUP_GAP_M,
               lead_m: float = LEAD_M, tail_m: float = TAIL_M) -> PassagePlan:
    """Check the train against the scenario and plan its passage (no simulation yet)."""
    sc = scenario
    for i, d in enumerate(sc.defects):
        if isinstance(d, WHEEL_DEFECTS):
            raise ScenarioError(f"defects[{i}]: got a {d.type} on {d.wheel} with a train; "
                                f"allowed: rail defects (a train's wheel defects are the "
                                f"train's: car/axle/side in its defects)")
    if sc.track.mode != "endless":
        raise ScenarioError(f"track.mode: got {sc.track.mode!r}; allowed with a train: "
                            f"'endless' (windows follow groups of trucks)")
    if not (every >= 1):
        raise ScenarioError(f"every: got {every}; allowed: >= 1")
    R = {t.vehicle.wheel_radius_m for t in train.trucks()}
    if R != {sc.vehicle.wheel_radius_m}:
        raise ScenarioError(f"vehicle.wheel_radius_m: got {sc.vehicle.wheel_radius_m}; the "
                            f"train's wheels have {sorted(R)}")
    site = site_extent(sc)
    zone = measuring_zone(sc)
    V, dt = sc.speed, sc.dt
    grid = V * dt * every  # the travel between output samples
    # Each group's leading axle on the output grid (within half of it: 1.4 mm at 100 km/h
    # and 10 kHz, a group arriving up to half a sample early or late), so that every group
    # is simulated from a grid point: groups of the same trucks with round wheels start
    # from the same chainage and their simulations are the same (``Passage.reuse_key``)
    groups = []
    starts, counts, start_m = [], [], []
    for g in truck_groups(train, gap_m):
        q = round(g.lead_m / grid)
        g = replace(g, lead_m=q * grid)
        groups.append(g)
        lead, tail = group_reach(sc, g, lead_m, tail_m)
        # the grid point at or before ``lead`` ahead of the site, in grid points from the
        # train's start: the same number (so the same chainage) for every round group
        k = math.floor((site[0] - lead - sc.vehicle_start_m) / grid)
        if has_local_defects(g):
            t0 = _clear_start(g, max(0.0, (k - q) * grid), sc.vehicle.wheel_radius_m)
            k = q + math.floor(t0 / grid + 1e-9)
        k = max(k, q)
        x0 = sc.vehicle_start_m + k * grid
        n = math.ceil((site[1] + tail + g.span_m - x0) / grid)
        starts.append((k - q) * every)
        counts.append(max(1, n) * every)
        start_m.append(x0)
    steps = max(k + n for k, n in zip(starts, counts))
    need = train_distance_m(sc, train, gap_m=gap_m, lead_m=lead_m, tail_m=tail_m)
    if sc.distance_m + 1e-9 < need:
        raise ScenarioError(
            f"distance_m: got {sc.distance_m:g}; allowed: >= {need:.2f} m for train "
            f"{train.name!r} ({train.n_cars} cars, {train.length_m():.1f} m) from "
            f"vehicle_start_m = {sc.vehicle_start_m:g} m to pass the site "
            f"({site[0]:g}..{site[1]:g} m) with {tail_m:g} m beyond")
    if site[0] - lead_m < sc.vehicle_start_m:
        raise ScenarioError(
            f"vehicle_start_m: got {sc.vehicle_start_m:g}; allowed: <= "
            f"{site[0] - lead_m:g} m (the train's leading axle {lead_m:g} m before the site at "
            f"{site[0]:g} m: each group starts from its static equilibrium before it)")
    half = half_window(sc.contact, [d for t in train.trucks() for d in t.defects])
    if half >= sc.track.sleeper.spacing_m:
        raise ScenarioError(f"defects: the train's longest wheel defect needs a contact "
                            f"half window of {half:g} m; allowed: < the sleeper spacing "
                            f"({sc.track.sleeper.spacing_m:g} m)")
    return PassagePlan(sc, train, groups, every, starts, counts, start_m, steps, zone, site,
                       lead_m, tail_m, half)
