"""The coupled vehicle/track system of a scenario: matrices, contact and window geometry.

Pure assembly, no time stepping: :class:`CoupledSystem` is what the integrator, the static
solver and the receptance share. Ground chainage x is measured along the track; sleeper k (its
ground index) lies at x = k * spacing; the window's first unit is sleeper ``j0``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache
from typing import Optional, Sequence

import numpy as np

from .contact import ContactModel, half_window, profile_factor
from .defects import WHEEL_DEFECTS, RailSurface, WheelSurface
from .errors import ScenarioError
from .params import RAIL_NAMES, WHEEL_NAMES, VehicleParams
from .scenario import Scenario
from .elements.timoshenko_rail import alpha
from .elements.timoshenko_rail import mass as rail_mass
from .track import assemble, ballast_springs
from .vehicle import group_matrices, vehicle_matrices

__all__ = ["CoupledSystem", "TruckPlacement"]


@dataclass(frozen=True)
class TruckPlacement:
    """One truck of the vehicles a window carries: its parameters, where its leading axle is
    relative to the group's leading axle (m, <= 0), and its wheel defects (``wheel`` =
    w1_left ... w2_right of this truck)."""
    vehicle: VehicleParams
    offset_m: float = 0.0
    defects: tuple = ()


@lru_cache(maxsize=8)
def _assembled(track, n_units: int):
    """``assemble``, once per track and window size: a train's groups share it (40 ms each
    for a pair's 27 sleepers). The matrices are read, never written, by their users."""
    return assemble(track, n_units)


class CoupledSystem:
    """The track window and the vehicles on it: by default the scenario's one truck; with
    ``trucks`` a group of trucks (adjacent trucks of coupled cars stand a few
    metres apart and interact through the rails), each its own 10-DOF vehicle, sharing one
    window that grows by their span. ``roll_offset_m``: travel rolled before this run's
    start (the wheels' defects are phased from the train's start)."""

    def __init__(self, scenario: Scenario, trucks: Optional[Sequence[TruckPlacement]] = None,
                 roll_offset_m: float = 0.0):
        sc = self.scenario = scenario
        tr = sc.track
        self.spacing = a_s = tr.sleeper.spacing_m
        if trucks is None:
            trucks = [TruckPlacement(sc.vehicle, 0.0, tuple(
                d for d in sc.defects if isinstance(d, WHEEL_DEFECTS)))]
        self.trucks = tuple(trucks)
        self._check_trucks(sc)
        self.roll_offset_m = float(roll_offset_m)
        self.vehicle = group_matrices([(vehicle_matrices(t.vehicle, tr.rail_centre_distance_m),
                                        t.offset_m) for t in self.trucks])
        self.n_wheels = self.vehicle.contact.shape[0]
        x_off = self.vehicle.x_offset
        # the group's middle, relative to its leading axle: the window follows it (Fig. 4)
        self.half_wheelbase = -(x_off.max() + x_off.min()) / 2
        span = x_off.max() - x_off.min()
        if tr.mode == "endless":
            # the window keeps the margins the scenario's window gives one truck
            extra = max(0, math.ceil((span - sc.vehicle.truck_wheelbase_m) / a_s - 1e-9))
            self.n_units = tr.window_sleepers + extra
            c0 = sc.vehicle_start_m - self.half_wheelbase
            self.j0_start = math.floor(c0 / a_s - self.n_units / 2 + 1)
        else:  # one long fixed track covering the whole travel with margins
            m = tr.fixed_margin_sleepers
            x_trail = sc.vehicle_start_m - span
            x_end = sc.vehicle_start_m + sc.distance_m
            self.j0_start = math.floor(x_trail / a_s) - m
            self.n_units = math.ceil(x_end / a_s) + m + 1 - self.j0_start
        self.half_window = half_window(
            sc.contact, [d for t in self.trucks for d in t.defects] + list(sc.defects))
        self._check_contact_span(sc)  # before the assembly
        try:
            self.track = _assembled(tr, self.n_units)
        except TypeError:  # an unhashable parameter (a list given in code): no sharing
            self.track = assemble(tr, self.n_units)
        self.layout = self.track.layout
        self.h = self.track.element_length
        lay = self.layout
        n_el = tr.elements_per_bay * self.n_units
        self.elem_dofs = np.stack([np.stack([lay.element_dofs(r, e) for e in range(n_el)])
                                   for r in (0, 1)])  # (2, n_el, 8)
        R = self.trucks[0].vehicle.wheel_radius_m
        wheels = [WheelSurface(R, self._wheel_defects(t, w))
                  for t in self.trucks for w in WHEEL_NAMES]
        rails = [RailSurface(sc.rail_defects(r)) for r in RAIL_NAMES]
        #: per wheel (N); ``static_load`` the largest (one truck: its one value)
        self.static_loads = np.repeat([t.vehicle.static_wheel_load() for t in self.trucks], 4)
        self.static_load = float(self.static_loads.max())
        one = len(self.trucks) == 1
        self.contact = ContactModel(R, sc.contact.spring_spacing_m, self.half_window,
                                    sc.contact.hertz_constant_n_per_m1_5,
                                    self.static_load if one else self.static_loads, wheels,
                                    rails, profile_factor=profile_factor(
                                        sc.vehicle, sc.contact, sc.track))
        # pad (rail-seat) and ballast force operators: force = P_K u + P_C v
        seat_w = np.array([[lay.seat_w(u, s) for s in (0, 1)] for u in range(self.n_units)])
        self.seat_w_dofs = seat_w  # (units, 2)
        kp, cp = self.track.parts_K["pad"], self.track.parts_C["pad"]
        self.pad_K = -kp[seat_w.ravel()]
        self.pad_C = -cp[seat_w.ravel()]
        kb, cb = ballast_springs(tr)
        self.ballast_k, self.ballast_c = kb, cb
        self.sleeper_w = lay.sleeper[:, :, 0]  # (units, 7)

    def _wheel_defects(self, truck: TruckPlacement, wheel: str) -> list:
        if self.scenario.track.single_rail:  # by symmetry: the left wheel's on both
            wheel = wheel.replace("_right", "_left")
        return [d for d in truck.defects if d.wheel == wheel]

    def _check_trucks(self, sc) -> None:
        radii = {t.vehicle.wheel_radius_m for t in self.trucks}
        if len(radii) != 1:
            raise ScenarioError(f"trucks: wheel radii {sorted(radii)}; allowed: one radius for "
                                f"the trucks of a window (the contact's sub-spring table)")
        offs = [t.offset_m for t in self.trucks]
        if offs[0] != 0.0 or any(b >= a for a, b in zip(offs, offs[1:])):
            raise ScenarioError(f"trucks: offsets {offs}; allowed: 0 for the first, then "
                                f"decreasing (leading truck first)")
        wb = [t.vehicle.truck_wheelbase_m for t in self.trucks]
        for i in range(1, len(offs)):
            if offs[i - 1] - wb[i - 1] - offs[i] < 0.5:
                raise ScenarioError(f"trucks[{i}].offset_m: got {offs[i]:g}; allowed: at "
                                    f"least 0.5 m behind the trailing axle of trucks[{i - 1}]")

    def _check_contact_span(self, sc) -> None:
        """The contact evaluates the rail under a wheel on two elements (contact.py): time
        stepping takes 4 or 8 elements a bay, and for 8 a sub-spring window of at most two
        elements (measured against a per-spring evaluation: 5e-10 of the peak for a 50 mm
        flat, 1.4e-4 for 0.1 m; at 16 a bay a 30 mm flat was 0.7 % off, a 0.1 m one diverged).
        """
        n_e = sc.track.elements_per_bay
        h = sc.track.sleeper.spacing_m / n_e
        if n_e > 8:
            raise ScenarioError(f"track.elements_per_bay: got {n_e}; allowed for a time-domain "
                                f"run: 4 or 8 (the contact evaluates the rail under a wheel on "
                                f"two elements); the receptance takes any multiple of 4")
        # 4 a bay keeps its measured behaviour: a 0.2 m flat (window over three elements)
        # was exact to 2e-11 against the per-spring evaluation
        if self.half_window >= sc.track.sleeper.spacing_m:
            raise ScenarioError(f"contact.half_window_m: got {self.half_window:g} m (from the "
                                f"longest wheel defect); allowed: < sleeper spacing "
                                f"({sc.track.sleeper.spacing_m:g} m)")
        if n_e > 4 and 2 * self.half_window > 2 * h + 1e-12:
            raise ScenarioError(f"contact.half_window_m: got {self.half_window:g} m "
                                f"(null: from the longest wheel defect); allowed with "
                                f"{n_e} elements a bay: <= {h:g} m, one element (the "
                                f"contact spans two); use fewer elements a bay or a shorter "
                                f"defect")

    # ---- geometry
    def x_start(self, j0: int) -> float:
        """Ground chainage of the window's first rail node."""
        return (j0 - 0.5) * self.spacing

    def wheel_x(self, travel: float) -> np.ndarray:
        return self.scenario.vehicle_start_m + travel + self.vehicle.x_offset

    def shift_due(self, travel: float, j0: int) -> bool:
        """Cutting and merging (Fig. 4): the truck centre has passed the window's middle by half
        a spacing, i.e. it has travelled one spacing since the last cut."""
        if self.scenario.track.mode != "endless":
            return False
        c = self.scenario.vehicle_start_m + travel - self.half_wheelbase
        return c >= (j0 + self.n_units / 2) * self.spacing

    def rail_point(self, x: float, rail: int, j0: int):
        """(dofs (8,), alpha (8,)) interpolating rail ``rail`` at ground x, or None if outside."""
        loc = (x - self.x_start(j0)) / self.h
        e = math.floor(loc)
        if not 0 <= e < self.layout.elements_per_bay * self.n_units:
            return None
        a, _ = alpha(np.array([2 * (loc - e) - 1]), self.h)
        return self.elem_dofs[rail, e], a[:, 0]

    def crib_operator(self, sleeper_index: int, rail: int, j0: int):
        """Rows (g_K, g_C, g_M) with crib load L = g_K u + g_C v + g_M a, or None outside.

        A crib shear circuit reads the difference of the rail's vertical shear at two gauge
        sections, i.e. the load on the rail between them. Here the sections are the rail nodes a
        quarter spacing from each sleeper (the crib free of pads: pad length <= spacing/2;
        one element for the paper's 4 a bay), and L is the
        resultant of what the rest of the track applies to that segment: the u-rows of the
        segment's nodes of (K u + C v + M a) less the segment's own rail inertia. A wheel load
        inside the segment reads fully, one in the adjacent elements partly.
        """
        u = sleeper_index - j0
        if not 0 <= u < self.n_units - 1:
            return None
        lay = self.layout
        n_e = lay.elements_per_bay
        # the gauge sections a quarter spacing from each sleeper (n_e/4 elements)
        nodes = list(range(lay.sleeper_node(u) + n_e // 4, lay.sleeper_node(u + 1) - n_e // 4 + 1))
        ones = np.zeros(lay.n_dof)
        ones[lay.rail[rail, nodes, 0]] = 1.0
        tm = self.track
        seg = np.zeros(lay.n_dof)
        seg_dofs = np.concatenate([lay.rail[rail, n] for n in nodes])
        seg[seg_dofs] = 1.0
        # mass of the two segment elements, to exclude the segment's own inertia
        r = self.scenario.track.rail
        me = rail_mass(self.h, r.density_kg_per_m3, r.area_m2, r.second_moment_m4)
        g_m = ones @ tm.M
        for e in nodes[:-1]:
            dofs = lay.element_dofs(rail, e)
            g_m[dofs] -= ones[dofs] @ me
        return ones @ tm.K, ones @ tm.C, g_m

    def rolled(self, travel):
        """Rolled angle of the wheels (rad) after ``travel`` (m) of this run."""
        return (self.roll_offset_m + travel) / self.contact.R

    def contact_at(self, travel, u_vehicle, u_track, j0):
        x = self.wheel_x(travel)
        theta = np.full(self.n_wheels, self.rolled(travel))
        u_w = self.vehicle.contact @ u_vehicle
        return self.contact.evaluate(x, theta, u_w, u_track, self.x_start(j0), self.h,
                                     self.elem_dofs)
