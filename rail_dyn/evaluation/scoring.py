"""A detector's wheel passages scored against the truth wheels: one row a wheel that passed
(detected or ``MISSED``) and one a passage with no wheel behind it (a phantom), and the
confusion of true class x detected level under either truth (``truth.py``).

The same function scores ``rail-dyn detect`` (a bag's truth topics), ``detect --live``, the
rclpy detector node and campaigns (a run's arrays in memory). No ROS, no bags.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Optional, Sequence

import numpy as np

from .truth import (CONDITIONS, LOAD_LEVELS, DefectTruth, ScoringParams, condition_of,
                    defects_text, load_level)

__all__ = ["TruthWheel", "score", "confusion", "DETECTED", "NO_WHEEL", "zone_peaks",
           "truck_wheel_key", "is_alarm", "TRUTHS"]

#: what a detector may report, and the bin of a wheel it never reported
DETECTED = ("OK", "WARN", "ERROR", "MISSED")
#: the true class of a passage the detector reported with no wheel behind it
NO_WHEEL = "no_wheel"
TRUTHS = {"condition": CONDITIONS, "load": LOAD_LEVELS}


def is_alarm(level: str) -> bool:
    return level in ("WARN", "ERROR")


@dataclass(frozen=True)
class TruthWheel:
    """A wheel that passed the site, as the simulator knows it.

    key: its name in reports: ``axle_<k>/<side>`` for one truck, ``<car>/<axle>/<side>`` for a
    train; true_peak_n: its largest contact force while in the measuring zone (N);
    nominal_n: its static load (N); defects: what its tread carries."""

    key: str
    side: str
    axle: int
    true_peak_n: float
    nominal_n: float
    defects: tuple[DefectTruth, ...] = ()
    car: Optional[int] = None
    car_type: str = ""
    load: str = ""
    #: the fraction of its circumference that rolled over its rail's circuits (NaN: unknown)
    coverage: float = math.nan
    #: per defect: the circuits it struck inside ('' none: not observable; None unknown)
    struck_in: tuple = ()
    #: what its rail's crib circuits read at most of its contact force alone, N (force x
    #: each circuit's static weight at its place: ``wheels.circuit_peak``; NaN: unknown)
    circuit_peak_n: float = math.nan


def truck_wheel_key(wheel: str, side: str) -> Optional[str]:
    """One truck: a detector's ``axle_k`` on ``side`` is wheel ``axle_k/side`` (k = 1, 2)."""
    return f"{wheel}/{side}" if wheel in ("axle_1", "axle_2") and side in ("left", "right") \
        else None


def zone_peaks(t: np.ndarray, force: np.ndarray, enter_s: Sequence[float],
               leave_s: Sequence[float]) -> np.ndarray:
    """Each wheel's largest contact force over the samples at which its contact point is in
    the measuring zone (``enter_s`` <= t <= ``leave_s``); NaN for a wheel never there."""
    out = np.full(force.shape[1], np.nan)
    for i, (a, b) in enumerate(zip(enter_s, leave_s)):
        m = (t >= a) & (t <= b)
        if m.any():
            out[i] = float(np.max(force[m, i]))
    return out


def _detected(row: dict, w) -> None:
    row.update(wheel=w.wheel, level=w.level, peak_kn=w.peak_n / 1e3,
               nominal_kn=w.nominal_n / 1e3, impact_ratio=w.impact_ratio,
               speed_kmh=w.speed_kmh, time_s=w.time_s)


def score(passages: Sequence, wheels: Sequence[TruthWheel],
          key_of: Callable[[str, str], Optional[str]], scoring: ScoringParams) -> list[dict]:
    """Rows: every wheel of ``wheels`` in order (with the passage ``key_of(wheel, side)``
    names it, or level ``MISSED``), then every passage that named no wheel or one already
    taken (true class ``no_wheel``: a phantom)."""
    by_key = {w.key: w for w in wheels}
    got: dict[str, object] = {}
    phantoms = []
    for p in passages:
        k = key_of(p.wheel, p.side)
        if k is None or k not in by_key or k in got:
            phantoms.append(p)
        else:
            got[k] = p
    rows = []
    for w in wheels:
        biggest = max((d for d in w.defects if not math.isnan(d.size_m)),
                      key=lambda d: d.size_m, default=None)
        row = {"key": w.key, "car": w.car, "axle": w.axle, "side": w.side,
               "car_type": w.car_type, "load": w.load, "wheel": "", "level": "MISSED",
               "peak_kn": None, "nominal_kn": None, "impact_ratio": None, "speed_kmh": None,
               "time_s": None, "true_peak_kn": w.true_peak_n / 1e3,
               "true_nominal_kn": w.nominal_n / 1e3, "error_pct": None,
               "true_circuit_peak_kn": (None if math.isnan(w.circuit_peak_n)
                                        else w.circuit_peak_n / 1e3),
               "circuit_error_pct": None,
               "true_load_level": load_level(w.true_peak_n, scoring),
               "true_condition": condition_of(w.defects, scoring),
               "defects": defects_text(w.defects), "defect_count": len(w.defects),
               "defect_kind": biggest.kind if biggest else "",
               "defect_size_m": biggest.size_m if biggest else None,
               "coverage": None if math.isnan(w.coverage) else w.coverage,
               "defect_observable": observable(w.struck_in),
               "defect_struck_in": ";".join(x for x in w.struck_in if x) or ""}
        p = got.get(w.key)
        if p is not None:
            _detected(row, p)
            if w.true_peak_n > 0:
                row["error_pct"] = (p.peak_n / w.true_peak_n - 1) * 100
            if w.circuit_peak_n > 0:
                row["circuit_error_pct"] = (p.peak_n / w.circuit_peak_n - 1) * 100
        rows.append(row)
    for p in phantoms:
        row = {"key": "", "car": None, "axle": None, "side": p.side, "car_type": "",
               "load": "", "true_peak_kn": None, "true_nominal_kn": None, "error_pct": None,
               "true_circuit_peak_kn": None, "circuit_error_pct": None,
               "true_load_level": NO_WHEEL, "true_condition": NO_WHEEL, "defects": "",
               "defect_count": 0, "defect_kind": "", "defect_size_m": None,
               "coverage": None, "defect_observable": None, "defect_struck_in": ""}
        _detected(row, p)
        rows.append(row)
    return rows


def observable(struck_in: Sequence) -> Optional[bool]:
    """Whether a wheel's localised defects could be seen by a crib circuit at this site: True
    if any struck inside a circuit, False if every one struck outside them all (*not
    observable at this site*, which is not a detector's miss), None where unknown or the
    wheel has no localised defect."""
    known = [x for x in struck_in if x is not None]
    if not known:
        return None
    return any(known)


def confusion(rows: Sequence[dict], truth: str = "condition") -> dict:
    """{true class: {detected level: count}} under ``truth`` ('condition' or 'load'); the
    classes include ``no_wheel`` (phantoms), the levels ``MISSED``."""
    key = {"condition": "true_condition", "load": "true_load_level"}[truth]
    table = {c: {d: 0 for d in DETECTED} for c in TRUTHS[truth] + (NO_WHEEL,)}
    for r in rows:
        if r.get(key) in table and r.get("level") in DETECTED:
            table[r[key]][r["level"]] += 1
    return table
