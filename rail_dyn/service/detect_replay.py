"""Offline replay of the wayside impact detector on a bag (``rail-dyn detect``), scored
against the simulator's own truth (its contact-force topics) where the bag has them.

May import ``msg_adapters`` (bag reading); the detector core (``impact_detector``) does not.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Optional

import numpy as np

from msg_adapters.replay import (aei_events, contact_forces, crib_loads, imu_accel_down,
                                 is_train_bag, train_truth)

from ..wayside.aei import AxleNames
from ..wayside.impact_detector import DetectorParams, StreamingDetector, WheelPassage
from ..model.params import WHEEL_NAMES

__all__ = ["replay", "score", "score_arrays", "detect_arrays", "Replayed", "true_level",
           "confusion", "LEVELS", "score_train", "train_summary"]

LEVELS = ("OK", "WARN", "ERROR")


def true_level(peak_n: float, params: Optional[DetectorParams] = None) -> str:
    """The AAR/FRA level a wheel's true peak contact force deserves: ERROR from error_n
    (90 kips, condemnable), WARN from warn_n (65 kips, notification); force only (the impact
    ratio is a detector's criterion, not a property of the wheel)."""
    p = params or DetectorParams()
    return "ERROR" if peak_n >= p.error_n else "WARN" if peak_n >= p.warn_n else "OK"


def confusion(rows: list[dict]) -> dict:
    """{true level: {detected level: count}} over the scored rows (those with a truth)."""
    cols = LEVELS + (("MISSED",) if any(r["level"] == "MISSED" for r in rows) else ())
    table = {t: {d: 0 for d in cols} for t in LEVELS}
    for r in rows:
        if "true_level" in r:
            table[r["true_level"]][r["level"]] += 1
    return table


@dataclass
class Replayed:
    """What a replay fed its detector: the crib samples (t s, loads N, names) and the
    detector; ``presence_n`` the crib load taken as a wheel in the crib (scoring)."""

    t: np.ndarray
    loads: np.ndarray
    names: list
    detector: object
    presence_n: float


def replay(bag_dir: str | Path, params: Optional[DetectorParams] = None,
           namespace: Optional[str] = None, detector=None
           ) -> tuple[list[WheelPassage], Replayed]:
    """Feed the bag's crib samples, with their accelerometers, to ``detector`` (a
    ``detector_plugins.DetectorSpec``; None: the built-in with ``params``)."""
    params = params or DetectorParams()
    t, loads, names = crib_loads(bag_dir, namespace)
    ta, acc = imu_accel_down(bag_dir, names, namespace)
    aligned = np.full_like(loads, np.nan)
    if ta.size:
        idx = np.searchsorted(ta, t)
        ok = (idx < ta.size) & (np.abs(ta[np.minimum(idx, ta.size - 1)] - t) < 1e-9)
        aligned[ok] = acc[idx[ok]]
    return detect_arrays(t, loads, aligned, names, params, detector)


def detect_arrays(t: np.ndarray, loads: np.ndarray, accel: np.ndarray, names, params=None,
                  detector=None) -> tuple[list[WheelPassage], Replayed]:
    """The detector on crib samples as arrays: times (S,), loads and the cribs'
    accelerometers (S, cribs; NaN where none), crib names (a bag's, or a run in memory)."""
    params = params or DetectorParams()
    det = detector.make(names) if detector is not None else StreamingDetector(names, params)
    out = []
    for i in range(t.size):
        out += det.feed(float(t[i]), loads[i], accel[i])
    out += det.flush()
    presence = getattr(getattr(det, "params", None), "presence_n", params.presence_n)
    return (sorted(out, key=lambda w: (w.wheel, w.side)),
            Replayed(t, loads, list(names), det, float(presence)))


def score(bag_dir: str | Path, passages: list[WheelPassage], rep: Replayed,
          namespace: Optional[str] = None, levels: Optional[DetectorParams] = None
          ) -> list[dict]:
    """Per passage: the true peak contact force of that wheel while it was in the zone (its
    side's cribs loaded above ``rep.presence_n``, +-20 ms), whatever the detector, and the
    level that peak deserves (:func:`true_level` with ``levels``' thresholds). A train's
    bag: :func:`score_train`."""
    if is_train_bag(bag_dir):
        return score_train(bag_dir, passages, namespace, levels)
    tt, truth = contact_forces(bag_dir, namespace)
    return score_arrays(passages, rep, tt, truth, levels)


def score_arrays(passages: list[WheelPassage], rep: Replayed, tt: np.ndarray,
                 truth: np.ndarray, levels: Optional[DetectorParams] = None) -> list[dict]:
    """:func:`score` on arrays: ``truth`` (n, 4) the contact forces (N, WHEEL_NAMES order) at
    times ``tt`` (s), what the run gave (a bag's topics, or a run in memory: campaigns)."""
    rows = []
    for w in passages:
        name = f"w{w.wheel.split('_')[1]}_{w.side}"
        row = {"wheel": w.wheel, "side": w.side, "level": w.level,
               "peak_kn": w.peak_n / 1e3, "nominal_kn": w.nominal_n / 1e3,
               "impact_ratio": w.impact_ratio, "speed_kmh": w.speed_kmh, "time_s": w.time_s}
        if name in WHEEL_NAMES:
            col = WHEEL_NAMES.index(name)
            side_cols = [i for i, n in enumerate(rep.names) if n.endswith(w.side)]
            inside = np.nan_to_num(rep.loads[:, side_cols], nan=0.0).max(1) > rep.presence_n
            span = rep.t[inside]
            m = (tt >= span.min() - 0.02) & (tt <= span.max() + 0.02) if span.size else tt > 0
            row["true_peak_kn"] = float(truth[m, col].max()) / 1e3
            row["error_pct"] = (row["peak_kn"] / row["true_peak_kn"] - 1) * 100
            row["true_level"] = true_level(row["true_peak_kn"] * 1e3, levels)
        rows.append(row)
    return rows


def score_train(bag_dir: str | Path, passages: list[WheelPassage],
                namespace: Optional[str] = None, levels: Optional[DetectorParams] = None
                ) -> list[dict]:
    """A train's passages, each named ``car/axle/side`` from the AEI reader's consist (the
    k-th wheel a rail's cribs saw is the train's k-th axle on that rail, 4 axles a car),
    scored against the simulator's truth of that wheel (``wayside/truth/wheels``); truth
    wheels the detector missed come as rows with level ``MISSED``."""
    return score_train_arrays(passages, train_truth(bag_dir, namespace),
                              aei_events(bag_dir, namespace), levels)


def score_train_arrays(passages: list[WheelPassage], truth: dict, events,
                       levels: Optional[DetectorParams] = None) -> list[dict]:
    """:func:`score_train` on what a run gave: ``truth`` key -> {true_peak_n, nominal_n}
    (``wayside/truth/wheels``' values, or a run's in memory: campaigns), ``events`` the AEI
    reader's values in order."""
    names = AxleNames()
    for e in events:
        names.add(e)
    rows, seen = [], set()
    for w in passages:
        row = {"wheel": w.wheel, "side": w.side, "level": w.level,
               "peak_kn": w.peak_n / 1e3, "nominal_kn": w.nominal_n / 1e3,
               "impact_ratio": w.impact_ratio, "speed_kmh": w.speed_kmh, "time_s": w.time_s}
        key = names.key(w.wheel, w.side)
        if key is not None:
            car, axle, _ = key.split("/")
            row.update(car=int(car), axle=int(axle), key=key)
            t = truth.get(key)
            if t is not None:
                seen.add(key)
                row["true_peak_kn"] = float(t["true_peak_n"]) / 1e3
                row["true_nominal_kn"] = float(t["nominal_n"]) / 1e3
                row["error_pct"] = (row["peak_kn"] / row["true_peak_kn"] - 1) * 100
                row["true_level"] = true_level(row["true_peak_kn"] * 1e3, levels)
        rows.append(row)
    for key, t in truth.items():
        if key not in seen:
            car, axle, side = key.split("/")
            peak = float(t["true_peak_n"])
            rows.append({"wheel": "", "side": side, "level": "MISSED", "car": int(car),
                         "axle": int(axle), "key": key, "true_peak_kn": peak / 1e3,
                         "true_nominal_kn": float(t["nominal_n"]) / 1e3,
                         "true_level": true_level(peak, levels)})
    return sorted(rows, key=lambda r: (r.get("car", 10**9), r.get("axle", 0), r["side"]))


def train_summary(rows: list[dict], worst: int = 10) -> dict:
    """Counts per detected level, the worst wheels by detected peak, and the detector's
    error statistics over the scored wheels."""
    counts = {lv: 0 for lv in LEVELS + ("MISSED",)}
    for r in rows:
        counts[r["level"]] = counts.get(r["level"], 0) + 1
    scored = [r for r in rows if "peak_kn" in r]
    top = sorted(scored, key=lambda r: -r["peak_kn"])[:worst]
    err = np.array([r["error_pct"] for r in rows if "error_pct" in r])
    stats = ({"mean_pct": float(err.mean()), "std_pct": float(err.std()),
              "min_pct": float(err.min()), "max_pct": float(err.max()), "n": int(err.size)}
             if err.size else {"n": 0})
    return {"wheels": len(rows), "levels": counts,
            "worst": [{k: r.get(k) for k in ("key", "level", "peak_kn", "true_peak_kn",
                                             "impact_ratio")} for r in top],
            "error": stats}
