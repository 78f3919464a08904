"""Validation checks of the model: each compares a model result with a reference computed
independently (``analytic.py``, hand statics, a second model configuration) and returns a
:class:`Check`. The tests assert ``passed``; ``report.py`` tabulates them in
docs/validation.md. Simulation runs are cached per process, so tests and the report share them.
"""

from __future__ import annotations

import functools
import json
from dataclasses import dataclass, field

import numpy as np

from .. import Simulation, load_scenario, receptance, static_equilibrium
from ..model.params import WHEEL_NAMES
from . import analytic as an

__all__ = ["Check", "run", "ALL_CHECKS", "steady_speeds", "dominant_harmonics"]

SPEEDS_KMH = (54.0, 80.0, 100.0, 120.0, 140.0, 160.0)
FLAT_SPEED_KMH = 100.0


@dataclass
class Check:
    name: str
    reference: str
    result: str
    tolerance: str
    passed: bool
    values: dict = field(default_factory=dict)


@functools.lru_cache(maxsize=None)
def _run_cached(name: str, key: str, every: int):
    sc = load_scenario(name, json.loads(key))
    return Simulation(sc).run(every=every)


def run(name: str, every: int = 1, **overrides):
    """A cached run of a built-in scenario with dotted overrides (``a__b`` means ``a.b``)."""
    ov = {k.replace("__", "."): v for k, v in overrides.items()}
    return _run_cached(name, json.dumps(ov, sort_keys=True), every)


def steady(speed_kmh: float, **ov):
    return run("paper_steady_state", every=2, speed_kmh=float(speed_kmh), distance_m=3.0, **ov)


def flat(**ov):
    return run("paper_wheel_flat", every=1, **ov)


def steady_speeds():
    return {v: steady(v) for v in SPEEDS_KMH}


def dominant_harmonics(r, wheel: int = 0, skip_m: float = 0.6):
    """Spectrum of a contact-force ripple over travel: (A at 1/spacing, A at 2/spacing,
    dominant wavelength m)."""
    a = 0.6069
    m = r.travel > skip_m
    x, f = r.travel[m], r.contact_force[m, wheel]
    f = (f - f.mean()) * np.hanning(f.size)
    spec = np.abs(np.fft.rfft(f))
    k = np.fft.rfftfreq(f.size, x[1] - x[0])

    def amp(kk):
        i = int(np.argmin(np.abs(k - kk)))
        return float(spec[max(i - 2, 1):i + 3].max())

    i = int(np.argmax(spec[1:]) + 1)
    return amp(1 / a), amp(2 / a), float(1 / k[i])


# --------------------------------------------------------------------------- statics
def check_static_loads() -> Check:
    sc = load_scenario("paper_steady_state")
    v = sc.vehicle
    ref = an.static_wheel_load(v.car_body_mass_kg, v.sideframe_mass_kg, v.wheelset_mass_kg,
                               v.gravity_m_per_s2)
    st = static_equilibrium(sc)
    err = float(np.abs(st.contact_force / ref - 1).max())
    return Check("static wheel loads = weights", f"hand statics: {ref / 1e3:.2f} kN per wheel",
                 " / ".join(f"{f / 1e3:.2f}" for f in st.contact_force) + " kN",
                 "1e-6 relative (Newton tolerance)", err < 1e-6, {"error": err})


def _winkler(ov: dict):
    sc = load_scenario("paper_steady_state", ov)
    st = static_equilibrium(sc)
    r = sc.track.rail
    EI = r.youngs_modulus_pa * r.second_moment_m4
    k_seat = an.series(sc.track.pad.stiffness_n_per_m, sc.track.ballast.per_sleeper()[0] / 2)
    k = k_seat / sc.track.sleeper.spacing_m
    x1 = sc.vehicle_start_m
    loads = [(x1, st.contact_force[0]), (x1 - sc.vehicle.truck_wheelbase_m, st.contact_force[2])]
    ref = float(an.winkler_deflection([x1], loads, EI, k)[0])
    return float(st.rail_deflection[0]), ref


def check_winkler_eb_limit() -> Check:
    """Rigid sleeper, point pads, rail without shear flexibility, wheel over a sleeper: the
    discrete model must reduce to the Winkler beam up to the discreteness of the support."""
    ov = {"track.sleeper.rigid": True, "track.pad.model": "point",
          "track.rail.shear_modulus_pa": 1e14}
    w, ref = _winkler(ov)
    err = w / ref - 1
    return Check("static rail deflection, Euler-Bernoulli limit (rigid sleeper, point pad)",
                 f"Winkler beam, k = pad+ballast in series / spacing: {ref * 1e3:.4f} mm",
                 f"{w * 1e3:.4f} mm ({err * 100:+.2f}%)",
                 "+-1%: discrete vs continuous support", abs(err) < 0.01, {"error": err})


def check_winkler_paper() -> Check:
    """The paper's track: Timoshenko shear and sleeper bending make it softer than Winkler."""
    w_rigid, ref = _winkler({"track.sleeper.rigid": True})
    w, _ = _winkler({})
    e_rigid, e = w_rigid / ref - 1, w / ref - 1
    ok = 0.0 < e_rigid < 0.08 and e_rigid < e < 0.25
    return Check("static rail deflection, paper track",
                 f"Winkler beam: {ref * 1e3:.3f} mm",
                 f"rigid sleeper {w_rigid * 1e3:.3f} mm ({e_rigid * 100:+.1f}%), concrete sleeper "
                 f"{w * 1e3:.3f} mm ({e * 100:+.1f}%)",
                 "softer by 0-8% (rail shear, discrete support) and by < 25% with sleeper bending",
                 ok, {"error_rigid": e_rigid, "error": e})


# ------------------------------------------------------------------------ receptance
def _peaks(f, a):
    return [float(f[i]) for i in range(1, len(f) - 1) if a[i] > a[i - 1] and a[i] > a[i + 1]]


def check_pinned_pinned() -> Check:
    sc = load_scenario("paper_steady_state", {"track.pad.model": "point"})
    r = sc.track.rail
    L = sc.track.sleeper.spacing_m
    f_t = an.timoshenko_ss_frequency(L, r.youngs_modulus_pa, r.shear_modulus_pa,
                                     r.density_kg_per_m3, r.area_m2, r.second_moment_m4,
                                     r.shear_coefficient)
    f_e = an.euler_ss_frequency(L, r.youngs_modulus_pa, r.density_kg_per_m3, r.area_m2,
                                r.second_moment_m4)
    f = np.arange(700.0, 1800.0, 2.0)
    a = np.abs(receptance(sc, f, "midspan", "left", n_sleepers=40))
    fp = float(f[int(np.argmax(a))])
    err = fp / f_t - 1
    ok = abs(err) < 0.03 and fp < 0.8 * f_e
    return Check("pinned-pinned frequency (midspan receptance peak)",
                 f"exact simply supported Timoshenko span {f_t:.0f} Hz (Euler-Bernoulli "
                 f"{f_e:.0f} Hz)", f"{fp:.0f} Hz ({err * 100:+.1f}%)",
                 "+-3% of Timoshenko and < 0.8 x Euler-Bernoulli", ok,
                 {"f_model": fp, "f_timoshenko": f_t, "f_euler": f_e})


def full_track_resonance(reading: str) -> float:
    sc = load_scenario("paper_steady_state", {"track.ballast.reading": reading})
    f = np.arange(30.0, 200.0, 1.0)
    a = np.abs(receptance(sc, f, "sleeper", "both", n_sleepers=40))
    return _peaks(f, a)[0]


def pad_ratio(r) -> float:
    m = r.travel > 0.6
    return float(np.nanmax(r.pad_force[m]) / r.contact_force[m, 0].mean())


def check_ballast_reading() -> Check:
    """Paper: sleeper rigid-body resonance ~73 Hz (its ref. [12]) and pad force ~1/3 of the
    contact force. Check both readings of the 40 MN/m, 50 kN s/m ballast values."""
    vals = {}
    for reading in ("per_rail_seat", "per_sleeper"):
        vals[reading] = (full_track_resonance(reading),
                         pad_ratio(steady(160.0, track__ballast__reading=reading)))
    best = min(vals, key=lambda k: abs(vals[k][0] - 73.0))
    default = load_scenario("paper_steady_state").track.ballast.reading
    ok = (best == default and abs(vals[best][0] - 73) < 0.1 * 73
          and all(0.25 < v[1] < 0.45 for v in vals.values()))
    res = "; ".join(f"{k}: {v[0]:.0f} Hz, pad/contact {v[1]:.2f}" for k, v in vals.items())
    return Check("ballast reading (per rail seat or per sleeper)",
                 "paper: 73 Hz sleeper resonance, pad force ~1/3 of contact force",
                 f"{res}; chosen: {default}",
                 "resonance within 10% of 73 Hz; pad ratio 0.25-0.45", ok,
                 {k: v for k, v in vals.items()})


# ------------------------------------------------------------------- dynamic checks
def check_symmetry() -> Check:
    r = steady(100.0)
    P0 = r.meta["static_wheel_load_n"]
    F = r.contact_force
    d = float(max(np.abs(F[:, 0] - F[:, 1]).max(), np.abs(F[:, 2] - F[:, 3]).max()) / P0)
    return Check("symmetric inputs -> identical left and right", "left = right",
                 f"max |F_left - F_right| = {d:.1e} x static load", "1e-9 x static load",
                 d < 1e-9, {"difference": d})


def check_mirror() -> Check:
    a = flat()
    b = flat(**{"defects.0.wheel": "w1_right"})
    P0 = a.meta["static_wheel_load_n"]
    d = float(np.abs(a.contact_force - b.contact_force[:, [1, 0, 3, 2]]).max() / P0)
    dv = float(np.abs(a.rail_acceleration - b.rail_acceleration[:, [1, 0, 3, 2]]).max()
               / np.abs(a.rail_acceleration).max())
    return Check("mirrored flat (left -> right leading wheel) -> mirrored results",
                 "F_left(a) = F_right(b)",
                 f"max difference {d:.1e} x static load (rail accel. {dv:.1e} of its peak)",
                 "1e-6", d < 1e-6 and dv < 1e-6, {"difference": d})


def check_cutting_merging() -> Check:
    ov = dict(speed_kmh=100.0, distance_m=2.5)
    e = run("paper_steady_state", every=1, **ov)
    f = run("paper_steady_state", every=1, track__mode="fixed", **ov)
    P0 = e.meta["static_wheel_load_n"]
    n = min(len(e.t), len(f.t))
    dF = float(np.abs(e.contact_force[:n] - f.contact_force[:n]).max() / P0)
    m = e.travel[:n] > 0.2
    acc_e = float(np.abs(e.rail_acceleration[:n][m]).max())
    acc_f = float(np.abs(f.rail_acceleration[:n][m]).max())
    ok = dF < 0.01 and acc_e < 3 * acc_f
    return Check("cutting and merging vs long fixed track (smooth, 100 km/h)",
                 f"one fixed track of {f.meta['steps']} steps without cuts; peak rail accel. "
                 f"{acc_f / 9.81:.1f} g",
                 f"{e.meta['cuts']} cuts: max |dF| = {dF * 100:.3f}% of static load; "
                 f"peak rail accel. "
                 f"{acc_e / 9.81:.1f} g", "|dF| < 1% of static load; accel. < 3x fixed", ok,
                 {"dF": dF, "acc_endless": acc_e, "acc_fixed": acc_f, "cuts": e.meta["cuts"]})


def check_convergence() -> Check:
    a = flat(output__sleepers=False)
    dt = a.meta["dt_s"]
    b = flat(output__sleepers=False, dt_s=dt / 2)
    p1, p2 = a.peak_contact_force[0], b.peak_contact_force[0]
    err = float(abs(p1 / p2 - 1))
    return Check("time-step convergence (flat impact peak, dt -> dt/2)",
                 f"dt/2 = {dt / 2:.3g} s: {p2 / 1e3:.2f} kN",
                 f"dt = {dt:.3g} s: {p1 / 1e3:.2f} kN "
                 f"({err * 100:.3f}%)", "0.5%", err < 0.005, {"error": err})


def check_sleeper_wavelength() -> Check:
    res = {v: dominant_harmonics(r) for v, r in steady_speeds().items()}
    ok = all(abs(w / 0.6069 - 1) < 0.05 for v, (_, _, w) in res.items() if v < 160)
    txt = ", ".join(f"{v:g}: {w:.2f} m" for v, (_, _, w) in res.items())
    return Check("steady state: ripple wavelength = sleeper spacing (Fig. 9)",
                 "paper: 0.6 m at most speeds", txt, "+-5% at 54-140 km/h", ok,
                 {v: w for v, (_, _, w) in res.items()})


def check_half_wavelength_160() -> Check:
    """Paper: at 160 km/h the wavelength halves (sleeper resonance ~ passing frequency)."""
    res = {v: dominant_harmonics(r) for v, r in steady_speeds().items()}
    ratio = {v: a2 / a1 for v, (a1, a2, _) in res.items()}
    halves = ratio[160.0] > 1.0
    trend = ratio[160.0] == max(ratio[v] for v in ratio if v >= 80)
    txt = ", ".join(f"{v:g}: {q:.2f}" for v, q in ratio.items())
    return Check("steady state at 160 km/h: half-spacing wavelength dominates (Fig. 9)",
                 "paper: wavelength halves at 160 km/h",
                 f"A(2/a)/A(1/a) = {txt}", "> 1 at 160 km/h", halves,
                 {"ratio": ratio, "trend": trend})


def check_lead_trail() -> Check:
    out = {}
    for v, r in steady_speeds().items():
        m = r.travel > 0.6
        out[v] = float(r.rail_displacement[m, 0].mean() / r.rail_displacement[m, 2].mean())
    # sleeper histories: peak under the leading vs the trailing wheel
    r = steady(160.0)
    j = 1  # passed by both wheels within the 3 m run
    d = r.sleeper_history(j, "sleeper_displacement")[:, 0]
    x_j = j * 0.6069
    lead = np.nanmax(np.where(np.abs(r.travel - x_j) < 0.3, d, np.nan))
    trail = np.nanmax(np.where(np.abs(r.travel - 1.778 - x_j) < 0.3, d, np.nan))
    ok = all(q < 1 for q in out.values()) and lead < trail
    txt = ", ".join(f"{v:g}: {q:.3f}" for v, q in out.items())
    return Check("leading-wheel deflections smaller than trailing (Fig. 8)",
                 "paper: lead < trail", f"rail under lead/trail: {txt}; sleeper {j} peak "
                 f"lead {lead * 1e3:.3f} mm < trail {trail * 1e3:.3f} mm", "ratio < 1", ok,
                 {"ratios": out, "sleeper_lead": lead, "sleeper_trail": trail})


def check_pad_third() -> Check:
    q = {v: pad_ratio(r) for v, r in steady_speeds().items()}
    ok = all(0.25 < x < 0.45 for x in q.values())
    return Check("pad force about one third of contact force (Fig. 8)", "paper: ~1/3",
                 ", ".join(f"{v:g}: {x:.2f}" for v, x in q.items()), "0.25-0.45", ok, q)


def _flat_metrics():
    r = flat()
    s = run("paper_wheel_flat", every=1, defects=[])
    P0 = r.meta["static_wheel_load_n"]
    F, Fs = r.contact_force, s.contact_force
    i_pk = int(np.argmax(F[:, 0]))
    x_imp = float(r.travel[i_pk])
    j = int(round(x_imp / 0.6069))
    # increments over the smooth run at the same instants, sleeper under the impact
    ball = r.sleeper_history(j, "ballast_force") - s.sleeper_history(j, "ballast_force")
    pad = r.sleeper_history(j, "pad_force")[:, 0] - s.sleeper_history(j, "pad_force")[:, 0]
    i_ball, i_pad = int(np.nanargmax(ball)), int(np.nanargmax(pad))
    dev = np.abs(F - P0).max(0)
    dev_s = np.abs(Fs - P0).max(0)
    acc = np.abs(r.rail_acceleration[:, 0])
    acc_s = np.abs(s.rail_acceleration[:, 0]).max()
    i_acc = int(np.argmax(acc))
    sensor = np.abs(np.nan_to_num(r["sensor.rail_left_1p2.acceleration"]))
    return dict(r=r, P0=P0, peak=float(F[:, 0].max()),
                minimum=float(r.meta["min_contact_force_n"][0]),
                min_overlap=float(r.contact_overlap[:, 0].min()), x_impact=x_imp, sleeper=j,
                ballast=float(ball[i_ball]), pad=float(pad[i_pad]),
                dt_track=float(max(abs(r.t[i_ball] - r.t[i_pk]), abs(r.t[i_pad] - r.t[i_pk]))),
                dev=dev,
                dev_smooth=dev_s, acc_peak=float(acc.max()), acc_smooth=float(acc_s),
                dt_acc_force=float(abs(r.t[i_acc] - r.t[i_pk])),
                sensor_peak=float(sensor.max()), sensor_smooth=float(
                    np.abs(np.nan_to_num(s["sensor.rail_left_1p2.acceleration"])).max()))


def check_flat_contact_loss() -> Check:
    m = _flat_metrics()
    ok = m["minimum"] == 0.0 and m["min_overlap"] < 0 and m["peak"] > 1.5 * m["P0"]
    return Check(f"flat: contact lost, then impact above static load (Fig. 10, "
                 f"{FLAT_SPEED_KMH:g} km/h)",
                 "paper: force drops to zero, wheel separates, impact > static load",
                 f"min force {m['minimum'] / 1e3:.1f} kN, "
                 f"min overlap {m['min_overlap'] * 1e3:.3f} mm,"
                 f" peak {m['peak'] / 1e3:.1f} kN = {m['peak'] / m['P0']:.2f} x static",
                 "min = 0, overlap < 0, peak > 1.5 x static", ok)


def check_flat_track_impact() -> Check:
    m = _flat_metrics()
    P0 = m["P0"]
    ok = m["pad"] > 0.25 * P0 and m["ballast"] > 0.05 * P0 and m["dt_track"] < 3e-3
    return Check("flat: sleepers and ballast see the impact (Fig. 10)",
                 f"same run on smooth wheels, sleeper {m['sleeper']} under the impact",
                 f"increment over smooth: pad {m['pad'] / 1e3:.1f} kN, ballast (whole sleeper) "
                 f"{m['ballast'] / 1e3:.1f} kN, {m['dt_track'] * 1e3:.1f} ms from the force peak",
                 "pad > 25%, ballast > 5% of static load, within 3 ms", ok)


def check_flat_other_wheels() -> Check:
    m = _flat_metrics()
    dev, dev_s = m["dev"], m["dev_smooth"]
    ok = (dev[2] > 1.5 * max(dev[1], dev[3])   # left trailing: impact and vibration
          and dev[1] > 2 * dev_s[1] and dev[3] > 2 * dev_s[3])  # right wheels oscillate
    txt = ", ".join(f"{n}: {d / 1e3:.1f} kN (smooth {s / 1e3:.1f})"
                    for n, d, s in zip(WHEEL_NAMES, dev, dev_s))
    return Check("flat: left trailing wheel impacted, right wheels oscillate (Fig. 11)",
                 "paper: impact and vibration on left trailing, oscillation on the right",
                 f"max |F - static|: {txt}", "left trailing > 1.5 x right; right > 2 x smooth", ok)


def check_flat_rail_acceleration() -> Check:
    m = _flat_metrics()
    ok = (m["acc_peak"] > 10 * m["acc_smooth"] and m["dt_acc_force"] < 2e-3
          and m["sensor_peak"] > 10 * m["sensor_smooth"])
    return Check("flat: very sharp rail-acceleration peak at impact (Fig. 10)",
                 f"smooth run: {m['acc_smooth'] / 9.81:.1f} g under the wheel, "
                 f"{m['sensor_smooth'] / 9.81:.1f} g at the wayside sensor",
                 f"{m['acc_peak'] / 9.81:.0f} g under the wheel, {m['dt_acc_force'] * 1e3:.2f} ms "
                 f"from the force peak; {m['sensor_peak'] / 9.81:.0f} g at the sensor",
                 "> 10 x smooth, within 2 ms of the force peak", ok)


def check_hertz_patch() -> Check:
    """contact.patch 'hertz': the sub-spring patch on a rigid rail has Hertz's length (2a,
    hertz.py) from half to four times the static load."""
    from ..model.hertz import hertz_contact
    from ..model.system import CoupledSystem
    sc = load_scenario("paper_steady_state", {"contact.patch": "hertz"})
    con = CoupledSystem(sc).contact
    ds = con.s[1] - con.s[0]
    P0 = sc.vehicle.static_wheel_load()
    errs = []
    for q in (0.5, 1.0, 2.0, 4.0):
        hz = hertz_contact(q * P0, sc.vehicle.wheel_radius_m, sc.contact.rail_crown_radius_m,
                           sc.track.rail.youngs_modulus_pa, 0.3)
        _, f = con.rigid_rail_patch(q * P0)
        errs.append(np.count_nonzero(f) * ds - 2 * hz.a_m)
    worst = max(errs, key=abs)
    return Check("contact patch 'hertz': length at 0.5-4x the static load",
                 "Hertz's ellipse, 2a along the rail (13-27 mm)",
                 f"worst {worst * 1e3:+.2f} mm", "+-2 sub-spring spacings (0.5 mm)",
                 max(abs(e) for e in errs) <= 2 * ds + 1e-12, {"errors_m": errs})


#: (depth mm, speed km/h) of the TRACK_v3.0 cases the check reruns (peer.py has them all)
PEER_CASES = ((0.3, 60.0), (0.3, 117.0), (0.3, 160.0), (0.68, 60.0), (0.68, 117.0),
              (0.68, 160.0))


def check_peer_track_v3() -> Check:
    """rail_dyn with a point-like contact against TRACK_v3.0 (point Hertz) on its Newton-1979
    track over a 50 mm cosine rail dip: the impact peak."""
    from . import peer
    ref = {(r["depth_mm"], r["speed_kmh"]): r for r in peer.reference()}
    ratios = {}
    for d, v in PEER_CASES:
        pk, _, _, _ = peer.rail_dyn_dip(v, d, "point")
        ratios[(d, v)] = pk / ref[(d, v)]["peak_n"]
    worst = max(ratios.values(), key=lambda q: abs(q - 1))
    txt = ", ".join(f"{d:g} mm {v:g} km/h: {q:.3f}" for (d, v), q in ratios.items())
    return Check("peer code: impact peak against TRACK_v3.0 (Newton-1979 set)",
                 "TRACK_v3.0 in Octave, stored (rail_dyn/validation/track_v3)",
                 f"rail_dyn/TRACK {txt}", "+-8% (all 14 cases: 0.926-1.005)",
                 abs(worst - 1) < 0.08, {"ratios": ratios})


def check_window_time_domain() -> Check:
    """The 20-sleeper endless window against one long fixed track for the flat: contact
    force (peak, RMS deviation over 20 ms) and rail acceleration at the sensor beside the
    impact (peak, RMS)."""
    def metrics(**ov):
        r = run("paper_wheel_flat", every=1, output__sleepers=False, **ov)
        F, t = r.contact_force[:, 0], r.t
        i = int(np.argmax(F))
        w = (t >= t[i]) & (t < t[i] + 0.02)
        ws = (t >= t[i] - 0.002) & (t < t[i] + 0.018)
        acc = getattr(r, "sensor.rail_left_1p2.acceleration")
        P0 = r.meta["static_wheel_load_n"]
        return np.array([F[i], np.sqrt(np.mean((F[w] - P0) ** 2)), np.abs(acc[ws]).max(),
                         np.sqrt(np.mean(acc[ws] ** 2))])
    ref = metrics(track__mode="fixed", track__fixed_margin_sleepers=60,
                  integrator__kernel="compiled")
    err = metrics() / ref - 1
    names = ("force peak", "force RMS", "accel. peak", "accel. RMS")
    return Check("window ends: the flat's impact in the 20-sleeper window",
                 "one fixed track, 60 sleepers beyond the wheels",
                 ", ".join(f"{n} {e * 100:+.2f}%" for n, e in zip(names, err)), "+-2% each",
                 bool(np.all(np.abs(err) < 0.02)), {"errors": err})


ALL_CHECKS = [check_static_loads, check_winkler_eb_limit, check_winkler_paper,
              check_pinned_pinned, check_ballast_reading, check_symmetry, check_mirror,
              check_cutting_merging, check_convergence, check_sleeper_wavelength,
              check_half_wavelength_160, check_lead_trail, check_pad_third,
              check_flat_contact_loss, check_flat_track_impact, check_flat_other_wheels,
              check_flat_rail_acceleration, check_hertz_patch, check_window_time_domain,
              check_peer_track_v3]


if __name__ == "__main__":  # quick look: python -m rail_dyn.validation.checks
    for c in ALL_CHECKS:
        res = c()
        print(f"{'PASS' if res.passed else 'FAIL'} {res.name}: {res.result} "
              f"[ref {res.reference}; tol {res.tolerance}]", flush=True)
