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
from ..plots import _finish, _plt, plot_contact_forces, plot_wheel_response
from . import checks as ck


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
