"""Writes docs/validation.md and its figures: ``python -m rail_dyn.validation.report --out docs``.

Runs every check of ``checks.py`` (the tests run the same ones) and draws the equivalents of
the paper's Figs. 8-11 plus the receptance and the cutting-and-merging comparison.
"""

from __future__ import annotations

import argparse
import math
import platform
import time
from pathlib import Path

import numpy as np

from .. import load_scenario, receptance, static_equilibrium
from ..model.hertz import hertz_contact
from ..service.plots import _finish, _plt, plot_contact_forces, plot_wheel_response
from ..model.system import CoupledSystem
from . import checks as ck
from . import peer


def fig_steady_160(out: Path) -> Path:
    plt = _plt()
    r = ck.steady(160.0)
    fig, ax = plt.subplots(4, 1, figsize=(8, 9), sharex=True)
    x = r.travel
    ax[0].plot(x, r.wheel_displacement[:, 0] * 1e3, label="wheel w1_left")
    ax[0].plot(x, r.rail_displacement[:, 0] * 1e3, label="rail at contact")
    ax[0].set_ylabel("displacement\nmm (down)")
    for j, ls in ((1, "-"), (5, "--")):
        ax[1].plot(x, r.sleeper_history(j, "sleeper_displacement")[:, 0] * 1e3, ls,
                   label=f"T{j} rail seat (left)")
        ax[1].plot(x, r.sleeper_history(j, "sleeper_centre_displacement") * 1e3, ls,
                   label=f"Tc{j} sleeper centre")
        ax[2].plot(x, r.sleeper_history(j, "pad_force")[:, 0] / 1e3, ls, label=f"P{j} pad (left)")
    ax[1].set_ylabel("sleeper\nmm (down)")
    ax[2].set_ylabel("pad force\nkN")
    ax[3].plot(x, r.contact_force[:, 0] / 1e3)
    ax[3].set_ylabel("contact force\nw1_left kN")
    ax[3].set_xlabel("travel of the leading wheelset (m); sleeper k at k x 0.6069 m")
    for a in ax:
        a.grid(alpha=0.3)
        if a.get_legend_handles_labels()[0]:
            a.legend(fontsize=7, loc="upper right")
    ax[0].set_title("Steady state at 160 km/h (cf. paper Fig. 8)")
    p = _finish(fig, out / "fig08_steady_state_160kmh.png")
    return p


def fig_speeds(out: Path) -> Path:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(8, 6))
    for i, (v, r) in enumerate(ck.steady_speeds().items()):
        m = r.travel > 0.3
        ax.plot(r.travel[m], r.contact_force[m, 0] / 1e3 + 10 * i, lw=0.8,
                label=f"{v:g} km/h (+{10 * i} kN)")
    ax.set_xlabel("travel (m); sleepers every 0.6069 m")
    ax.set_ylabel("contact force w1_left (kN), offset per speed")
    ax.set_title("Steady-state contact force at several speeds (cf. paper Fig. 9)")
    ax.legend(fontsize=8, ncol=2)
    ax.grid(alpha=0.3)
    p = _finish(fig, out / "fig09_contact_force_speeds.png")
    return p


def fig_flat_track(out: Path) -> Path:
    plt = _plt()
    r = ck.flat()
    m = ck._flat_metrics()
    j = m["sleeper"]
    fig, ax = plt.subplots(3, 1, figsize=(8, 7), sharex=True)
    x = r.travel
    ax[0].plot(x, r.sleeper_history(j, "pad_force")[:, 0] / 1e3, label="pad, left seat")
    ax[0].plot(x, r.sleeper_history(j, "ballast_force") / 1e3, label="ballast, whole sleeper")
    ax[0].set_ylabel(f"sleeper {j}\nforces kN")
    ax[1].plot(x, r.sleeper_history(j, "sleeper_displacement")[:, 0] * 1e3)
    ax[1].set_ylabel("left rail seat\nmm (down)")
    ax[2].plot(x, r["sensor.rail_left_1p2.acceleration"] / 9.81, lw=0.6)
    ax[2].set_ylabel("rail accel. at\n1.2 m, left (g)")
    ax[2].set_xlabel("travel of the leading wheelset (m)")
    for a in ax:
        a.grid(alpha=0.3)
    ax[0].legend(fontsize=8)
    ax[0].set_title("Wheel flat: track responses (cf. paper Fig. 10)")
    p = _finish(fig, out / "fig10b_flat_track.png")
    return p


def fig_receptance(out: Path) -> tuple[Path, dict]:
    plt = _plt()
    f = np.geomspace(20, 3000, 500)
    fig, ax = plt.subplots(figsize=(8, 5))
    data = {}
    for reading, ls in (("per_rail_seat", "-"), ("per_sleeper", ":")):
        sc = load_scenario("paper_steady_state", {"track.ballast.reading": reading})
        for pos in ("sleeper", "midspan"):
            h = np.abs(receptance(sc, f, pos, "left", n_sleepers=40))
            data[(reading, pos)] = h
            ax.loglog(f, h, ls, label=f"{pos}, ballast {reading}")
    ax.axvline(73, color="0.5", lw=0.8, ls="--")
    ax.text(75, ax.get_ylim()[0] * 2, "73 Hz", fontsize=8)
    pp = ck.check_pinned_pinned().values["f_timoshenko"]
    ax.axvline(pp, color="0.5", lw=0.8, ls="-.")
    ax.text(pp * 1.02, ax.get_ylim()[0] * 2, "pinned-pinned\n(Timoshenko)", fontsize=8)
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("|receptance| (m/N), force and response on the left rail")
    ax.set_title("Track point receptance from the FE matrices (40 sleepers)")
    ax.legend(fontsize=8)
    ax.grid(alpha=0.3, which="both")
    p = _finish(fig, out / "receptance.png")
    return p, data


def fig_cutting(out: Path) -> Path:
    plt = _plt()
    ov = dict(speed_kmh=100.0, distance_m=2.5)
    e = ck.run("paper_steady_state", every=1, **ov)
    fx = ck.run("paper_steady_state", every=1, track__mode="fixed", **ov)
    n = min(len(e.t), len(fx.t))
    fig, ax = plt.subplots(2, 1, figsize=(8, 6), sharex=True)
    ax[0].plot(fx.travel[:n], fx.contact_force[:n, 0] / 1e3, label="long fixed track")
    ax[0].plot(e.travel[:n], e.contact_force[:n, 0] / 1e3, "--", label="endless (cut & merge)")
    ax[0].set_ylabel("contact force\nw1_left kN")
    ax[0].legend(fontsize=8)
    ax[1].plot(fx.travel[:n], fx.rail_acceleration[:n, 0] / 9.81, label="long fixed track")
    ax[1].plot(e.travel[:n], e.rail_acceleration[:n, 0] / 9.81, "--", label="endless")
    ax[1].set_ylabel("rail accel. at\ncontact (g)")
    ax[1].set_xlabel("travel (m)")
    for a in ax:
        a.grid(alpha=0.3)
    ax[0].set_title("Cutting and merging vs one long track, smooth, 100 km/h")
    p = _finish(fig, out / "cutting_merging.png")
    return p


def sleeper_sensitivity() -> list[tuple]:
    """(label, EI or None for rigid, static rail deflection m, full-track resonance Hz,
    rail-on-pad resonance Hz, flat peak N) for a range of sleeper bending stiffnesses."""
    rows = []
    cases = [("timber-like, half", 0.8e6), ("the former timber assumption", 1.3e6),
             ("default: concrete, 180 kg", None), ("twice", 3.2e6), ("rigid", "rigid")]
    default = load_scenario("paper_steady_state").track.sleeper.bending_stiffness_n_m2
    f = np.arange(30.0, 700.0, 2.0)
    for label, ei in cases:
        ov = ({"track.sleeper.rigid": True} if ei == "rigid" else
              {"track.sleeper.bending_stiffness_n_m2": ei or default})
        st = static_equilibrium(load_scenario("paper_wheel_flat", ov))
        a = np.abs(receptance(load_scenario("paper_steady_state", ov), f, "sleeper", "both",
                              n_sleepers=40))
        peaks = [float(f[i]) for i in range(1, len(f) - 1) if a[i] > a[i - 1] and a[i] > a[i + 1]]
        high = [p for p in peaks if p > 200.0]
        kw = {k.replace(".", "__"): v for k, v in ov.items()}
        r = ck.flat(output__sleepers=False, **kw)
        rows.append((label, ei or default, float(st.rail_deflection[0]), peaks[0],
                     high[0] if high else math.nan, float(r.peak_contact_force[0])))
    return rows


PATCH_LOADS_N = (74.2e3, 148.4e3, 300e3, 600e3)

#: what the peer comparison shows, written from the table once it was measured
PEER_DISCUSSION = (
    "With the point-like contact, rail_dyn's track, vehicle and stepping reproduce TRACK's "
    "impact peaks within 1-4 % in 12 of the 14 cases and within 7.4 % in all (the worst at 60 "
    "km/h: 0.963 and 0.926; the cause is not isolated: TRACK's rail has 80 elements a bay "
    "and a 1 mm mesh over the dip where rail_dyn has 4 elements of 0.2 m, and TRACK steps at "
    "40 us where rail_dyn takes 4.6-14 us), and the minima (loss of contact from 140 km/h) "
    "within a few kN. What remains between the models is the contact itself. A point "
    "spring follows the dip to its full depth; a wheel of 0.46 m cannot: the 0.68 mm dip's "
    "bottom has a radius of curvature of 0.19 m, so the wheel bridges it and its centre "
    "drops 0.47 mm, not 0.68 (0.298 of the 0.3 mm dip, whose bottom radius is 0.42 m). Hence "
    "the patch models' lower peaks, and far lower on the deep dip at speed (Hertz's patch "
    "0.70-0.83 of TRACK at 117-160 km/h, the paper's 0.60-0.71). This geometric filter is "
    "physics, not a defect of the distributed contact: TRACK's point spring overestimates "
    "the impact of any dip sharper than the wheel. The patch's length adds a second, "
    "smaller filter (the paper's patch is 5-15 % below Hertz's at 100-160 km/h). "
    "Published measurements: the stored public copies hold only abstracts of Newton & Clark "
    "(1979), Dong & Sankar (1994), Wu & Thompson (2002) and Johansson & Nielsen (2003); no "
    "measured impact force against speed could be read from them, and none is quoted here. "
    "The check 'peer code' reruns six of the cases (+-8 %).")
WINDOW_DISCUSSION = (
    "At 20 sleepers the quantities a wayside user takes from a run are within 1.1 % of the "
    "long track: the 2 % target holds as the window is. The receptance target (5 % from 20 "
    "Hz to 3 kHz) does not: near the pinned-pinned resonance the error reaches 19-24 %, and "
    "8-9 % at 500-950 Hz and above 1,150 Hz. Graded absorbing zones of damping in the outer "
    "bays (tried) brought 500-950 Hz to 3-4 % but did nothing near "
    "pinned-pinned, where the waves are at the edge of a stop band of the periodic track, "
    "hardly propagate and decay slowly: a zone a few bays long cannot absorb them. Nor do "
    "rotational dampers at the rail ends (on the section rotation; the bending wave's "
    "rotational impedance EI k / omega is 5.5 kN m s at 1 kHz): at 10 kN m s they bring "
    "500-950 Hz to 2.4-3.6 % and above 1,150 Hz to 3.7-3.9 % but leave 14-16 % near "
    "pinned-pinned (measured, not adopted). The "
    "window's length does: 40 sleepers 5 %, 60 sleepers under 1 %, at about 3x the CPU of "
    "the 20-sleeper run (kernel 'auto' takes the compiled kernel above 40 sleepers; the "
    "modal kernel, `integrator.kernel: modal`, is a little faster at 60 once its basis is "
    "cached, 66 s the first time). The default stays the paper's 20; use "
    "`track.window_sleepers: 60` for the rail's response above 500 Hz (receptances, rail "
    "vibration spectra).")


def contact_patch_rows() -> list[dict]:
    """Patch length and peak load per length along the rail, round wheel on a rigid smooth
    rail, Hertz (hertz.py) against the sub-spring bed with each ``contact.patch``."""
    beds = {}
    for patch in ("winkler", "hertz"):
        sc = load_scenario("paper_steady_state", {"contact.patch": patch})
        beds[patch] = (sc, CoupledSystem(sc).contact)
    sc = beds["winkler"][0]
    rows = []
    for P in PATCH_LOADS_N:
        hz = hertz_contact(P, sc.vehicle.wheel_radius_m, sc.contact.rail_crown_radius_m,
                           sc.track.rail.youngs_modulus_pa, 0.3)
        row = {"load_n": P, "hertz_length_m": 2 * hz.a_m, "hertz_peak_n_per_m":
               1.5 * P / (2 * hz.a_m)}  # q(x) = (3P / 4a)(1 - x^2/a^2)
        for patch, (_, con) in beds.items():
            _, f = con.rigid_rail_patch(P)
            ds = con.s[1] - con.s[0]
            row[f"{patch}_length_m"] = float(np.count_nonzero(f) * ds)
            row[f"{patch}_peak_n_per_m"] = float(f.max() / ds)
        rows.append(row)
    return rows


def fig_contact_patch(out: Path) -> Path:
    plt = _plt()
    fig, ax = plt.subplots(figsize=(7, 3.8))
    sc = load_scenario("paper_steady_state")
    for P, ls in ((148.4e3, "-"), (600e3, "--")):
        hz = hertz_contact(P, sc.vehicle.wheel_radius_m, sc.contact.rail_crown_radius_m,
                           sc.track.rail.youngs_modulus_pa, 0.3)
        x = np.linspace(-hz.a_m, hz.a_m, 201)
        ax.plot(x * 1e3, 0.75 * P / hz.a_m * (1 - (x / hz.a_m) ** 2) / 1e6, "k" + ls, lw=2.5,
                alpha=0.5, label=f"Hertz, {P / 1e3:.0f} kN")
        for patch, c in (("winkler", "C0"), ("hertz", "C2")):
            sc_p = load_scenario("paper_steady_state", {"contact.patch": patch})
            con = CoupledSystem(sc_p).contact
            _, f = con.rigid_rail_patch(P)
            ax.plot(con.s * 1e3, f / (con.s[1] - con.s[0]) / 1e6, c + ls,
                    label=f"sub-springs, patch {patch!r}, {P / 1e3:.0f} kN")
    ax.set_xlim(-22, 22)
    ax.set_xlabel("distance along the rail from the wheel centre (mm)")
    ax.set_ylabel("load per length (kN/mm)")
    ax.set_title("Contact patch on a rigid rail, paper's wheel (0.4572 m) and crown (0.254 m)")
    ax.legend(fontsize=7)
    return _finish(fig, out / "contact_patch.png")


def patch_flat_rows(speeds=(20.0, 40.0, 60.0, 80.0, 100.0, 120.0, 140.0, 160.0)) -> list[tuple]:
    """(speed km/h, flat peak N with patch 'winkler', with 'hertz'): the paper's flat case."""
    rows = []
    for v in speeds:
        pk = [float(ck.flat(output__sleepers=False, speed_kmh=v,
                            contact__patch=p).peak_contact_force[0]) for p in ("winkler", "hertz")]
        rows.append((v, *pk))
    return rows


WINDOW_BANDS_HZ = ((20.0, 500.0), (500.0, 950.0), (950.0, 1150.0), (1150.0, 3000.0))


def window_receptance_rows(windows=(20, 30, 40, 60, 80), ref_sleepers=160) -> list[tuple]:
    """(sleepers, position, largest |R| error against a ref_sleepers track per band, %):
    the window ends' reflections, left rail, 20 Hz to 3 kHz in 5 Hz steps."""
    sc = load_scenario("paper_steady_state")
    f = np.arange(20.0, 3000.0 + 1.0, 5.0)
    rows = []
    for pos in ("sleeper", "midspan"):
        ref = np.abs(receptance(sc, f, pos, "left", n_sleepers=ref_sleepers))
        for n in windows:
            e = np.abs(np.abs(receptance(sc, f, pos, "left", n_sleepers=n)) / ref - 1)
            rows.append((n, pos, [100 * float(e[(f >= a) & (f <= b)].max())
                                  for a, b in WINDOW_BANDS_HZ]))
    return rows


def window_time_rows(windows=(20, 40, 60)) -> list[tuple]:
    """The flat case (paper_wheel_flat) in endless windows against one long fixed track (60
    sleepers beyond the outer wheels): relative errors of the contact force's peak and RMS
    deviation from the static load over 20 ms from the peak, of the rail acceleration at the
    sensor beside the impact (peak and RMS from 2 ms before the peak to 18 ms after) and the
    CPU time of the run (numba basis cached)."""
    import time as _time

    from ..stepping.simulation import Simulation

    def one(ov):
        sc = load_scenario("paper_wheel_flat", {"output.sleepers": False, **ov})
        Simulation(sc).run(every=1)  # compile and cache first
        t0 = _time.process_time()
        r = Simulation(sc).run(every=1)
        cpu = _time.process_time() - t0
        F, t = r.contact_force[:, 0], r.t
        i = int(np.argmax(F))
        w = (t >= t[i]) & (t < t[i] + 0.02)
        ws = (t >= t[i] - 0.002) & (t < t[i] + 0.018)
        acc = getattr(r, "sensor.rail_left_1p2.acceleration")
        P0 = sc.vehicle.static_wheel_load()
        return (np.array([F[i], np.sqrt(np.mean((F[w] - P0) ** 2)), np.abs(acc[ws]).max(),
                          np.sqrt(np.mean(acc[ws] ** 2))]), cpu)

    ref, cpu_ref = one({"track.mode": "fixed", "track.fixed_margin_sleepers": 60,
                        "integrator.kernel": "compiled"})
    rows = [("fixed, 60 beyond the wheels", *ref, cpu_ref)]
    for n in windows:
        m, cpu = one({"track.window_sleepers": n})
        rows.append((f"endless, {n}", *(100 * (m / ref - 1)), cpu))
    return rows


def fig_window(out: Path) -> Path:
    plt = _plt()
    sc = load_scenario("paper_steady_state")
    f = np.arange(300.0, 3000.0 + 1.0, 2.0)
    fig, ax = plt.subplots(figsize=(7.5, 3.8))
    ax.semilogy(f, np.abs(receptance(sc, f, "midspan", "left", n_sleepers=160)), "k", lw=2.5,
                alpha=0.5, label="160 sleepers (reference)")
    for n, c in ((20, "C3"), (40, "C1"), (60, "C0")):
        ax.semilogy(f, np.abs(receptance(sc, f, "midspan", "left", n_sleepers=n)), c, lw=1,
                    label=f"{n}-sleeper window")
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("|receptance| at mid-span (m/N)")
    ax.set_title("Window ends: point receptance, left rail, rail-end dampers at both ends")
    ax.legend(fontsize=8)
    return _finish(fig, out / "window_receptance.png")


HALF_WAVE_VARIANTS = (
    ("default", {}),
    ("60-sleeper window", {"track__window_sleepers": 60}),
    ("rigid sleeper", {"track__sleeper__rigid": True}),
    ("rigid sleeper, 60-sleeper window", {"track__sleeper__rigid": True,
                                          "track__window_sleepers": 60}),
    ("Hertz's contact patch", {"contact__patch": "hertz"}),
    ("point pads", {"track__pad__model": "point"}),
)


def half_wavelength_rows(speeds=(120.0, 140.0, 160.0)) -> list[tuple[str, list[float]]]:
    """A(2/a)/A(1/a) of the steady contact-force ripple at ``speeds`` per model variant."""
    rows = []
    for label, ov in HALF_WAVE_VARIANTS:
        q = []
        for v in speeds:
            a1, a2, _ = ck.dominant_harmonics(ck.steady(v, **ov))
            q.append(a2 / a1)
        rows.append((label, q))
    return rows


ELEMENT_BANDS_HZ = ((20.0, 1000.0), (1000.0, 2000.0), (2000.0, 3000.0))


def elements_rows(ns=(4, 8, 16), ref_n=32, sleepers=80) -> list[tuple]:
    """(elements a bay, position, largest |R| difference from ref_n elements per band, %):
    the rail's discretisation, on one 80-sleeper track (its ends do not matter here)."""
    f = np.arange(20.0, 3000.0 + 1.0, 10.0)
    rows = []
    for pos in ("sleeper", "midspan"):
        sc = load_scenario("paper_steady_state", {"track.elements_per_bay": ref_n})
        ref = np.abs(receptance(sc, f, pos, "left", n_sleepers=sleepers))
        for n in ns:
            sc = load_scenario("paper_steady_state", {"track.elements_per_bay": n})
            e = np.abs(np.abs(receptance(sc, f, pos, "left", n_sleepers=sleepers)) / ref - 1)
            rows.append((n, pos, [100 * float(e[(f >= a) & (f <= b)].max())
                                  for a, b in ELEMENT_BANDS_HZ]))
    return rows


def elements_flat_rows(ns=(4, 8)) -> list[tuple]:
    """(elements a bay, flat peak N, CPU s) of the paper's flat case, kernel 'auto'."""
    import time as _time

    from ..stepping.simulation import Simulation
    rows = []
    for n in ns:
        sc = load_scenario("paper_wheel_flat", {"track.elements_per_bay": n,
                                                "output.sleepers": False})
        Simulation(sc).run(every=1)  # compile, and the modal basis, first
        t0 = _time.process_time()
        r = Simulation(sc).run(every=1)
        rows.append((n, float(r.peak_contact_force[0]), _time.process_time() - t0))
    return rows


def merge_state_table() -> list[tuple[str, float, float]]:
    rows = []
    ov = dict(speed_kmh=100.0, distance_m=2.5)
    fx = ck.run("paper_steady_state", every=1, track__mode="fixed", **ov)
    for state in ("extend", "static", "zero"):
        e = ck.run("paper_steady_state", every=1, track__merge_state=state, **ov)
        n = min(len(e.t), len(fx.t))
        m = e.travel[:n] > 0.2
        rows.append((state, float(np.abs(e.contact_force[:n] - fx.contact_force[:n]).max()),
                     float(np.abs(e.rail_acceleration[:n][m]).max())))
    return rows


def write(outdir: Path) -> Path:
    t0 = time.time()
    fig_dir = outdir / "figures"
    fig_dir.mkdir(parents=True, exist_ok=True)
    results = []
    for fn in ck.ALL_CHECKS:
        print(f"  {fn.__name__} ...", flush=True)
        results.append(fn())
    figs = {
        "fig08": fig_steady_160(fig_dir),
        "fig09": fig_speeds(fig_dir),
        "fig10a": plot_wheel_response(ck.flat(), fig_dir / "fig10a_flat_wheel.png", 0),
        "fig10b": fig_flat_track(fig_dir),
        "fig11": plot_contact_forces(ck.flat(), fig_dir / "fig11_flat_four_wheels.png",
                                     "Wheel flat on w1_left: the four contact forces "
                                     "(cf. paper Fig. 11)"),
        "cut": fig_cutting(fig_dir),
    }
    figs["rec"], _ = fig_receptance(fig_dir)
    figs["patch"] = fig_contact_patch(fig_dir)
    patch_rows = contact_patch_rows()
    patch_flat = patch_flat_rows()
    print("  peer comparison (TRACK_v3.0) ...", flush=True)
    peer_rows = peer.comparison()
    figs["peer"] = peer.figure(peer_rows, fig_dir / "peer_track_v3_newton_1979.png")
    figs["window"] = fig_window(fig_dir)
    print("  window length ...", flush=True)
    win_rec = window_receptance_rows()
    win_time = window_time_rows()
    print("  elements per bay ...", flush=True)
    el_rows = elements_rows()
    el_flat = elements_flat_rows()
    sens = sleeper_sensitivity()
    merge = merge_state_table()
    ballast = next(c for c in results if c.name.startswith("ballast"))
    half = next(c for c in results if "160 km/h" in c.name)
    rel = lambda p: p.relative_to(outdir).as_posix()  # noqa: E731
    flat_sc = load_scenario("paper_wheel_flat")
    lines = [
        "# Validation of the rail_dyn core",
        "",
        "Generated by `make validation` (`python -m rail_dyn.validation.report --out docs`) on "
        f"{time.strftime('%Y-%m-%d')}, {platform.machine()}, Python {platform.python_version()}"
        f", in {time.time() - t0:.0f} s. The same checks run as tests "
        "(`test/test_validation.py`); each computes its reference independently of the model "
        "code (`rail_dyn/validation/analytic.py`, hand statics, or a second configuration).",
        "",
        "## Checks",
        "",
        "| check | reference | result | tolerance | passed |",
        "|---|---|---|---|---|",
    ]
    for c in results:
        mark = "yes" if c.passed else "**no** (see below)"
        lines.append(f"| {c.name} | {c.reference} | {c.result} | {c.tolerance} | {mark} |")
    lines += [
        "",
        "## Ballast reading",
        "",
        "Appendix A gives 40 MN/m and 50 kN s/m for the ballast without saying per what. Two "
        "facts of the paper decide it: the sleeper's rigid-body resonance in the track is about "
        "73 Hz (its reference [12]) and the pad force is about one third of the contact force. "
        f"Computed with the model: {ballast.result}. The full-track resonance (the first peak of "
        "the receptance above a sleeper, rails and sleepers bouncing on the ballast) separates "
        "the two readings clearly; the pad-force ratio is about one third for both (it depends "
        "mostly on the rail's bending stiffness against the support stiffness) and does not "
        "decide. **Reading used: per rail seat** (80 MN/m and 100 kN s/m under each sleeper, "
        "shared by its seven springs in proportion to their tributary lengths). Recorded in "
        "`config/paper_parameters.yaml` (`track.ballast.reading`).",
        "",
        f"![receptance]({rel(figs['rec'])})",
        "",
        "## Figures equivalent to the paper's",
        "",
        f"Fig. 8, steady state at 160 km/h: ![fig8]({rel(figs['fig08'])})",
        "",
        f"Fig. 9, contact force at several speeds: ![fig9]({rel(figs['fig09'])})",
        "",
        f"Fig. 10, the flat ({flat_sc.defects[0].length_m * 1e3:g} mm fresh flat, eq. 9, on the "
        f"left leading wheel, {flat_sc.speed_kmh:g} km/h): ![fig10a]({rel(figs['fig10a'])})",
        f"![fig10b]({rel(figs['fig10b'])})",
        "",
        f"Fig. 11, the four contact forces: ![fig11]({rel(figs['fig11'])})",
        "",
        "## Known discrepancy: the half-spacing wavelength at 160 km/h",
        "",
        "The paper reports that at 160 km/h the ripple's wavelength halves. In this model the "
        f"half-spacing harmonic does grow towards 160 km/h ({half.result}), the largest ratio "
        "of the speeds from 80 km/h up, and the full-track resonance (76 Hz) is indeed at the "
        "sleeper-passing frequency (73 Hz at 160 km/h), but the spacing harmonic still "
        "dominates. The paper's sleeper and support parameters that were lost (sleeper "
        "bending stiffness, pad length, the exact pad/ballast distribution) would change this "
        "balance; we have not tuned them to force the observation. The test for it is marked "
        "`xfail(strict=True)`: it fails loudly if a change makes the model reproduce it.",
        "",
        "Revisited after the sleeper became concrete, and with the other choices that act on "
        "it, A(2/a)/A(1/a) at 120, 140 and 160 km/h:",
        "",
        "| model | 120 km/h | 140 km/h | 160 km/h |",
        "|---|---|---|---|",
    ]
    for label, q in half_wavelength_rows():
        lines.append(f"| {label} | " + " | ".join(f"{x:.3f}" for x in q) + " |")
    lines += [
        "",
        "None reaches 1. The window's ends, the sleeper's bending and the contact patch "
        "hardly move it; the pad model does most (a point pad, which lets the rail's "
        "deflection between the supports vary more, more than doubles it), still well short.",
        "",
        "## Cutting and merging",
        "",
        "A unit merged at the leading end needs a state. Setting it to rest, or to the static "
        "deflection of the start, leaves micrometre mismatches against the window's last node; "
        "on the stiff and light rail elements they give rail accelerations of hundreds of g that "
        "travel back to the wheels. The default (`track.merge_state: extend`) continues the end "
        "node quasi-statically into the new unit (u, v and a through -K_nn^-1 K_nb). Against one "
        "long fixed track, smooth, 100 km/h, 2.5 m:",
        "",
        "| merge_state | max contact-force difference (N) | peak rail accel. at contact (g) |",
        "|---|---|---|",
    ]
    acc_fixed = ck.check_cutting_merging().values["acc_fixed"]
    for state, df, acc in merge:
        lines.append(f"| {state} | {df:.0f} | {acc / 9.81:.1f} |")
    lines += [
        f"| (fixed track) | 0 | {acc_fixed / 9.81:.1f} |",
        "",
        f"![cutting]({rel(figs['cut'])})",
        "",
        "## Window length and its ends",
        "",
        "Bending waves reflect at the window's ends (the end dampers act on the vertical DOF). "
        "The point receptance of the left rail against a 160-sleeper track, largest error per "
        "band (%), 20 Hz to 3 kHz in 5 Hz steps (the pinned-pinned resonance is near 1 kHz):",
        "",
        "| sleepers | position | " + " | ".join(f"{a:g}-{b:g} Hz" for a, b in WINDOW_BANDS_HZ)
        + " |",
        "|---|---|" + "---|" * len(WINDOW_BANDS_HZ),
    ]
    for n, pos, errs in win_rec:
        lines.append(f"| {n} | {pos} | " + " | ".join(f"{e:.1f}" for e in errs) + " |")
    lines += [
        "",
        f"![window]({rel(figs['window'])})",
        "",
        "What a user takes from a run, the flat case (paper_wheel_flat) in endless windows "
        "against one long fixed track (60 sleepers beyond the outer wheels), errors in %; "
        "contact force: its peak and the RMS of its deviation from the static load over the "
        "20 ms from the peak; rail acceleration at the sensor beside the impact: its peak and "
        "RMS from 2 ms before the peak to 18 ms after; CPU time of the 2 m run (s, this "
        "machine, kernel 'auto', numba and the modal basis cached):",
        "",
        "| track | force peak | force RMS | accel. peak | accel. RMS | CPU (s) |",
        "|---|---|---|---|---|---|",
    ]
    name, *ref, cpu = win_time[0]
    lines.append(f"| {name} (reference) | {ref[0] / 1e3:.1f} kN | {ref[1] / 1e3:.2f} kN | "
                 f"{ref[2]:.0f} m/s^2 | {ref[3]:.0f} m/s^2 | {cpu:.1f} |")
    for name, *err, cpu in win_time[1:]:
        lines.append(f"| {name} | " + " | ".join(f"{e:+.2f}" for e in err) + f" | {cpu:.1f} |")
    lines += [
        "",
        WINDOW_DISCUSSION,
        "",
        "## Rail elements per sleeper bay",
        "",
        "`track.elements_per_bay` (the paper's 4; a multiple of 4). The point receptance of "
        "the left rail on one 80-sleeper track against 32 elements a bay, largest difference "
        "per band (%), 10 Hz steps:",
        "",
        "| elements a bay | position | "
        + " | ".join(f"{a:g}-{b:g} Hz" for a, b in ELEMENT_BANDS_HZ) + " |",
        "|---|---|" + "---|" * len(ELEMENT_BANDS_HZ),
    ]
    for n, pos, errs in el_rows:
        lines.append(f"| {n} | {pos} | " + " | ".join(f"{e:.2f}" for e in errs) + " |")
    lines += [
        "",
        "The paper's flat case (CPU time of the 2 m run, this machine, kernel 'auto', caches "
        "warm):",
        "",
        "| elements a bay | flat peak (kN) | CPU (s) |",
        "|---|---|---|",
    ]
    for n, pk, cpu in el_flat:
        lines.append(f"| {n} | {pk / 1e3:.1f} | {cpu:.1f} |")
    lines += [
        "",
        "Four elements a bay are within 0.8 % at mid-span below 1 kHz, 4.3 % over the sleeper "
        "near the pinned-pinned resonance, and up to 9 % at 1-3 kHz, where the resonances' "
        "shifts dominate; eight are 2.5-3x closer (3.8 % at worst), sixteen within 1.3 %. The "
        "impact peak moves by 0.5 %, for 1.6x the CPU time. Time-domain runs take 4 or 8: the "
        "contact evaluates the rail under a wheel on two elements, so for 8 the sub-spring "
        "window must fit one element (0.076 m each side at the paper's spacing: wheel flats "
        "up to 0.11 m; checked against a per-spring evaluation of the rail, 5e-10 of the peak "
        "for a 50 mm flat and 1.4e-4 for a 0.1 m one). The receptance takes any multiple of "
        "4.",
        "",
        "## Sensitivity to the sleeper's bending stiffness (an assumption)",
        "",
        "| sleeper | EI (N m^2) | static rail deflection (mm) | full-track resonance (Hz) "
        "| rail-on-pad resonance (Hz) | flat peak force, paper case (kN) |",
        "|---|---|---|---|---|---|",
    ]
    for label, ei, w, f1, f2, pk in sens:
        eis = ei if isinstance(ei, str) else f"{ei:.3g}"
        lines.append(f"| {label} | {eis} | {w * 1e3:.3f} | {f1:.0f} | {f2:.0f} | "
                     f"{pk / 1e3:.1f} |")
    lines += [
        "",
        "Resonances: the first peak of the point receptance above a sleeper (rails and sleepers "
        "on the ballast) and the first above 200 Hz (the rail on its pads), 40-sleeper track, "
        "2 Hz steps. The sleeper is concrete: a 2.36 m sleeper of 180 kg is 76 kg/m, a "
        "0.08-0.11 m^2 section at a hardwood's 700-1,000 kg/m^3 (no timber tie is that big; a 7 "
        "x 9 in tie of this length weighs 70-95 kg) but 0.0299 m^2 at prestressed concrete's "
        "2,550 kg/m^3 (EN 1991-1-1), a light monoblock about two thirds of a B70's section. "
        "Its EI, 1.6e6 N m^2, is E = 38 GPa (EN 1992-1-1, C55/67) times the second moment of "
        "that mean section (0.229 m wide, 0.131 m deep). Real monoblocks are deeper at the "
        "rail seats than at the centre; the table shows what a factor of two either way does. "
        "`track.sleeper.rigid: true` gives the common benchmarks' rigid sleeper.",
        "",
        "## The contact patch",
        "",
        "The paper's sub-springs (section 2.3) sit on the wheel's own profile, so the patch is "
        "sqrt(2 R delta) each side of the centre. Hertz's ellipse for the same wheel on the "
        "rail crown (0.254 m) has the semi-axis a with a^2 = R delta / 0.91 along the rail "
        "(`rail_dyn/model/hertz.py`, Johnson's equations): the paper's patch is 1.35x too "
        "long, and its load per length 26 % too low at the centre, at every load (a^2/delta is a "
        "constant of the geometry). Hertz's load along the rail, the pressure integrated "
        "across, is a parabola, exactly what a bed of springs on a parabolic profile gives; "
        "so scaling the bed's round profile by 2 R delta / a^2 (1.81 for the paper's wheel "
        "and rail; Ford & Thompson 2006 use 2, i.e. half the radius, for a circular contact) "
        "gives Hertz's patch length and load distribution at every load, with the same "
        "Hertz force law. That is `contact.patch: hertz`; a defect keeps its true depth "
        "(only the round part of the profile is scaled). Round wheel on a rigid smooth rail:",
        "",
        "| load (kN) | Hertz 2a (mm) | 'winkler' patch (mm) | 'hertz' patch (mm) | Hertz peak "
        "(kN/mm) | 'winkler' peak (kN/mm) | 'hertz' peak (kN/mm) |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in patch_rows:
        lines.append(
            f"| {r['load_n'] / 1e3:.1f} | {r['hertz_length_m'] * 1e3:.2f} | "
            f"{r['winkler_length_m'] * 1e3:.2f} | {r['hertz_length_m'] * 1e3:.2f} | "
            f"{r['hertz_peak_n_per_m'] / 1e6:.2f} | {r['winkler_peak_n_per_m'] / 1e6:.2f} | "
            f"{r['hertz_peak_n_per_m'] / 1e6:.2f} |")
    lines += [
        "",
        f"![patch]({rel(figs['patch'])})",
        "",
        "Patch lengths counted in whole sub-springs (0.25 mm). The effect on the paper's flat "
        "(50 mm fresh flat, paper_wheel_flat) at each speed:",
        "",
        "| speed (km/h) | peak, 'winkler' (kN) | peak, 'hertz' (kN) | ratio |",
        "|---|---|---|---|",
    ]
    for v, pw, ph in patch_flat:
        lines.append(f"| {v:g} | {pw / 1e3:.1f} | {ph / 1e3:.1f} | {ph / pw:.3f} |")
    lines += [
        "",
        "The shorter patch filters the flat less: above 80 km/h, where the wheel leaves the "
        "rail and lands on it, the landing is up to 14 % harder. Below, the answer is mixed "
        "(the flat is followed, not jumped, and where in the ripple it falls decides). The "
        "default stays the paper's patch, so that the model is the paper's and its figures "
        "are reproduced; 'hertz' is the physically consistent patch (an elastic half-space "
        "gives Hertz's length) and the one to use for impact magnitudes.",
        "",
        "## Peer code: TRACK_v3.0 on its Newton-1979 input set",
        "",
        "TRACK_v3.0 (C. Shen, TU Delft; github.com/chetshen/TRACK_v3.0, branch ciem5220, "
        "commit e1142c5) is a public MATLAB FE code: Timoshenko rails on discrete pads, "
        "sleepers and ballast, an implicit Newmark step of 1/25,000 s, and a point Hertz "
        "spring. It ran here in GNU Octave 7.3 (Debian) with a shim for MATLAB's round(x, n) "
        "and its prompts answered on stdin: `rail_dyn/validation/track_v3/run_track_v3.sh`. "
        "The case is its 'wheelflat benchmark' (a 50 mm long cosine rail dip, 0.3 mm deep; and "
        "0.68 mm, the chord depth of a fresh 50 mm flat on this 0.46 m wheel) on its "
        "'Newton 1979' input set (`get_input_Newton_1979.m`: a 500 kg wheel pressed by 82 kN, "
        "0.8 m sleeper spacing, 200 MN/m pads, C_H = 1e11), the dip 0.2 m past a sleeper. "
        "rail_dyn ran the same track and wheel (`track_v3/newton_1979.yaml`: the mass of the "
        "four-wheel vehicle carried by a soft primary, so that each axle box sees a nearly "
        "constant load, a rigid sleeper, point pads, the same 16 m of track as the endless "
        "window) with three contacts: the paper's patch, Hertz's patch, and a point-like one "
        "(a 20 mm wheel radius: the patch a quarter of Hertz's, the stand-in for TRACK's point "
        "spring). TRACK's numbers are stored in `track_v3/track_v3_newton_1979_dip.csv`; "
        "`python -m rail_dyn.validation.peer` reruns rail_dyn's side.",
        "",
        "| depth (mm) | speed (km/h) | TRACK peak (kN) | rail_dyn point-like (kN, ratio) | "
        "rail_dyn 'hertz' (kN, ratio) | rail_dyn 'winkler' (kN, ratio) |",
        "|---|---|---|---|---|---|",
    ]
    for r in peer_rows:
        cells = [f"{r[k + '_peak_n'] / 1e3:.1f} ({r[k + '_peak_n'] / r['peak_n']:.3f})"
                 for k in ("point", "hertz", "winkler")]
        lines.append(f"| {r['depth_mm']:g} | {r['speed_kmh']:g} | {r['peak_n'] / 1e3:.1f} | "
                     + " | ".join(cells) + " |")
    lines += [
        "",
        f"![peer]({rel(figs['peer'])})",
        "",
        PEER_DISCUSSION,
        "",
        "## Other choices the paper leaves open",
        "",
        "Every one is a parameter with its source in `config/paper_parameters.yaml`. The main "
        "ones: time step dt = 1e-5 s x 54 / V (the paper's sentence; its eq. 10 as printed "
        "inverts it); Newmark average acceleration for track and vehicle, the contact explicit "
        "between them (as the paper's flow chart) and evaluated at the predicted end-of-step "
        "positions; track self-weight not applied (displacements from the track at rest); the "
        "sub-spring stiffness calibrated to Hertz (C_H = 0.9e11 N/m^1.5) at the static wheel "
        "load, 0.25 mm spacing; rail-end dampers equal to the rail's shear-wave impedance; the "
        "ballast also resists the seat rotation psi over the sleeper width; half bandwidth 22 "
        "with our DOF order (paper: 23).",
        "",
    ]
    path = outdir / "validation.md"
    path.write_text("\n".join(lines))
    return path


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--out", default="docs", type=Path)
    args = p.parse_args(argv)
    print(f"wrote {write(args.out)}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
