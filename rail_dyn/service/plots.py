"""PNG figures of a run (matplotlib, Agg). Imported only when plots are asked for."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..stepping.outputs import Result
from ..model.params import WHEEL_NAMES

__all__ = ["plot_contact_forces", "plot_wheel_response", "plot_sleeper_response", "plot_all",
           "plot_train", "plot_campaign"]


def _plt():
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    return plt


def _finish(fig, path: Path) -> Path:
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    _plt().close(fig)
    return path


def plot_contact_forces(r: Result, path: Path, title: str = "") -> Path:
    """The four contact forces against travel (paper Fig. 11)."""
    plt = _plt()
    fig, axes = plt.subplots(4, 1, figsize=(8, 8), sharex=True)
    p0 = r.meta["static_wheel_load_n"] / 1e3
    for i, (ax, name) in enumerate(zip(axes, WHEEL_NAMES)):
        ax.plot(r.travel, r.contact_force[:, i] / 1e3, lw=0.8)
        ax.axhline(p0, color="0.6", lw=0.6, ls="--")
        ax.set_ylabel(f"{name}\nkN")
        ax.grid(alpha=0.3)
    axes[0].set_title(title or f"Contact forces, {r.meta['scenario']}, "
                      f"{r.meta['speed_kmh']:g} km/h (dashed: static load)")
    axes[-1].set_xlabel("travel of the leading wheelset (m)")
    return _finish(fig, path)


def plot_wheel_response(r: Result, path: Path, wheel: int = 0) -> Path:
    """Contact force, overlap, wheel and rail displacement, rail acceleration under one wheel
    (paper Figs. 8 and 10)."""
    plt = _plt()
    fig, axes = plt.subplots(4, 1, figsize=(8, 8), sharex=True)
    x = r.travel
    axes[0].plot(x, r.contact_force[:, wheel] / 1e3, lw=0.8)
    axes[0].set_ylabel("contact\nforce kN")
    axes[1].plot(x, r.contact_overlap[:, wheel] * 1e3, lw=0.8)
    axes[1].axhline(0, color="0.6", lw=0.6)
    axes[1].set_ylabel("overlap at\ncentre mm")
    axes[2].plot(x, r.wheel_displacement[:, wheel] * 1e3, lw=0.8, label="wheel")
    axes[2].plot(x, r.rail_displacement[:, wheel] * 1e3, lw=0.8, label="rail at contact")
    axes[2].set_ylabel("displacement\nmm (down)")
    axes[2].legend(loc="upper right", fontsize=8)
    axes[3].plot(x, r.rail_acceleration[:, wheel] / 9.81, lw=0.6)
    axes[3].set_ylabel("rail accel.\nat contact g")
    axes[3].set_xlabel("travel of the leading wheelset (m)")
    axes[0].set_title(f"{WHEEL_NAMES[wheel]}, {r.meta['scenario']}, {r.meta['speed_kmh']:g} km/h")
    for ax in axes:
        ax.grid(alpha=0.3)
    return _finish(fig, path)


def plot_sleeper_response(r: Result, path: Path, index: int, side: int = 0) -> Path:
    """Pad force, ballast force and rail-seat displacement of ground sleeper ``index``."""
    plt = _plt()
    fig, axes = plt.subplots(3, 1, figsize=(8, 6), sharex=True)
    x = r.travel
    axes[0].plot(x, r.sleeper_history(index, "pad_force")[:, side] / 1e3, lw=0.8)
    axes[0].set_ylabel("pad force\nkN")
    axes[1].plot(x, r.sleeper_history(index, "ballast_force") / 1e3, lw=0.8)
    axes[1].set_ylabel("ballast force\n(sleeper) kN")
    axes[2].plot(x, r.sleeper_history(index, "sleeper_displacement")[:, side] * 1e3, lw=0.8)
    axes[2].set_ylabel("rail-seat\ndispl. mm")
    axes[2].set_xlabel("travel of the leading wheelset (m)")
    side_name = "left" if side == 0 else "right"
    axes[0].set_title(f"Sleeper {index} ({side_name} seat), {r.meta['scenario']}, "
                      f"{r.meta['speed_kmh']:g} km/h")
    for ax in axes:
        ax.grid(alpha=0.3)
    return _finish(fig, path)


def plot_all(r: Result, outdir: Path, sleeper: int | None = None) -> list[Path]:
    outdir = Path(outdir)
    outdir.mkdir(parents=True, exist_ok=True)
    paths = [plot_contact_forces(r, outdir / "contact_forces.png"),
             plot_wheel_response(r, outdir / "w1_left_response.png", 0)]
    if "sleeper_index" in r.names:
        if sleeper is None:  # the sleeper nearest the largest impact
            i = int(np.argmax(r.contact_force.max(1)))
            sleeper = int(round(r.travel[i] / 0.6069))
        paths.append(plot_sleeper_response(r, outdir / f"sleeper_{sleeper}.png", sleeper))
    return paths


def plot_wayside(t, crib_load, names, passages, truth_t, truth, path: Path,
                 warn_n: float) -> Path:
    """Crib-circuit loads per rail with the detector's per-wheel peaks, over the true contact
    forces (the simulator's own)."""
    plt = _plt()
    fig, axes = plt.subplots(2, 1, figsize=(9, 7), sharex=True)
    for ax, side, cols in ((axes[0], "left", (0, 2)), (axes[1], "right", (1, 3))):
        for c in cols:
            ax.plot(truth_t, truth[:, c] / 1e3, color="0.75", lw=0.8)
        for j, n in enumerate(names):
            if n.endswith(side):
                ax.plot(t, crib_load[:, j] / 1e3, lw=0.8, label=n)
        for w in passages:
            if w.side == side:
                color = {"OK": "green", "WARN": "orange", "ERROR": "red"}[w.level]
                ax.plot(w.time_s, w.peak_n / 1e3, "o", color=color, ms=8)
                ax.annotate(f"{w.wheel} {w.level}\n{w.peak_n / 1e3:.0f} kN",
                            (w.time_s, w.peak_n / 1e3), fontsize=8, xytext=(5, 5),
                            textcoords="offset points")
        ax.axhline(warn_n / 1e3, color="orange", lw=0.7, ls="--")
        ax.set_ylabel(f"{side} rail: load kN")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=6, ncol=3, loc="upper left")
    axes[0].set_title("Wayside detector: crib-circuit loads (colour), true contact forces (grey),"
                      " detected peaks (dots), WARN level (dashed)", fontsize=9)
    axes[1].set_xlabel("simulated time (s)")
    return _finish(fig, path)


def plot_train(rows: list, path: Path, warn_n: float, error_n: float, title: str = "") -> Path:
    """A train's wheels in order (car, axle, side): true and detected peak per wheel, the
    AAR/FRA levels marked, and the histogram of the detector's error (``rail-dyn detect``'s
    train rows, ``wayside_replay.score_train``)."""
    plt = _plt()
    rows = [r for r in rows if "true_peak_kn" in r]
    fig, (ax, hx) = plt.subplots(2, 1, figsize=(11, 7),
                                 gridspec_kw={"height_ratios": [2.2, 1]})
    x = np.arange(len(rows))
    true = np.array([r["true_peak_kn"] for r in rows])
    det = np.array([r.get("peak_kn", np.nan) for r in rows])
    left = np.array([r["side"] == "left" for r in rows])
    ax.plot(x, true, "k.", ms=3, label="true peak (simulator, crib zone)")
    ax.plot(x[left], det[left], "o", mfc="none", ms=4, color="tab:blue",
            label="detected, left")
    ax.plot(x[~left], det[~left], "s", mfc="none", ms=4, color="tab:orange",
            label="detected, right")
    missed = np.array([r["level"] == "MISSED" for r in rows])
    if missed.any():
        ax.plot(x[missed], true[missed], "rx", ms=6, label="missed by the detector")
    marks = ((warn_n, "WARN", "tab:olive"), (error_n, "ERROR", "tab:red"))
    for lvl, name, c in marks:
        ax.axhline(lvl / 1e3, color=c, lw=0.8, ls="--")
        ax.text(x[-1] if x.size else 0, lvl / 1e3, f"{name} {lvl / 4448.2216:.0f} kips",
                color=c, va="bottom",
                ha="right", fontsize=8)
    cars = np.array([r.get("car", 0) for r in rows])
    starts = np.flatnonzero(np.diff(cars)) + 1
    for s in starts:
        ax.axvline(s - 0.5, color="0.85", lw=0.5)
    step = max(1, len(starts) // 20)
    ticks = np.concatenate([[0], starts])[::step]
    ax.set_xticks(ticks, [str(cars[t]) for t in ticks], fontsize=7)
    ax.set_xlabel("car (wheels in order: axle 1-4, left and right)")
    ax.set_ylabel("peak wheel load (kN)")
    ax.set_title(title or "Wheel impact loads along the train")
    ax.legend(fontsize=8, loc="upper left")
    ax.grid(alpha=0.3)
    err = np.array([r["error_pct"] for r in rows if "error_pct" in r])
    if err.size:
        hx.hist(err, bins=min(60, max(10, err.size // 8)), color="0.4")
        hx.axvline(0, color="k", lw=0.6)
        hx.set_title(f"detected / true - 1 over {err.size} wheels: mean {err.mean():+.1f} %, "
                     f"std {err.std():.1f} %", fontsize=9)
    hx.set_xlabel("detector error (%)")
    hx.set_ylabel("wheels")
    return _finish(fig, path)


def plot_campaign(rows: list, out: Path) -> list:
    """A campaign's figures (``rail-dyn plot-campaign``): the largest true impact against
    speed, a line per flat length (where both are swept); detected against true peak with
    the AAR/FRA levels; the detector's error against speed."""
    from ..wayside.impact_detector import DetectorParams
    plt = _plt()
    paths = []
    rows = [r for r in rows if r.get("true_peak_kn") is not None]
    if not rows:
        return paths
    speed_key = "axis.speed_kmh" if "axis.speed_kmh" in rows[0] else "speed_kmh"
    flat_key = "axis.defects.0.length_m"
    if flat_key in rows[0] and speed_key == "axis.speed_kmh":
        fig, ax = plt.subplots(figsize=(8, 5))
        best: dict = {}
        for r in rows:  # the largest true peak of each case
            k = (r[flat_key], r[speed_key])
            best[k] = max(best.get(k, 0.0), r["true_peak_kn"])
        for L in sorted({k[0] for k in best}):
            v = sorted((s, p) for (ll, s), p in best.items() if ll == L)
            ax.plot([a for a, _ in v], [b for _, b in v], "o-", ms=3,
                    label=f"{L * 1e3:.0f} mm")
        ax.set_xlabel("speed (km/h)")
        ax.set_ylabel("largest true contact force in the zone (kN)")
        ax.set_title("Wheel-flat impact against speed, per flat length")
        ax.legend(fontsize=7, ncol=2, title="flat")
        ax.grid(alpha=0.3)
        paths.append(_finish(fig, out / "impact_vs_speed.png"))
    p = DetectorParams()
    fig, ax = plt.subplots(figsize=(6.5, 6))
    t = np.array([r["true_peak_kn"] for r in rows])
    d = np.array([r["peak_kn"] if r.get("peak_kn") is not None else np.nan for r in rows])
    ax.plot(t, d, ".", ms=4, alpha=0.6)
    hi = np.nanmax([t.max(), np.nanmax(d)]) * 1.05
    ax.plot([0, hi], [0, hi], "k-", lw=0.6)
    for lvl, c in ((p.warn_n, "tab:olive"), (p.error_n, "tab:red")):
        ax.axvline(lvl / 1e3, color=c, lw=0.8, ls="--")
        ax.axhline(lvl / 1e3, color=c, lw=0.8, ls="--")
    ax.set_xlabel("true peak (kN)")
    ax.set_ylabel("detected peak (kN)")
    ax.set_title("Detected against true, AAR/FRA levels dashed")
    ax.grid(alpha=0.3)
    paths.append(_finish(fig, out / "detected_vs_true.png"))
    fig, ax = plt.subplots(figsize=(8, 4.5))
    e = [(r[speed_key], r["error_pct"]) for r in rows if r.get("error_pct") is not None]
    if e:
        ax.plot([a for a, _ in e], [b for _, b in e], ".", ms=4, alpha=0.6)
    ax.axhline(0, color="k", lw=0.6)
    ax.set_xlabel("speed (km/h)")
    ax.set_ylabel("detected / true - 1 (%)")
    ax.set_title("Detector error against speed")
    ax.grid(alpha=0.3)
    paths.append(_finish(fig, out / "error_vs_speed.png"))
    return paths
