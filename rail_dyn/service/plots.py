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


def _label(ax, xlabel: str, ylabel: str, title: str, legend: dict | None = None,
           title_size: float = 10) -> None:
    """Axis labels, title, legend (its keyword arguments; None: none) and grid."""
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.set_title(title, fontsize=title_size)
    if legend is not None:
        ax.legend(**legend)
    ax.grid(alpha=0.3)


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
    train rows, ``evaluation.scoring.score``)."""
    plt = _plt()
    rows = [r for r in rows if r.get("true_peak_kn") is not None]
    fig, (ax, hx) = plt.subplots(2, 1, figsize=(11, 7),
                                 gridspec_kw={"height_ratios": [2.2, 1]})
    x = np.arange(len(rows))
    true = np.array([r["true_peak_kn"] for r in rows])
    det = np.array([np.nan if r.get("peak_kn") is None else r["peak_kn"] for r in rows])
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
    err = np.array([r["error_pct"] for r in rows if r.get("error_pct") is not None])
    if err.size:
        hx.hist(err, bins=min(60, max(10, err.size // 8)), color="0.4")
        hx.axvline(0, color="k", lw=0.6)
        hx.set_title(f"detected / true - 1 over {err.size} wheels: mean {err.mean():+.1f} %, "
                     f"std {err.std():.1f} %", fontsize=9)
    hx.set_xlabel("detector error (%)")
    hx.set_ylabel("wheels")
    return _finish(fig, path)


def plot_campaign(rows: list, out: Path) -> list:
    """A campaign's figures (``rail-dyn plot-campaign``), the detectors side by side: PoD
    against speed (condemnable wheels, condition truth) and against defect size (every
    wheel with a sized defect), with 95 % Wilson intervals; ROC with AUC; calibration
    (detected / true peak, load truth) against speed; detected against true peak; and the
    largest true impact against speed per flat length where both are swept."""
    from ..evaluation.rates import by_detector, campaign_figures
    from ..evaluation.truth import ScoringParams
    plt = _plt()
    paths = []
    rows = [r for r in rows if r.get("true_condition") is not None]
    if not rows:
        return paths
    figs = campaign_figures(rows)
    dets = list(figs)
    flat_key = "axis.defects.0.length_m"
    if flat_key in rows[0] and "axis.speed_kmh" in rows[0]:
        fig, ax = plt.subplots(figsize=(8, 5))
        best: dict = {}
        for r in by_detector(rows)[dets[0]]:  # the largest true peak of each case
            if r.get("true_peak_kn") is None:
                continue
            k = (r[flat_key], r["axis.speed_kmh"])
            best[k] = max(best.get(k, 0.0), r["true_peak_kn"])
        for L in sorted({k[0] for k in best}):
            v = sorted((sp, pk) for (ll, sp), pk in best.items() if ll == L)
            ax.plot([a for a, _ in v], [b for _, b in v], "o-", ms=3,
                    label=f"{L * 1e3:.0f} mm")
        ax.set_xlabel("speed (km/h)")
        ax.set_ylabel("largest true contact force in the zone (kN)")
        ax.set_title("Wheel-flat impact against speed, per flat length (load truth)")
        ax.legend(fontsize=7, ncol=2, title="flat")
        ax.grid(alpha=0.3)
        paths.append(_finish(fig, out / "impact_vs_speed.png"))
    cribs_key = "axis.site.cribs"
    if cribs_key in rows[0]:
        paths.append(_pod_vs_cribs(plt, by_detector(rows)[dets[0]], cribs_key, dets[0],
                                   out / "pod_vs_cribs.png"))
    if "traffic.train_index" in rows[0]:
        paths.append(_day(plt, rows, out / "day.png"))
    for name, key, xlabel, scale, title in (
            ("pod_vs_speed", "pod_vs_speed", "speed (km/h)", 1.0,
             "Probability of detection (WARN or ERROR) of condemnable wheels against speed\n"
             "condition truth; 95 % Wilson intervals"),
            ("pod_vs_size", "pod_vs_size", "defect size (mm)", 1e3,
             "Probability of detection (WARN or ERROR) against defect size\n"
             "every wheel with a sized defect, condition-truth sizes; 95 % Wilson intervals")):
        fig, ax = plt.subplots(figsize=(8, 5))
        drawn = False
        for i, d in enumerate(dets):
            pts = figs[d][key]
            if not pts:
                continue
            x = np.array([p["value"] for p in pts]) * scale
            y = np.array([p["pod"] for p in pts])
            err = np.clip([[p["pod"] - p["lo"] for p in pts], [p["hi"] - p["pod"] for p in pts]],
                          0.0, None)
            off = (i - (len(dets) - 1) / 2) * 0.01 * (np.ptp(x) if x.size > 1 else 1.0)
            ax.errorbar(x + off, y, yerr=err, fmt="o-", ms=4, capsize=3, label=d)
            drawn = True
        ax.set_ylim(-0.03, 1.03)
        ax.set_xlabel(xlabel)
        ax.set_ylabel("PoD")
        ax.set_title(title, fontsize=9)
        if drawn:
            ax.legend(fontsize=8, title="detector")
        else:
            ax.text(0.5, 0.5, "no such wheels in this campaign", ha="center",
                    transform=ax.transAxes)
        ax.grid(alpha=0.3)
        paths.append(_finish(fig, out / f"{name}.png"))
    fig, ax = plt.subplots(figsize=(6.5, 6))
    for d in dets:
        r = figs[d]["roc"]
        if r["fpr"]:
            ax.step(r["fpr"], r["tpr"], where="post",
                    label=f"{d}: AUC {r['auc']:.3f} ({r['positives']} condemnable, "
                          f"{r['negatives']} other wheels)")
    ax.plot([0, 1], [0, 1], "k:", lw=0.6)
    _label(ax, "false positive rate (wheels not condemnable)",
           "true positive rate (condemnable wheels)",
           "ROC of the detectors' reported peak, condition truth",
           {"fontsize": 7, "loc": "lower right"})
    paths.append(_finish(fig, out / "roc.png"))
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for d in dets:
        pts = figs[d]["calibration_vs_speed"]
        if pts:
            ax.errorbar([p["value"] for p in pts], [p["mean"] for p in pts],
                        yerr=[p["std"] for p in pts], fmt="o-", ms=4, capsize=3, label=d)
    ax.axhline(1.0, color="k", lw=0.6)
    _label(ax, "speed (km/h)", "detected / true peak (mean +- std)",
           "Calibration against speed (load truth: the true peak in the zone)",
           {"fontsize": 8, "title": "detector"})
    paths.append(_finish(fig, out / "calibration_vs_speed.png"))
    p = ScoringParams()
    fig, ax = plt.subplots(figsize=(6.5, 6))
    hi = 0.0
    for d, rs in by_detector(rows).items():
        pairs = [(r["true_peak_kn"], r["peak_kn"]) for r in rs
                 if r.get("peak_kn") is not None and r.get("true_peak_kn") is not None]
        if pairs:
            t, dd = np.array(pairs).T
            ax.plot(t, dd, ".", ms=4, alpha=0.6, label=d)
            hi = max(hi, t.max(), dd.max())
    ax.plot([0, hi * 1.05], [0, hi * 1.05], "k-", lw=0.6)
    for lvl, c in ((p.warn_n, "tab:olive"), (p.error_n, "tab:red")):
        ax.axvline(lvl / 1e3, color=c, lw=0.8, ls="--")
        ax.axhline(lvl / 1e3, color=c, lw=0.8, ls="--")
    _label(ax, "true peak in the zone (kN, load truth)", "detected peak (kN)",
           "Detected against true, AAR 65/90 kips tiers dashed",
           {"fontsize": 8, "title": "detector"})
    paths.append(_finish(fig, out / "detected_vs_true.png"))
    return paths


def _day(plt, rows, path):
    """A traffic day (the first detector): each train at its arrival, its alarms (WARN,
    ERROR, false ones marked) and its worst true and read peaks against the AAR tiers; and
    the PoD of flats against their length with the share that struck inside a circuit."""
    from ..evaluation.rates import day_figures
    from ..evaluation.truth import ScoringParams
    label, day = next(iter(day_figures(rows).items()))
    per = day["per_train"]
    p = ScoringParams()
    fig, (a1, a2, a3) = plt.subplots(3, 1, figsize=(10, 10),
                                     gridspec_kw={"height_ratios": [1, 1.2, 1]})
    h = np.array([t["hour"] for t in per])
    w = 0.25  # h
    warn = np.array([t["warn"] for t in per])
    err = np.array([t["error"] for t in per])
    a1.bar(h, warn, width=w, color="tab:olive", label="WARN")
    a1.bar(h, err, width=w, bottom=warn, color="tab:red", label="ERROR")
    fa = np.array([t["false_alarms"] for t in per])
    a1.plot(h[fa > 0], (warn + err)[fa > 0] + 0.3, "kx", label="of them on wheels not "
            "condemnable")
    a1.set_ylabel("alarms a train")
    f = day["false_alarms"]
    a1.set_title(f"A day at the site ({label}): {day['trains']} trains, {day['cars']:,} cars, "
                 f"{day['wheels']:,} wheels; {day['alarms']} alarms, "
                 f"{f['per_1000']:.2f} false per 1,000 wheels", fontsize=9)
    a1.legend(fontsize=7)
    for t in per:
        c = "tab:blue" if t["kind"] == "unit" else "tab:purple"
        a2.plot([t["hour"]] * 2, [t["worst_true_kn"], t["worst_read_kn"]], "-", color=c,
                lw=0.8)
        a2.plot(t["hour"], t["worst_true_kn"], "o", color=c, ms=4)
        a2.plot(t["hour"], t["worst_read_kn"], "s", mfc="none", color=c, ms=5)
    for lvl, c, name in ((p.warn_n, "tab:olive", "65 kips"), (p.error_n, "tab:red",
                                                              "90 kips")):
        a2.axhline(lvl / 1e3, color=c, lw=0.8, ls="--", label=name)
    a2.plot([], [], "ko", ms=4, label="worst true peak (o), read (square)")
    a2.plot([], [], "-", color="tab:blue", label="unit train")
    a2.plot([], [], "-", color="tab:purple", label="manifest train")
    a2.set_ylabel("worst wheel of the train (kN)")
    a2.legend(fontsize=7, ncol=3)
    for a in (a1, a2):
        a.set_xlim(-0.5, 24.5 if h.size == 0 or h.max() < 24 else h.max() + 0.5)
        a.set_xlabel("hour of the day")
        a.grid(alpha=0.3)
    pts = day["pod_vs_flat_length"]
    if pts:
        x = np.array([q["value"] for q in pts]) * 1e3
        a3.errorbar(x, [q["pod"] for q in pts],
                    yerr=np.clip([[q["pod"] - q["lo"] for q in pts],
                                  [q["hi"] - q["pod"] for q in pts]], 0, None),
                    fmt="o-", ms=4, capsize=3, label="PoD (WARN or ERROR)")
        seen = [q["struck_in_circuit"] for q in pts]
        a3.plot(x, seen, "--", color="C0", lw=1, label="struck inside a circuit")
        for xi, q in zip(x, pts):
            a3.annotate(f"{q['detected']}/{q['n']}", (xi, q["pod"]), fontsize=7,
                        textcoords="offset points", xytext=(4, 4))
        a3.axvline(63.5, color="tab:red", lw=0.8, ls=":", label="63.5 mm limit")
    else:
        a3.text(0.5, 0.5, "no flats this day", ha="center", transform=a3.transAxes)
    a3.set_ylim(-0.03, 1.05)
    _label(a3, "flat length (mm)", "fraction of flats",
           "Flats of the day against their length (any condition); 95 % Wilson intervals",
           {"fontsize": 7})
    return _finish(fig, path)


def _pod_vs_cribs(plt, rows, cribs_key, label, path):
    """A layout study: against the crib circuits a rail, per defect size, the PoD (WARN or
    ERROR) of the wheels with a localised defect, and the fraction whose defect struck
    inside a circuit at all (observable at the site): the gap between the two is the
    detector's, the rest is the site's."""
    from ..evaluation.rates import pod_by
    fig, ax = plt.subplots(figsize=(8, 5))
    sizes = sorted({r["defect_size_m"] for r in rows if r.get("defect_size_m")})
    for i, L in enumerate(sizes):
        mine = [r for r in rows if r.get("defect_size_m") == L]
        pts = pod_by(mine, lambda r: r[cribs_key], lambda r: True)
        x = [p["value"] for p in pts]
        c = f"C{i}"
        ax.errorbar(x, [p["pod"] for p in pts],
                    yerr=[[p["pod"] - p["lo"] for p in pts], [p["hi"] - p["pod"] for p in pts]],
                    fmt="o-", color=c, ms=4, capsize=3, label=f"{L * 1e3:.0f} mm: PoD")
        seen = [np.mean([bool(r.get("defect_observable")) for r in mine
                         if r[cribs_key] == v]) for v in x]
        ax.plot(x, seen, "--", color=c, lw=1, label=f"{L * 1e3:.0f} mm: struck in a circuit")
    ax.set_xlabel("crib circuits a rail")
    ax.set_ylabel("fraction of wheels")
    ax.set_ylim(-0.02, 1.05)
    ax.set_title(f"Layout study ({label}): detection (WARN or ERROR) and observability\n"
                 f"against the circuits a rail, per flat length; 95 % Wilson intervals")
    ax.legend(fontsize=7, ncol=2)
    ax.grid(alpha=0.3)
    return _finish(fig, path)


def plot_site(scenario, path: Path) -> Path:
    """The site along the track (each rail's crib circuits, their gauge spans, where each
    wheel's defects strike) and each wheel's tread as it rolled over them (one truck)."""
    import math

    from ..evaluation.wheels import scenario_wheels
    from ..model.site import site_layout, tread_spans
    plt = _plt()
    lay = site_layout(scenario)
    v = scenario.vehicle
    C = 2 * math.pi * v.wheel_radius_m
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(9, 5.5),
                                      gridspec_kw={"height_ratios": [1, 1.3]})
    for row, rail in enumerate(("left", "right")):
        for c in lay.cribs:
            if c.rail == rail:
                top.broken_barh([(c.gauge_from_m, c.gauge_length_m)], (row - 0.3, 0.6),
                                color="C0", alpha=0.6)
    wheels = scenario_wheels(scenario)
    if scenario.train is not None:  # a train: its wheels with defects, else its first axle
        wheels = [w for w in wheels if w.defects] or wheels[:2]
    far = max((c.gauge_to_m for c in lay.cribs), default=0.0)

    def travel(w):  # as far as the wheel rolls in the run (a train's: past the site)
        return scenario.distance_m if scenario.train is None else far - w.start_m + 1.0
    for w in wheels:
        row = 0 if w.side == "left" else 1
        for d in w.defects:
            if math.isnan(d.position_m):
                continue
            k = 0
            while d.position_m + k * C <= travel(w):
                top.plot(w.start_m + d.position_m + k * C, row, "rv", ms=7)
                k += 1
    top.set_yticks([0, 1], ["left rail", "right rail"])
    top.set_xlabel("chainage (m)")
    top.set_title(f"{scenario.name}: crib circuits (gauge spans) and where defects strike (v)")
    top.grid(alpha=0.3, axis="x")
    if scenario.train is not None and lay.cribs:
        top.set_xlim(min(c.gauge_from_m for c in lay.cribs) - 1.0, far + 1.0)
    for i, w in enumerate(wheels):
        spans = tread_spans(lay, w.side, w.start_m, travel(w), C)
        bottom.broken_barh([(a, b - a) for a, b in spans], (i - 0.35, 0.7), color="C2")
        for d in w.defects:
            if not math.isnan(d.position_m):
                bottom.plot(d.position_m % C, i, "rv", ms=7)
        bottom.text(C * 1.01, i, f"{w.coverage:.0%}", va="center", fontsize=8)
    bottom.set_xlim(0, C * 1.08)
    bottom.set_yticks(range(len(wheels)), [w.key for w in wheels])
    bottom.set_xlabel("position on the tread (m; the circumference is "
                      f"{C:.3f} m)")
    bottom.set_title("each wheel's tread: the parts that rolled over a circuit (coverage)")
    bottom.grid(alpha=0.3, axis="x")
    return _finish(fig, path)
