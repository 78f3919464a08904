"""An example wayside detector plugin: the highest crib load of each wheel, no inertia
correction, fixed thresholds. A starting point for your own (rail_dyn/detector_plugins.py says
what a detector is fed and returns).

    rail-dyn detect bags/wayside_wheel_flat \
        --detector examples/peak_load_detector.py:PeakLoadDetector --param warn_n=250000.0

Each crib circuit sees the wheels of its rail one after the other: a run of samples above
``presence_n`` (runs closer than ``merge_gap_s`` are one wheel: a flat unloads it for a few
ms; runs shorter than ``min_pulse_s`` are waves, not wheels). The k-th run of every crib of a
rail is wheel k of that rail; its peak is the largest of those runs' loads, its nominal the
median of their medians. A wheel is reported once every crib of its rail has seen it go by.
"""

from dataclasses import dataclass

import numpy as np

from rail_dyn.wayside.impact_detector import WheelPassage
from rail_dyn.model.schema import param


@dataclass(frozen=True)
class PeakLoadParams:
    presence_n: float = param(30e3, gt=0, unit="N", doc="crib load taken as a wheel present")
    merge_gap_s: float = param(0.01, gt=0, unit="s", doc="runs closer than this are one wheel")
    min_pulse_s: float = param(0.0025, gt=0, unit="s", doc="shorter runs are not wheels "
                               "(impact waves running along the rail)")
    warn_n: float = param(250e3, gt=0, unit="N", doc="peak for WARN")
    error_n: float = param(400e3, gt=0, unit="N", doc="peak for ERROR")


class PeakLoadDetector:
    Params = PeakLoadParams

    def __init__(self, names, params):
        self.p = params
        self.names = list(names)
        self.side_of = [n.rsplit("_", 1)[-1] for n in self.names]
        self.open = [None] * len(self.names)          # crib -> the run under way
        self.runs = [[] for _ in self.names]          # crib -> finished runs
        self.reported = {"left": 0, "right": 0}

    def feed(self, t, load, accel=None):
        load = np.nan_to_num(np.asarray(load, dtype=float), nan=0.0)
        for i, f in enumerate(load):
            run = self.open[i]
            if f > self.p.presence_n:
                if run is None:
                    run = self.open[i] = {"peak": 0.0, "t_peak": t, "loads": [], "start": t,
                                          "last": t}
                run["last"] = t
                run["loads"].append(f)
                if f > run["peak"]:
                    run["peak"], run["t_peak"] = f, t
            elif run is not None and t - run["last"] >= self.p.merge_gap_s:
                self._end(i)
        return self._ready(final=False)

    def flush(self):
        for i, run in enumerate(self.open):
            if run is not None:
                self._end(i)
        return self._ready(final=True)

    def _end(self, i):
        run, self.open[i] = self.open[i], None
        if run["last"] - run["start"] >= self.p.min_pulse_s:
            self.runs[i].append(run)

    def _ready(self, final):
        out = []
        for side in ("left", "right"):
            cribs = [i for i, s in enumerate(self.side_of) if s == side]
            if not cribs:
                continue
            seen = [len(self.runs[i]) for i in cribs]
            upto = max(seen) if final else min(seen)
            while self.reported[side] < upto:
                k = self.reported[side]
                self.reported[side] += 1
                runs = [self.runs[i][k] for i in cribs if len(self.runs[i]) > k]
                best = max(runs, key=lambda r: r["peak"])
                nominal = float(np.median([np.median(r["loads"]) for r in runs]))
                peak = best["peak"]
                level = ("ERROR" if peak >= self.p.error_n else
                         "WARN" if peak >= self.p.warn_n else "OK")
                out.append(WheelPassage(wheel=f"axle_{k + 1}", side=side,
                                        time_s=best["t_peak"], peak_n=peak, nominal_n=nominal,
                                        speed_kmh=float("nan"), n_cribs=len(runs),
                                        level=level))
        return out
