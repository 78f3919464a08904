"""A detector run over crib samples held as arrays (a bag read back, or a run in memory):
every sample fed in time order, then flushed. No ROS, no bags."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .impact_detector import DetectorParams, StreamingDetector, WheelPassage, feed_rows

__all__ = ["Replayed", "detect_arrays"]


@dataclass
class Replayed:
    """What a replay fed its detector: the crib samples (t s, loads N, names) and the
    detector; ``presence_n`` the crib load taken as a wheel in the crib (scoring)."""

    t: np.ndarray
    loads: np.ndarray
    names: list
    detector: object
    presence_n: float


def detect_arrays(t: np.ndarray, loads: np.ndarray, accel: np.ndarray, names, params=None,
                  detector=None, site=None) -> tuple[list[WheelPassage], Replayed]:
    """The detector on crib samples as arrays: times (S,), loads and the cribs'
    accelerometers (S, cribs; NaN where none), crib names (a bag's, or a run in memory), on
    ``site`` (``model.site.SiteLayout``; None: a bag recorded before sites were in bags)."""
    params = params or DetectorParams()
    det = (detector.make(names, site) if detector is not None
           else StreamingDetector(names, params, site))
    many = getattr(det, "feed_many", None)   # the same reports as feeding row by row
    out = many(t, loads, accel) if many is not None else feed_rows(det.feed, t, loads, accel)
    out += det.flush()
    presence = getattr(getattr(det, "params", None), "presence_n", params.presence_n)
    return (sorted(out, key=lambda w: (w.wheel, w.side)),
            Replayed(t, loads, list(names), det, float(presence)))
