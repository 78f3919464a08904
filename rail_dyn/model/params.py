"""Physical parameters of the vehicle, track and contact, with the paper's values as defaults.

Every default names its source: ``paper`` (a value that survives in Appendix A of Hou, Kalousek &
Dong 2003), ``notes`` (shared/reference/model-notes.md) or ``assumption`` (with the reason).
SI units throughout; the unit is in each field's name. ``config/paper_parameters.yaml`` is written
from these definitions (``rail-dyn params``) and a test keeps the two identical.
"""

from __future__ import annotations

import importlib.util

import math
from dataclasses import dataclass
from typing import Optional

from .errors import ScenarioError
from .schema import param


def have_numba() -> bool:
    """Whether numba (the fast extra, the compiled and modal kernels) is installed."""
    return importlib.util.find_spec("numba") is not None


__all__ = ["RailParams", "SleeperParams", "PadParams", "BallastParams", "TrackParams",
           "VehicleParams", "ContactParams", "IntegratorParams", "WHEEL_NAMES", "RAIL_NAMES",
           "RIGID_SLEEPER_EI_N_M2"]

#: Column order of every per-wheel output (w1 = leading wheelset).
WHEEL_NAMES = ("w1_left", "w1_right", "w2_left", "w2_right")
RAIL_NAMES = ("left", "right")

PAPER = "paper, Appendix A"

#: a rigid sleeper's bending stiffness: ~6e4 x a real one's, its first free bending mode
#: near 25 kHz (above any band the model serves); 1e9 left +0.015 % of sleeper bending in the
#: static deflection and a mode at 2.3 kHz
RIGID_SLEEPER_EI_N_M2 = 1e11


@dataclass(frozen=True)
class RailParams:
    """Rail section and steel (AREMA 136RE; paper: 'RE 136')."""

    youngs_modulus_pa: float = param(207e9, gt=0, unit="Pa", doc="Young's modulus of rail steel",
                                     source="assumption: rail steel, notes")
    shear_modulus_pa: float = param(207e9 / 2.6, gt=0, unit="Pa", doc="shear modulus, E/(2(1+nu))",
                                    source="assumption: nu = 0.3, notes")
    density_kg_per_m3: float = param(7850.0, gt=0, unit="kg/m^3", doc="rail steel density",
                                     source="assumption: steel; gives 67.4 kg/m for 136RE")
    area_m2: float = param(85.9e-4, gt=0, unit="m^2", doc="cross-section area A_r (eq. 5)",
                           source="136RE section (paper names RE 136), notes")
    second_moment_m4: float = param(3.95e-5, gt=0, unit="m^4", doc="second moment of area I_r",
                                    source="136RE section, notes")
    shear_coefficient: float = param(0.34, gt=0, le=1, unit="-",
                                     doc="Timoshenko shear coefficient T (eq. 5)", source=PAPER)

    @property
    def mass_per_length(self) -> float:
        return self.density_kg_per_m3 * self.area_m2


@dataclass(frozen=True)
class SleeperParams:
    """Sleeper: Euler-Bernoulli beam across the track, 6 elements (paper section 2.2)."""

    spacing_m: float = param(0.6069, gt=0, unit="m", doc="sleeper spacing", source=PAPER)
    length_m: float = param(2.36, gt=0, unit="m", doc="sleeper length", source=PAPER)
    mass_kg: float = param(180.0, gt=0, unit="kg", doc="sleeper mass", source=PAPER)
    # Timber or concrete: a 2.36 m sleeper of 180 kg is 76 kg/m. At a hardwood's 700-1,000
    # kg/m^3 that is a 0.08-0.11 m^2 section (0.30 x 0.30 m), no tie in service; a 7 x 9 in
    # timber tie of this length weighs 70-95 kg. At prestressed concrete's 2,550 kg/m^3 (EN
    # 1991-1-1 Table A.1: 25 kN/m^3) it is 0.0299 m^2: a light concrete monoblock (about
    # two thirds of a B70's section). So concrete, its bending stiffness from that section.
    bending_stiffness_n_m2: float = param(
        1.6e6, gt=0, unit="N m^2", doc="sleeper EI in the vertical-transverse plane",
        source="assumption: concrete monoblock consistent with the 180 kg and 2.36 m: E = 38 "
               "GPa (EN 1992-1-1 Table 3.1, C55/67) x I of the mean section, 0.229 x 0.131 m "
               "(area = mass / (2,550 kg/m^3 x length)); sensitivity in docs/validation.md")
    rigid: bool = param(False, doc="a rigid sleeper: bending stiffness RIGID_SLEEPER_EI_N_M2 "
                        "(1e11 N m^2; its first free bending mode near 25 kHz) instead of "
                        "bending_stiffness_n_m2; the common track benchmarks' choice",
                        source="assumption: a penalty stiffness keeps the DOF layout")
    width_m: float = param(0.229, gt=0, unit="m", doc="sleeper width along the track (pitch "
                           "inertia, ballast rotational stiffness)",
                           source="assumption: the mean width of a monoblock (0.30 m base, 0.17 "
                                  "m top at its rail seats for a B70; 9 in)")
    depth_m: float = param(0.131, gt=0, unit="m", doc="sleeper depth (pitch inertia, bending "
                           "stiffness)", source="assumption: the mean depth that gives the "
                           "180 kg at 2,550 kg/m^3 with width_m")

    @property
    def effective_bending_stiffness_n_m2(self) -> float:
        return RIGID_SLEEPER_EI_N_M2 if self.rigid else self.bending_stiffness_n_m2


LOSS_FACTOR_SOURCE = ("assumption: off (the paper's viscous values); the common track "
                      "benchmarks give pads and ballast a loss factor; a "
                      "time-domain model honours it at one frequency: the viscous c = eta k / "
                      "(2 pi f) has the same loss there (a constant loss factor at every "
                      "frequency is not causal, so no time-stepped element has it)")


def _loss_factor():
    return param(None, ge=0, le=2, unit="-",
                 doc="hysteretic loss factor eta (stiffness k (1 + i eta)); when given it "
                     "replaces damping_n_s_per_m by the viscous damping with the same loss at "
                     "loss_factor_at_hz, which must then be given", source=LOSS_FACTOR_SOURCE)


def _loss_factor_at():
    return param(None, gt=0, le=20e3, unit="Hz",
                 doc="frequency at which the viscous damping matches loss_factor",
                 source="assumption: off; the user's choice, the band the study is about (e.g. "
                        "the pinned-pinned ~1 kHz for rail vibration, ~100 Hz for the full-track "
                        "resonance)")


def equivalent_damping(stiffness: float, loss_factor: float, at_hz: float) -> float:
    """Viscous damping (N s/m) with loss factor ``loss_factor`` at ``at_hz``: c w = eta k."""
    return loss_factor * stiffness / (2 * math.pi * at_hz)


@dataclass(frozen=True)
class PadParams:
    """Rail pad between rail and rail seat: massless spring-damper (k_f, c_r of eqs. 5, 7)."""

    stiffness_n_per_m: float = param(200e6, gt=0, unit="N/m", doc="pad stiffness per rail seat",
                                     source=PAPER)
    damping_n_s_per_m: float = param(30e3, ge=0, unit="N s/m", doc="pad damping per rail seat",
                                     source=PAPER)
    model: str = param("distributed", choices=("distributed", "point"),
                       doc="'distributed': uniform over length_m, coupled to the rail-seat "
                           "rotation (paper); 'point': one spring at the sleeper (validation)",
                       source="paper section 2.2; point option for validation")
    length_m: float = param(0.229, gt=0, unit="m", doc="length of rail the pad acts on, centred "
                            "on the sleeper; at most two rail elements (spacing/2)",
                            source="assumption: the sleeper width")
    loss_factor: Optional[float] = _loss_factor()
    loss_factor_at_hz: Optional[float] = _loss_factor_at()

    @property
    def effective_damping_n_s_per_m(self) -> float:
        if self.loss_factor is None:
            return self.damping_n_s_per_m
        return equivalent_damping(self.stiffness_n_per_m, self.loss_factor,
                                  self.loss_factor_at_hz)


@dataclass(frozen=True)
class BallastParams:
    """Ballast: seven massless spring-dampers from the sleeper nodes to a rigid subgrade."""

    stiffness_n_per_m: float = param(40e6, gt=0, unit="N/m", doc="ballast stiffness, read per "
                                     "`reading`", source=PAPER)
    damping_n_s_per_m: float = param(50e3, ge=0, unit="N s/m", doc="ballast damping, read per "
                                     "`reading`", source=PAPER)
    reading: str = param("per_rail_seat", choices=("per_rail_seat", "per_sleeper"),
                         doc="whether the paper's 40 MN/m and 50 kN s/m are per rail seat (x2 per "
                             "sleeper) or per sleeper",
                         source="decided by the 73 Hz and pad-force ~1/3 facts: "
                                "docs/validation.md, section 'Ballast reading'")
    distribution: str = param("tributary", choices=("tributary", "equal"),
                              doc="how the sleeper's total is shared by the 7 springs: by "
                                  "tributary length of each node, or equally",
                              source="assumption: uniform ballast bed under the sleeper")
    loss_factor: Optional[float] = _loss_factor()
    loss_factor_at_hz: Optional[float] = _loss_factor_at()

    def per_sleeper(self) -> tuple[float, float]:
        """Total (stiffness N/m, damping N s/m) under one sleeper."""
        n = 2.0 if self.reading == "per_rail_seat" else 1.0
        c = (self.damping_n_s_per_m if self.loss_factor is None else
             equivalent_damping(self.stiffness_n_per_m, self.loss_factor,
                                self.loss_factor_at_hz))
        return n * self.stiffness_n_per_m, n * c


@dataclass(frozen=True)
class TrackParams:
    """Two-rail FE track (paper section 2.2, Figs. 2-4)."""

    rail: RailParams = param(default_factory=RailParams, doc="rail section")
    sleeper: SleeperParams = param(default_factory=SleeperParams, doc="sleepers")
    pad: PadParams = param(default_factory=PadParams, doc="rail pads")
    ballast: BallastParams = param(default_factory=BallastParams, doc="ballast")
    rail_centre_distance_m: float = param(1.50, gt=0, unit="m", doc="lateral distance between "
                                          "the rails' centre lines (wheel contact points)",
                                          source="assumption: standard gauge, notes")
    single_rail: bool = param(
        False, doc="a single-rail (half-track) model: one rail on half of a rigid sleeper, "
        "carrying half the vehicle. Computed by symmetry: the two-rail track and the vehicle "
        "loaded alike on both sides (the left rail's and left wheels' defects act on both), "
        "which is that model exactly; needs sleeper.rigid; costs as the two-rail model",
        source="the common track benchmarks' half-track; symmetry of the paper's model")
    elements_per_bay: int = param(
        4, ge=4, le=32, unit="-", doc="Timoshenko rail elements per sleeper bay (a multiple "
        "of 4); more resolve the rail's point response above ~1.5 kHz (convergence table in "
        "docs/validation.md) at a cost that grows with the DOFs",
        source="paper section 2.2: four elements between sleepers")
    window_sleepers: int = param(20, ge=6, unit="-", doc="sleepers (units) in the FE window",
                                 source="paper section 2.2: 20 in its examples")
    mode: str = param("endless", choices=("endless", "fixed"),
                      doc="'endless': cutting and merging (Fig. 4); 'fixed': one long track, no "
                          "cutting (reference for the cutting artifact)", source="paper Fig. 4")
    fixed_margin_sleepers: int = param(8, ge=2, unit="-", doc="fixed mode: sleepers beyond the "
                                       "outer wheels at start and end of travel",
                                       source="paper: 8 sleepers beyond the outer wheels")
    end_damping_n_s_per_m: Optional[float] = param(
        None, ge=0, unit="N s/m", doc="viscous damper on the vertical DOF of each rail end; "
        "null: the rail's shear-wave impedance sqrt(T G A rho A)",
        source="paper section 2.2 (value lost); assumption: impedance match")
    merge_state: str = param("extend", choices=("extend", "static", "zero"),
                             doc="state given to a unit merged at the leading end: 'extend' the "
                                 "quasi-static continuation of the window's end node (u, v and a "
                                 "through -K_nn^-1 K_nb); 'static' the unit's static deflection "
                                 "at the start; 'zero' rest",
                             source="notes: a unit entering at rest is a transient source; "
                                    "'extend' measured best, docs/validation.md")


@dataclass(frozen=True)
class VehicleParams:
    """10-DOF asymmetric vehicle: two wheelsets, two sideframes, half car body (Fig. 1)."""

    car_body_mass_kg: float = param(56900.0, gt=0, unit="kg", doc="half car body mass",
                                    source=PAPER)
    car_body_roll_inertia_kg_m2: float = param(
        8.0e4, gt=0, unit="kg m^2", doc="half car body roll inertia",
        source="assumption: loaded freight car, radius of gyration ~1.19 m (notes: 0.6e5-1.0e5)")
    sideframe_mass_kg: float = param(500.0, gt=0, unit="kg", doc="sideframe mass", source=PAPER)
    sideframe_pitch_inertia_kg_m2: float = param(176.0, gt=0, unit="kg m^2",
                                                 doc="sideframe pitch inertia", source=PAPER)
    wheelset_mass_kg: float = param(1300.0, gt=0, unit="kg", doc="wheelset mass", source=PAPER)
    wheelset_roll_inertia_kg_m2: float = param(1000.0, gt=0, unit="kg m^2",
                                               doc="wheelset roll inertia", source=PAPER)
    wheel_radius_m: float = param(0.4572, gt=0, unit="m", doc="nominal wheel radius R (eq. 9)",
                                  source="assumption: 36-in freight wheel, notes")
    truck_wheelbase_m: float = param(1.778, gt=0, unit="m", doc="axle spacing 2a", source=PAPER)
    primary_lateral_spacing_m: float = param(2.0, gt=0, unit="m", doc="lateral distance between "
                                             "the primary suspensions (journals, sideframes)",
                                             source="assumption: three-piece truck, notes")
    secondary_lateral_spacing_m: float = param(2.0, gt=0, unit="m", doc="lateral distance "
                                               "between the secondary spring nests",
                                               source="assumption: notes (~2.0 m)")
    primary_stiffness_n_per_m: float = param(788e6, gt=0, unit="N/m", doc="primary suspension "
                                             "stiffness per axle box", source=PAPER)
    primary_damping_n_s_per_m: float = param(3.5e3, ge=0, unit="N s/m", doc="primary damping "
                                             "per axle box", source=PAPER)
    secondary_stiffness_n_per_m: float = param(5.0e6, gt=0, unit="N/m", doc="secondary spring "
                                               "nest stiffness per side",
                                               source="assumption: notes (4.5-6 MN/m)")
    secondary_damping_n_s_per_m: float = param(15.8e3, ge=0, unit="N s/m", doc="secondary "
                                               "damping per side (friction wedges, equivalent "
                                               "viscous)", source=PAPER)
    gravity_m_per_s2: float = param(9.81, gt=0, unit="m/s^2", doc="gravity",
                                    source="notes (static load 148.4 kN)")

    def static_wheel_load(self) -> float:
        """Weight carried by one wheel of a symmetric vehicle (N): 148.4 kN for the paper's."""
        return (self.gravity_m_per_s2
                * ((self.car_body_mass_kg + 2 * self.sideframe_mass_kg) / 4
                   + self.wheelset_mass_kg / 2))


@dataclass(frozen=True)
class ContactParams:
    """Adaptive distributed sub-spring contact (paper section 2.3, Fig. 5)."""

    hertz_constant_n_per_m1_5: float = param(
        0.9e11, gt=0, unit="N/m^1.5", doc="Hertz constant C_H in P = C_H d^1.5 used to "
        "calibrate the sub-springs at the static load",
        source="assumption: Hertz, 36-in wheel on a 254 mm rail crown, notes (empirical: 1.15e11)")
    spring_spacing_m: float = param(0.25e-3, gt=0, le=5e-3, unit="m",
                                    doc="distance between sub-springs along the rail",
                                    source="assumption: ~90 springs across the static patch")
    half_window_m: Optional[float] = param(
        None, gt=0, le=0.3, unit="m", doc="sub-springs cover +-half_window_m about the wheel "
        "centre; null: 30 mm, widened to half the longest wheel defect + 20 mm",
        source="assumption: >2.5x the static patch half-length (11 mm)")
    patch: str = param(
        "winkler", choices=("winkler", "hertz"),
        doc="patch of the sub-spring bed. 'winkler': the wheel's own profile (paper section "
            "2.3); the patch is 1.35x Hertz's length for the paper's wheel and rail. 'hertz': "
            "the bed's profile curvature scaled by 2 R delta/a^2 (a Hertz's semi-axis along "
            "the rail), so that patch length and load distribution along the rail are "
            "Hertz's at every load; defects keep their true geometry",
        source="paper section 2.3 (winkler); Ford & Thompson 2006, JSV 291 (a Winkler bed "
               "needs half the radius of a circular contact), extended to the ellipse in "
               "rail_dyn/model/hertz.py (hertz)")
    rail_crown_radius_m: float = param(
        0.254, gt=0, unit="m", doc="transverse radius of the rail crown: Hertz's ellipse, "
        "used by patch 'hertz'", source="notes: 254 mm (10 in) crown of 136RE")


@dataclass(frozen=True)
class IntegratorParams:
    """Newmark time integration of the track and vehicle, contact explicit (paper Fig. 7)."""

    newmark_beta: float = param(0.25, gt=0, le=0.5, unit="-", doc="Newmark beta",
                                source="assumption: average acceleration, unconditionally stable")
    newmark_gamma: float = param(0.5, ge=0.5, le=1.0, unit="-", doc="Newmark gamma",
                                 source="assumption: no numerical damping")
    dt_rule: str = param(
        "paper", choices=("paper", "accuracy"),
        doc="the time step where dt_s is null: 'paper', dt = 1e-5 s x 54 / V (the paper's "
            "rule); 'accuracy', twice it (ACCURACY_STEP_FACTOR), the largest whole multiple "
            "that keeps the contact-force peaks within 0.5 %, the crib forces' band below "
            "2 kHz within 2 % RMS and their unfiltered peaks within 2 % of a converged "
            "reference, 40-250 km/h, round wheels and flats of 20-100 mm; it keeps the 10 kHz "
            "output times. Crib and rail accelerations are not converged at either step "
            "(docs/validation.md). Both at most the contact's stability limit",
        source="convergence study, docs/validation.md (time step)")
    contact_predictor: bool = param(True, doc="evaluate the contact at the Newmark-predicted "
                                    "positions of the step's end (true) or at the step's start "
                                    "(false, as the paper's flow chart)",
                                    source="assumption: halves the lag of the explicit coupling")

    kernel: str = param("auto", choices=("auto", "reference", "compiled", "modal"),
                        doc="stepping kernel: 'reference' NumPy/SciPy; 'compiled' the same "
                            "algorithm in numba; 'modal' the track in complex modal "
                            "coordinates, stepped mode by mode (numba, Newmark average "
                            "acceleration only); 'auto' modal where numba imports, beta, "
                            "gamma are 1/4, 1/2 and the track is an endless window of at most "
                            "40 sleepers, else compiled where numba imports, else reference",
                        source="assumption: an implementation choice, not physics; compiled "
                               "reproduces the reference to round-off, modal with all modes "
                               "too, truncated within the stated tolerances (tests)")
    start_state: str = param(
        "auto", choices=("auto", "static", "rolling"),
        doc="the state stepping starts from: 'static' the static equilibrium at rest (the "
            "paper's); 'rolling' that equilibrium moving at the speed V (velocities V d/dx "
            "and accelerations V^2 d2/dx2 of the static state along the travel): a start "
            "without the jolt of wheels and rails set moving at once; 'auto' rolling for a "
            "train's groups of trucks (they start a metre from the site: passage_plan.LEAD_M), "
            "static for one truck",
        source="assumption: the paper starts from rest far from where it reads the forces; "
               "the rolling start measured in docs/trains.md")
    modal_cutoff_hz: Optional[float] = param(
        None, gt=0, unit="Hz", doc="modal kernel: keep the track's undamped modes up to this "
        "frequency and replace the rest by their static response (residual flexibility); "
        "null: keep all modes (the reference path's answers to round-off)",
        source="assumption: a speed/accuracy choice; see docs/performance.md")

    def resolved_kernel(self) -> str:
        """The kernel 'auto' stands for on this machine."""
        if self.kernel != "auto":
            return self.kernel
        if not have_numba():
            return "reference"
        return "modal" if self._trapezoidal() else "compiled"

    def _trapezoidal(self) -> bool:
        return abs(self.newmark_beta - 0.25) < 1e-12 and abs(self.newmark_gamma - 0.5) < 1e-12

    def check(self, path: str) -> None:
        if self.kernel in ("compiled", "modal"):
            if not have_numba():
                raise ScenarioError(f"{path}.kernel: got {self.kernel!r}; numba is not "
                                    f"installed (pip install numba), allowed here: 'auto', "
                                    f"'reference'")
        if self.kernel == "modal" and not self._trapezoidal():
            raise ScenarioError(f"{path}.kernel: got 'modal' with newmark_beta "
                                f"{self.newmark_beta}, newmark_gamma {self.newmark_gamma}; the "
                                f"modal kernel is the average-acceleration rule (beta 0.25, "
                                f"gamma 0.5), allowed otherwise: 'auto', 'reference', "
                                f"'compiled'")
        if self.newmark_beta < 0.25 * (self.newmark_gamma + 0.5) ** 2 - 1e-12:
            raise ScenarioError(f"{path}.newmark_beta: got {self.newmark_beta}; allowed for "
                                f"unconditional stability: >= (gamma + 1/2)^2 / 4 = "
                                f"{0.25 * (self.newmark_gamma + 0.5) ** 2:g}")
