"""The figures detectors are compared by, over scored rows (``scoring.score``): probability
of detection with Wilson intervals, ROC and its AUC, false alarms per 1,000 wheels and the
calibration (detected / true peak). Plain rows in, plain dicts out.

Definitions (wayside-detector notes):
- a wheel is *detected* when the detector gave it WARN or ERROR; a MISSED wheel is not;
- PoD against speed: over condemnable wheels (condition truth); PoD against defect size:
  over every wheel with a defect of that kind, whatever its condition;
- a *false alarm*: WARN or ERROR on a wheel that is not condemnable, or on a phantom (a
  passage with no wheel behind it); the rate is per 1,000 wheels that passed;
- ROC: the detector's reported peak as its score, condemnable wheels positive, the other
  wheels negative; a MISSED wheel scores below every reported one. AUC by the trapezoid
  rule (equal to the Mann-Whitney statistic, ties counted half).
"""

from __future__ import annotations

import math
from typing import Callable, Iterable, Optional, Sequence

import numpy as np

from .scoring import NO_WHEEL, is_alarm

__all__ = ["wilson", "pod", "pod_by", "roc", "false_alarms", "calibration_by", "summary",
           "campaign_figures", "day_figures", "by_detector", "speed_of", "size_of", "binned"]


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    """The Wilson score interval of a proportion k/n (95 % by default); (0, 1) for n = 0."""
    if n <= 0:
        return 0.0, 1.0
    p = k / n
    den = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return max(0.0, min(p, centre - half)), min(1.0, max(p, centre + half))


def pod(rows: Iterable[dict]) -> dict:
    """{n, detected, pod, lo, hi} over ``rows`` (wheels)."""
    rows = list(rows)
    n = len(rows)
    k = sum(1 for r in rows if is_alarm(r["level"]))
    lo, hi = wilson(k, n)
    return {"n": n, "detected": k, "pod": k / n if n else math.nan, "lo": lo, "hi": hi}


def _wheels(rows):
    return [r for r in rows if r.get("true_condition") != NO_WHEEL]


def pod_by(rows: Sequence[dict], key: Callable[[dict], Optional[float]],
           which: Callable[[dict], bool]) -> list[dict]:
    """PoD per value of ``key`` over the wheels ``which`` selects, sorted by the value."""
    groups: dict = {}
    for r in _wheels(rows):
        if which(r):
            v = key(r)
            if v is not None and not (isinstance(v, float) and math.isnan(v)):
                groups.setdefault(v, []).append(r)
    return [dict(value=v, **pod(groups[v])) for v in sorted(groups)]


def roc(rows: Sequence[dict]) -> dict:
    """{fpr, tpr, thresholds_kn, auc, positives, negatives} of the reported peak as score."""
    wheels = _wheels(rows)
    score = np.array([r["peak_kn"] if r.get("peak_kn") is not None else -np.inf
                      for r in wheels], dtype=float)
    pos = np.array([r["true_condition"] == "condemnable" for r in wheels])
    n_pos, n_neg = int(pos.sum()), int((~pos).sum())
    if n_pos == 0 or n_neg == 0:
        return {"fpr": [], "tpr": [], "thresholds_kn": [], "auc": math.nan,
                "positives": n_pos, "negatives": n_neg}
    thresholds = np.unique(score)[::-1]
    tpr = [0.0] + [float((pos & (score >= c)).sum() / n_pos) for c in thresholds]
    fpr = [0.0] + [float((~pos & (score >= c)).sum() / n_neg) for c in thresholds]
    trapezoid = getattr(np, "trapezoid", None) or np.trapz  # NumPy 2 / 1.26
    auc = float(trapezoid(tpr, fpr))
    return {"fpr": fpr, "tpr": tpr, "thresholds_kn": [float(x) for x in thresholds],
            "auc": auc, "positives": n_pos, "negatives": n_neg}


def false_alarms(rows: Sequence[dict]) -> dict:
    """{alarms, phantoms, wheels, per_1000}: alarms on wheels that are not condemnable plus
    alarms on phantom passages, per 1,000 wheels that passed."""
    wheels = _wheels(rows)
    on_wheels = sum(1 for r in wheels if r["true_condition"] != "condemnable"
                    and is_alarm(r["level"]))
    phantoms = sum(1 for r in rows if r.get("true_condition") == NO_WHEEL
                   and is_alarm(r["level"]))
    n = len(wheels)
    return {"alarms": on_wheels + phantoms, "on_sound_wheels": on_wheels,
            "phantoms": phantoms, "wheels": n,
            "per_1000": 1000 * (on_wheels + phantoms) / n if n else math.nan}


def calibration_by(rows: Sequence[dict], key: Callable[[dict], Optional[float]]) -> list[dict]:
    """Detected / true peak per value of ``key`` over the detected wheels: {value, n, mean,
    std, min, max}."""
    groups: dict = {}
    for r in _wheels(rows):
        if r.get("peak_kn") is not None and r.get("true_peak_kn"):
            v = key(r)
            if v is not None:
                groups.setdefault(v, []).append(r["peak_kn"] / r["true_peak_kn"])
    out = []
    for v in sorted(groups):
        a = np.array(groups[v])
        out.append({"value": v, "n": int(a.size), "mean": float(a.mean()),
                    "std": float(a.std()), "min": float(a.min()), "max": float(a.max())})
    return out


LOCALISED = ("wheel_flat", "wheel_shelling")


def crosstalk(rows: Sequence[dict], reach_axles: int = 2) -> dict:
    """What other wheels add to a sound wheel's reading: ``circuit_error_pct`` (the reading
    against the wheel's own largest force while between a circuit's gauges, so that the
    site's coverage is not counted) over the sound wheels within ``reach_axles`` axles of a
    wheel with a flat or shelling, either rail, within one run (``case_id``) and detector.
    {n, mean_pct, worst_pct (largest in size, its sign kept), worst_key}; n 0 when there
    are none."""
    errs, keys = [], []
    runs: dict = {}
    for r in _wheels(rows):
        runs.setdefault((r.get("case_id"), r.get("detector")), []).append(r)
    for rs in runs.values():
        def order(r):
            return ((r.get("car") or 1) - 1) * 4 + (r.get("axle") or 0)
        hits = [order(r) for r in rs if r.get("defect_kind") in LOCALISED]
        for r in rs:
            e = r.get("circuit_error_pct")
            if (r.get("defect_count") == 0 and e is not None and math.isfinite(e)
                    and any(abs(order(r) - h) <= reach_axles for h in hits)):
                errs.append(e)
                keys.append(r.get("key", ""))
    if not errs:
        return {"n": 0}
    a = np.asarray(errs)
    w = int(np.argmax(np.abs(a)))
    return {"n": int(a.size), "mean_pct": float(a.mean()), "worst_pct": float(a[w]),
            "worst_key": keys[w]}


def summary(rows: Sequence[dict]) -> dict:
    """The headline figures of one detector's rows."""
    wheels = _wheels(rows)
    cond = [r for r in wheels if r["true_condition"] == "condemnable"]
    ratio = np.array([r["peak_kn"] / r["true_peak_kn"] for r in wheels
                      if r.get("peak_kn") is not None and r.get("true_peak_kn")])
    r = roc(rows)
    return {"wheels": len(wheels), "condemnable": len(cond),
            "pod_condemnable": pod(cond), "auc": r["auc"],
            "false_alarms": false_alarms(rows),
            "missed": sum(1 for x in wheels if x["level"] == "MISSED"),
            "calibration": ({"n": int(ratio.size), "mean": float(ratio.mean()),
                             "std": float(ratio.std())} if ratio.size else {"n": 0}),
            "crosstalk": crosstalk(rows)}


def speed_of(r: dict) -> Optional[float]:
    """A row's true speed (km/h): the swept axis where there is one, else the run's."""
    v = r.get("axis.speed_kmh", r.get("run.speed_kmh"))
    return None if v is None else round(float(v), 6)


def size_of(r: dict) -> Optional[float]:
    """A row's largest defect size (m), rounded to 0.1 mm for grouping."""
    v = r.get("defect_size_m")
    return None if v is None or (isinstance(v, float) and math.isnan(v)) else round(v, 4)


def by_detector(rows: Sequence[dict]) -> dict:
    """{detector label: [rows]} in first-seen order ('' for rows without one)."""
    out: dict = {}
    for r in rows:
        out.setdefault(r.get("detector") or "", []).append(r)
    return out


#: beyond this many distinct values (a random axis, a day's speeds) figures are binned
MAX_VALUES = 12
BINS = 8


def binned(rows: Sequence[dict], key: Callable[[dict], Optional[float]],
           max_values: int = MAX_VALUES, bins: int = BINS) -> Callable[[dict], Optional[float]]:
    """``key``, or where it takes more than ``max_values`` values over ``rows``, the centre of
    its bin among ``bins`` equal ones from the smallest value to the largest."""
    vals = sorted({v for v in map(key, rows) if v is not None and math.isfinite(v)})
    if len(vals) <= max_values:
        return key
    lo, hi = vals[0], vals[-1]
    width = (hi - lo) / bins

    def centre(r):
        v = key(r)
        if v is None or not math.isfinite(v):
            return None
        i = min(bins - 1, int((v - lo) / width))
        return round(lo + (i + 0.5) * width, 6)
    return centre


def campaign_figures(rows: Sequence[dict]) -> dict:
    """Per detector: the summary, PoD against speed (condemnable wheels) and against defect
    size (every wheel with a sized defect), ROC and calibration against speed. Speeds and
    sizes that take many values (drawn at random) are binned (:func:`binned`)."""
    out = {}
    speed, size = binned(_wheels(rows), speed_of), binned(_wheels(rows), size_of)
    for label, rs in by_detector(rows).items():
        out[label] = {
            "summary": summary(rs),
            "pod_vs_speed": pod_by(rs, speed, lambda r: r["true_condition"] == "condemnable"),
            "pod_vs_size": pod_by(rs, size, lambda r: size_of(r) is not None),
            "roc": roc(rs),
            "calibration_vs_speed": calibration_by(rs, speed)}
    return out


def day_figures(rows: Sequence[dict]) -> dict:
    """A traffic day's figures per detector (rows with ``traffic.*`` columns; {} without):
    the day's totals, one entry a train in order of arrival (alarms, condemnable wheels
    found, the worst true and read peaks), and PoD against flat length (flats only, whatever
    their condition: a 20 mm flat is not condemnable but is what a detector may catch)."""
    if not rows or "traffic.train_index" not in rows[0]:
        return {}
    out = {}
    for label, rs in by_detector(rows).items():
        trains: dict = {}
        for r in rs:
            trains.setdefault(r["traffic.train_index"], []).append(r)
        per = []
        for i in sorted(trains):
            t = trains[i]
            w = _wheels(t)
            cond = [r for r in w if r["true_condition"] == "condemnable"]
            true = [r["true_peak_kn"] for r in w if r.get("true_peak_kn") is not None]
            read = [r["peak_kn"] for r in w if r.get("peak_kn") is not None]
            per.append({"train": i + 1, "hour": t[0]["traffic.hour"],
                        "kind": t[0]["traffic.train_kind"], "cars": t[0]["traffic.cars"],
                        "speed_kmh": speed_of(t[0]), "wheels": len(w),
                        "warn": sum(r["level"] == "WARN" for r in t),
                        "error": sum(r["level"] == "ERROR" for r in t),
                        "false_alarms": false_alarms(t)["alarms"],
                        "condemnable": len(cond),
                        "condemnable_found": sum(is_alarm(r["level"]) for r in cond),
                        "worst_true_kn": max(true, default=math.nan),
                        "worst_read_kn": max(read, default=math.nan),
                        "cpu_s": t[0].get("run.cpu_s")})
        flats = [r for r in _wheels(rs) if r.get("defect_kind") == "wheel_flat"]
        length = binned(flats, size_of, max_values=6, bins=6)
        kinds = sorted({r.get("defect_kind") for r in _wheels(rs) if r.get("defect_kind")})
        cpu = [p["cpu_s"] for p in per if p["cpu_s"] is not None]
        cars = sum(p["cars"] for p in per)
        out[label] = {
            "trains": len(per), "cars": cars, "wheels": sum(p["wheels"] for p in per),
            "alarms": sum(p["warn"] + p["error"] for p in per),
            "pod_condemnable": pod(r for r in _wheels(rs)
                                   if r["true_condition"] == "condemnable"),
            "false_alarms": false_alarms(rs),
            "pod_by_kind": {k: pod(r for r in _wheels(rs) if r.get("defect_kind") == k)
                            for k in kinds},
            "pod_vs_flat_length": [
                dict(q, struck_in_circuit=float(np.mean(
                    [bool(r.get("defect_observable")) for r in flats
                     if length(r) == q["value"]])))
                for q in pod_by(flats, length, lambda r: True)],
            "cpu_s": float(sum(cpu)), "cpu_s_per_car": float(sum(cpu)) / cars if cars else None,
            "per_train": per}
    return out
