"""Wayside wheel impact load detector (WILD) core: per-wheel peak, nominal and impact ratio
from crib shear circuits, with AAR/FRA alarm levels. No ROS, no I/O: arrays in, reports out.

Principle (Battelle, US 4,701,866): load circuits over an instrumented length of at least one
wheel circumference; each wheel's largest load is compared with set levels. A crib circuit
reads the load on the rail between its two shear gauges, so it shows one pulse per wheel, the
wheel's force while the wheel is in the crib and about zero otherwise. A wheel's pulses lie on
a line over the rail's cribs (crib k at t0 + x_k / v): the wheels are those lines, in order
of passage, and a pulse on no line (an impact's wave in an empty crib) is nobody's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Optional, Sequence

import numpy as np

from ..model.schema import param
from ..model.site import DEFAULT_SITE, SiteLayout

__all__ = ["DetectorParams", "WheelPassage", "detect_impacts", "StreamingDetector", "KIPS",
           "feed_rows", "has_builtin_feed"]

KIPS = 4448.2216  # N


@dataclass(frozen=True)
class DetectorParams:
    warn_n: float = param(65 * KIPS, gt=0, unit="N", doc="owner notification level (WARN)",
                          source="AAR programme: 65 kips (289 kN)")
    error_n: float = param(90 * KIPS, gt=0, unit="N", doc="condemnable level (ERROR)",
                           source="AAR; FRA Safety Advisory 2023-04: 90 kips (400 kN)")
    ratio_warn: float = param(3.0, gt=1, unit="-", doc="impact ratio (peak / nominal) for WARN",
                              source="a common flawed-wheel criterion (Europe)")
    presence_n: float = param(10e3, gt=0, unit="N", doc="crib load above which a wheel is taken "
                              "to be in the crib",
                              source="below an empty 286k freight car's wheel (49,400 lb "
                                     "light weight: 27 kN a wheel; was 30 kN, which "
                                     "lost empty cars and shifted the axle count)")
    gain: float = param(1.0, gt=0, unit="-", doc="calibration gain on the crib loads (static "
                        "calibration, AAR S-6101)")
    inertia_correction: bool = param(True, doc="add back each crib's rail segment mass "
                                     "(the rail between its gauges: mass per metre x gauge "
                                     "length, from the site) times the crib accelerometer's "
                                     "reading: the shear difference misses the segment's own "
                                     "inertia, large at an impact",
                                     source="136RE on the paper's track: 67.4 kg/m x 0.3035 m "
                                            "= 20.5 kg")
    merge_gap_s: float = param(0.01, gt=0, unit="s", doc="load pulses on one crib closer than "
                               "this are one wheel (a flat unloads the wheel for a few ms); "
                               "below the gap between two axles up to ~400 km/h")
    min_pulse_s: float = param(0.0025, gt=0, unit="s", doc="shorter pulses are not wheels "
                               "(impact waves running along the rail); a wheel takes ~4 ms to "
                               "cross a crib even at 400 km/h")
    window: str = param("pulse", choices=("pulse", "gauge"),
                        doc="where a wheel's load is read on each crib, along the wheel's "
                            "line on the site (its pulses on every crib, its speed and "
                            "timing): 'pulse', over its whole load pulse there; 'gauge', only "
                            "while it is between the crib's two gauge sections",
                        source="measured over 120 passages with 50/80 mm flats "
                               "(docs/sites.md): against what the circuits read of each "
                               "wheel's own force, 'pulse' +0.4 +- 1.7 % on sound wheels, "
                               "'gauge' -1.8 +- 7.2 % (it misses the wheel's load just beyond "
                               "a gauge section) and a PoD of 35/60 condemnable flats "
                               "against 45/60")

    def check(self, path: str) -> None:
        from ..model.errors import ScenarioError
        if self.error_n <= self.warn_n:
            raise ScenarioError(f"{path or 'detector'}.error_n: got {self.error_n}; allowed: > "
                                f"warn_n ({self.warn_n})")


@dataclass
class WheelPassage:
    wheel: str              # "axle_1" ... in order of passage
    side: str               # "left" / "right"
    time_s: float           # time of the peak
    peak_n: float
    nominal_n: float
    speed_kmh: float
    n_cribs: int
    level: str = "OK"
    per_crib_n: list = field(default_factory=list)

    @property
    def impact_ratio(self) -> float:
        return self.peak_n / self.nominal_n if self.nominal_n > 0 else math.inf

    def as_status(self) -> dict:
        """A diagnostic_msgs/DiagnosticStatus as a plain dict (for the message builders)."""
        return {"level": self.level, "name": f"rail_dyn: wheel {self.wheel} {self.side}",
                "message": f"peak {self.peak_n / 1e3:.1f} kN, nominal {self.nominal_n / 1e3:.1f}"
                           f" kN, impact ratio {self.impact_ratio:.2f}",
                "hardware_id": "wayside_impact_detector",
                "values": {"wheel_id": self.wheel, "side": self.side,
                           "peak_kn": f"{self.peak_n / 1e3:.2f}",
                           "nominal_kn": f"{self.nominal_n / 1e3:.2f}",
                           "impact_ratio": f"{self.impact_ratio:.3f}",
                           "speed_kmh": f"{self.speed_kmh:.1f}", "time_s": f"{self.time_s:.6f}",
                           "cribs": str(self.n_cribs)}}


def pulses(t: np.ndarray, f: np.ndarray, threshold: float, merge_gap: float = 0.0,
           min_duration: float = 0.0):
    """(t_peak, peak, median, t_centre) of each run of f > threshold; runs separated by less
    than ``merge_gap`` seconds are one; runs shorter than ``min_duration`` are dropped."""
    return _pulse_values(t, f, _runs(t, f, threshold, merge_gap), min_duration)


def _runs(t: np.ndarray, f: np.ndarray, threshold: float, merge_gap: float) -> list:
    """[start, stop) index pairs of the runs of f > threshold, those closer than
    ``merge_gap`` seconds merged."""
    above = np.nan_to_num(f, nan=0.0) > threshold
    if not above.any():
        return []
    d = np.diff(above.astype(np.int8))
    starts = list(np.flatnonzero(d == 1) + 1)
    stops = list(np.flatnonzero(d == -1) + 1)
    if above[0]:
        starts.insert(0, 0)
    if above[-1]:
        stops.append(above.size)
    runs = []
    for a, b in zip(starts, stops):
        if runs and t[a] - t[runs[-1][1] - 1] < merge_gap:
            runs[-1][1] = b
        else:
            runs.append([a, b])
    return runs


def _pulse_values(t: np.ndarray, f: np.ndarray, runs: list, min_duration: float) -> list:
    """(t_peak, peak, median, t_centre) of each run at least ``min_duration`` long."""
    out = []
    for a, b in runs:
        if t[b - 1] - t[a] < min_duration:
            continue
        seg = np.nan_to_num(f[a:b], nan=0.0)
        i = a + int(np.argmax(seg))
        # the median of a crib pulse (a trapezoid with a wide top) is its plateau: the wheel's
        # nominal load while inside the crib
        out.append((float(t[i]), float(f[i]), float(np.median(seg)), float(t[a:b].mean())))
    return out


def detect_impacts(t: np.ndarray, crib_load: np.ndarray, names: Sequence[str],
                   chainage: Sequence[float], params: Optional[DetectorParams] = None,
                   crib_accel: Optional[np.ndarray] = None,
                   segment_mass_kg: Optional[Sequence[float]] = None,
                   gauge_spans: Optional[Sequence[tuple]] = None) -> list[WheelPassage]:
    """Wheel passages from crib-circuit load histories.

    Args:
        t: (n,) sample times, s.
        crib_load: (n, cribs) loads, N (NaN where a circuit has no reading yet).
        crib_accel: (n, cribs) downward rail accelerations at the crib centres, m/s^2, for
            the inertia correction (optional).
        names: crib names ending in ``_left`` or ``_right`` (the rail).
        chainage: crib centre chainages, m (speed estimate), from the site.
        params: levels and thresholds.
        segment_mass_kg: (cribs,) the rail's mass between each crib's gauges, kg, from the
            site (the inertia correction; default: the paper's track, 20.5 kg).
        gauge_spans: (cribs,) each crib's gauge sections' chainages (from, to), m, from the
            site: with ``params.window`` 'gauge' a wheel's load on a crib is read only while
            it is between them (default: the pulses, as with 'pulse').
    """
    p = params or DetectorParams()
    load = _read_load(p, np.asarray(crib_load, dtype=float), crib_accel, segment_mass_kg)
    per_crib = [pulses(t, load[:, c], p.presence_n, p.merge_gap_s, p.min_pulse_s)
                for c in range(load.shape[1])]
    return _passages(t, load, per_crib, names, chainage, p, gauge_spans)


def _read_load(p: DetectorParams, load: np.ndarray, crib_accel, segment_mass_kg
               ) -> np.ndarray:
    """What the detector reads of each crib: gain x (load + segment mass x acceleration)
    (the inertia correction where there are accelerations and it is on)."""
    if crib_accel is not None and p.inertia_correction:
        m = np.asarray(segment_mass_kg if segment_mass_kg is not None else
                       [DEFAULT_SITE.segment_mass_kg("crib_1_left")] * load.shape[1])
        load = load + m[None, :] * np.nan_to_num(np.asarray(crib_accel, dtype=float))
    return p.gain * load


def _passages(t: np.ndarray, load: np.ndarray, per_crib: list, names, chainage,
              p: DetectorParams, gauge_spans, skip: frozenset = frozenset()
              ) -> list[WheelPassage]:
    """The wheel passages from each crib's pulses (``load``: as read, ``_read_load``);
    wheels (name, side) in ``skip`` are left out (a streaming detector's reported ones)."""
    sides: dict[str, list] = {"left": [], "right": []}
    for c, name in enumerate(names):
        side = "left" if name.endswith("left") else "right"
        sides[side].append((chainage[c], per_crib[c], c))
    gauged = gauge_spans is not None and p.window == "gauge"  # else the pulses
    out = []
    for side, cribs in sides.items():
        if not cribs:
            continue
        cribs.sort(key=lambda c: c[0])
        x = np.array([c[0] for c in cribs])
        cols = [c[2] for c in cribs]
        wheels = _wheel_tracks([pl for _, pl, _ in cribs], x)
        for w, track in enumerate(wheels):
            if (f"axle_{w + 1}", side) in skip:
                continue
            have = [k for k, pu in enumerate(track) if pu is not None]
            # (time of peak, peak, plateau) a crib, NaN where the wheel left no pulse
            times, peaks, plateaus = np.array([pu[:3] if pu is not None else (np.nan,) * 3
                                               for pu in track]).T.copy()
            centres = np.array([track[k][3] for k in have])
            speed = _speed_kmh(centres, x[have])
            if gauged and math.isfinite(speed) and speed > 0:
                _in_gauge(t, load, cols, gauge_spans, centres, x[have],
                          x, speed / 3.6, peaks, plateaus, times)
            used = np.isfinite(peaks)
            i = int(np.nanargmax(peaks))
            wp = WheelPassage(wheel=f"axle_{w + 1}", side=side, time_s=float(times[i]),
                              peak_n=float(peaks[i]), nominal_n=float(np.median(plateaus[used])),
                              speed_kmh=speed, n_cribs=int(used.sum()),
                              per_crib_n=[float(v) for v in peaks])
            if wp.peak_n >= p.error_n:
                wp.level = "ERROR"
            elif wp.peak_n >= p.warn_n or wp.impact_ratio >= p.ratio_warn:
                wp.level = "WARN"
            out.append(wp)
    return sorted(out, key=lambda w: (w.wheel, w.side))


def _wheel_tracks(per_crib: list, x: np.ndarray) -> list[list]:
    """The wheels on one rail from the pulses of its cribs (in chainage order ``x``): each
    wheel a list a crib of its pulse there or None. A wheel crosses crib k at
    t0 + x_k / v: the speed v is the median over adjacent cribs of each pulse's speed to the
    next crib's first later pulse; pulses whose t0 = t - x / v lie within a quarter metre of
    travel are one wheel, and a wheel needs pulses on half the cribs (at least two). A
    flat's impact loads empty cribs all at once (a pulse at one time on several cribs, not
    on a wheel's line): those pulses fit no wheel's line and are left out, where taking
    the k-th pulse for the k-th wheel shifts every later wheel on that crib."""
    n = len(per_crib)
    if n < 2:
        return [[pu] for pu in per_crib[0]] if n else []
    v = []
    for k in range(n - 1):
        # a crib's pulse centres rise with time: the first later one by bisection
        nxt = np.array([pu[3] for pu in per_crib[k + 1]])
        here = np.array([pu[3] for pu in per_crib[k]])
        j = np.searchsorted(nxt, here, "right")
        ok = j < nxt.size
        v.append((x[k + 1] - x[k]) / (nxt[j[ok]] - here[ok]))
    v = np.concatenate(v)
    if not v.size:
        return []
    speed = float(np.median(v))
    tol = 0.25 / speed
    items = sorted((pu[3] - x[k] / speed, k, pu) for k in range(n) for pu in per_crib[k])
    clusters: list = []
    for t0, k, pu in items:
        if clusters and t0 - clusters[-1][-1][0] <= tol:
            clusters[-1].append((t0, k, pu))
        else:
            clusters.append([(t0, k, pu)])
    need = max(2, math.ceil(n / 2))
    out = []
    for cl in clusters:
        if len({k for _, k, _ in cl}) < need:
            continue
        mid = float(np.median([t0 for t0, _, _ in cl]))
        track: list = [None] * n
        for t0, k, pu in cl:  # two pulses on one crib: the one nearer the wheel's line
            if track[k] is None or abs(t0 - mid) < abs(track[k][3] - x[k] / speed - mid):
                track[k] = pu
        out.append(track)
    return out


def _in_gauge(t, load, cols, spans, centres, xc, x, v, peaks, plateaus, times) -> None:
    """Each crib's peak, plateau and peak time (updated in place) read only while the wheel
    is between the crib's gauge sections: its passage fitted over its pulses (centres at
    chainages ``xc``, speed ``v`` m/s, the median time offset); a crib where the wheel left
    no pulse (a flat unloading it) is read too. A crib whose window holds no sample keeps
    its pulse's values (NaN where none)."""
    t0 = float(np.median(centres - xc / v))      # the wheel at chainage 0
    for k, c in enumerate(cols):
        a, b = spans[c]
        lo, hi = np.searchsorted(t, t0 + a / v), np.searchsorted(t, t0 + b / v, "right")
        if hi <= lo or hi >= t.size:  # not yet all there (live): wait for it
            continue
        seg = np.nan_to_num(load[lo:hi, c], nan=0.0)
        j = int(np.argmax(seg))
        peaks[k], plateaus[k], times[k] = seg[j], float(np.median(seg)), t[lo + j]


def _speed_kmh(t: np.ndarray, x: np.ndarray) -> float:
    """The wheel's speed from its pulses' centres (s) at the cribs' chainages (m): the median
    of the pairwise slopes (Theil-Sen), so that one crib whose pulse a flat's impact has
    shifted does not move it (a least-squares fit read a flat wheel 2-3 % off)."""
    if len(t) < 2:
        return math.nan
    i, j = np.triu_indices(len(t), 1)
    dt = t[j] - t[i]
    ok = np.abs(dt) > 0
    return float(np.median((x[j] - x[i])[ok] / dt[ok]) * 3.6) if ok.any() else math.nan


class StreamingDetector:
    """Feeds crib samples as they arrive; reports each wheel passage once, when the zone has
    gone quiet after it (no crib loaded for ``merge_gap_s``). Fed a whole bag and flushed, it
    gives exactly :func:`detect_impacts` on that bag: live and offline reports agree.
    The built-in detector plugin 'crib' (``detector_plugins``)."""

    Params = DetectorParams

    def __init__(self, names: Sequence[str], params: Optional[DetectorParams] = None,
                 site: Optional[SiteLayout] = None):
        self.names = list(names)
        self.params = params or DetectorParams()
        self.use_site(site)

    def use_site(self, site: Optional[SiteLayout]) -> None:
        """Place the circuits on ``site`` (None: the paper's default site, for a bag recorded
        before sites were in bags): their chainages give the speed, their gauge lengths the
        inertia correction. Live, the site may come after the first sample: any time before
        the first passage is computed is in time."""
        self.site = site or DEFAULT_SITE
        self.chainage = [self.site.crib_chainage(n) for n in self.names]
        self.segment_mass = [self.site.segment_mass_kg(n) for n in self.names]
        self.gauge_spans = [self.site.gauge_span(n) for n in self.names]
        self._hist = _History(len(self.names))
        self._crib = [_CribPulses() for _ in self.names]
        self._reported: set = set()
        self._active = False
        self._quiet_since = None

    def feed(self, t: float, load: Sequence[float], accel: Optional[Sequence[float]] = None
             ) -> list[WheelPassage]:
        row = self._hist.append(t, load, accel)
        # a NaN channel compares False, as a missing load (presence_n > 0); one comparison
        # instead of nan_to_num + nanmax: a fifth of a day's CPU went to those two
        loaded = bool((row > self.params.presence_n).any())
        if loaded:
            self._active, self._quiet_since = True, None
            return []
        if self._active:
            self._quiet_since = self._quiet_since if self._quiet_since is not None else t
            if t - self._quiet_since >= self.params.merge_gap_s:
                self._active = False
                return self._new_passages()
        return []

    def feed_many(self, t: np.ndarray, loads: np.ndarray, accels: Optional[np.ndarray] = None
                  ) -> list[WheelPassage]:
        """:meth:`feed` of each row in turn, in one call (a bag or a run held as arrays):
        the same reports at the same samples. A subclass whose ``feed`` is its own is fed
        sample by sample."""
        if not has_builtin_feed(self):
            return feed_rows(self.feed, t, loads, accels)
        h = self._hist
        n0 = h.n
        h.extend(t, loads, accels)
        n1 = h.n
        loaded = (np.asarray(loads) > self.params.presence_n).any(axis=1).tolist()
        gap = self.params.merge_gap_s
        out = []
        for i, ti in enumerate(np.asarray(t, dtype=float).tolist()):
            if loaded[i]:
                self._active, self._quiet_since = True, None
                continue
            if self._active:
                if self._quiet_since is None:
                    self._quiet_since = ti
                if ti - self._quiet_since >= gap:
                    self._active = False
                    h.n = n0 + i + 1          # the history as feed() had it at this sample
                    out += self._new_passages()
                    h.n = n1
        return out

    def flush(self) -> list[WheelPassage]:
        return self._new_passages()

    def all_passages(self) -> list[WheelPassage]:
        return self._passages(frozenset())

    def _passages(self, skip: frozenset) -> list[WheelPassage]:
        """``detect_impacts`` on the history so far, each crib's pulses found only in what
        came since its last final pulse (``_CribPulses``): linear in a train's samples, where
        reading the whole history at each quiet gap was quadratic (measured: 113 s for a
        104-car train's samples, 8x a 13-car train's 2.6 s)."""
        h = self._hist
        if not h.n:
            return []
        p = self.params
        t, load = h.t, h.read(p, self.segment_mass)
        per_crib = [cp.pulses(t, load[:, c], p) for c, cp in enumerate(self._crib)]
        return _passages(t, load, per_crib, self.names, self.chainage, p, self.gauge_spans,
                         skip)

    def _new_passages(self) -> list[WheelPassage]:
        out = []
        for w in self._passages(frozenset(self._reported)):
            key = (w.wheel, w.side)
            if key not in self._reported:
                self._reported.add(key)
                out.append(w)
        return out


def has_builtin_feed(detector) -> bool:
    """Whether ``detector`` is fed by :meth:`StreamingDetector.feed` itself (not a plugin's
    own ``feed``): then ``feed_many`` gives the same reports in one call."""
    return isinstance(detector, StreamingDetector) and \
        type(detector).feed is StreamingDetector.feed


def feed_rows(feed, t, loads, accels=None) -> list[WheelPassage]:
    """``feed(t_i, loads_i, accels_i)`` for each row in turn; the reports in order."""
    out = []
    for i in range(len(t)):
        out += feed(float(t[i]), loads[i], None if accels is None else accels[i])
    return out


class _History:
    """A streaming detector's samples: times, loads and accelerations in arrays that grow
    by doubling, and what the detector reads of the loads (``_read_load``), made once a
    sample."""

    def __init__(self, cribs: int):
        self.n, self._read_n = 0, 0
        self._t = np.zeros(1024)
        self._load = np.zeros((1024, cribs))
        self._acc = np.full((1024, cribs), np.nan)
        self._read = np.zeros((1024, cribs))

    def _room(self, k: int) -> None:
        need = self.n + k
        if need <= self._t.size:
            return
        size = max(need, 2 * self._t.size)

        def grow(a, fill):
            b = np.full((size,) + a.shape[1:], fill)
            b[:self.n] = a[:self.n]
            return b
        self._t, self._load = grow(self._t, 0.0), grow(self._load, 0.0)
        self._acc, self._read = grow(self._acc, np.nan), grow(self._read, 0.0)

    def extend(self, t: np.ndarray, loads: np.ndarray, accels) -> None:
        k = len(t)
        self._room(k)
        a = self.n
        self._t[a:a + k] = t
        self._load[a:a + k] = loads
        if accels is not None:
            self._acc[a:a + k] = accels
        self.n = a + k

    def append(self, t: float, load, accel) -> np.ndarray:
        self._room(1)
        i = self.n
        self._t[i] = t
        self._load[i] = load
        if accel is not None:
            self._acc[i] = accel
        self.n = i + 1
        return self._load[i]

    @property
    def t(self) -> np.ndarray:
        return self._t[:self.n]

    def read(self, p: DetectorParams, segment_mass) -> np.ndarray:
        """(n, cribs) loads as read; the samples since the last call are converted now
        (elementwise: the same numbers as converting the whole history at once)."""
        a, b = self._read_n, self.n
        if b > a:
            self._read[a:b] = _read_load(p, self._load[a:b], self._acc[a:b], segment_mass)
            self._read_n = b
        return self._read[:b]


class _CribPulses:
    """One crib's pulses, those that no later sample can change kept: all runs but the last
    are final (the gap to the next is at least merge_gap), and the last one too once the
    crib has been quiet for merge_gap after it. Each call finds pulses only from the end of
    the last final run (a sample below the threshold, so no run there continues one before)."""

    def __init__(self):
        self.final: list = []
        self.start = 0

    def pulses(self, t: np.ndarray, f: np.ndarray, p: DetectorParams) -> list:
        a = self.start
        runs = _runs(t[a:], f[a:], p.presence_n, p.merge_gap_s)
        n = t.size - a
        keep = len(runs)
        if runs and not (runs[-1][1] < n and t[-1] - t[a + runs[-1][1] - 1] >= p.merge_gap_s):
            keep -= 1   # the last run may still grow, or merge with one to come
        done = _pulse_values(t[a:], f[a:], runs[:keep], p.min_pulse_s)
        tail = _pulse_values(t[a:], f[a:], runs[keep:], p.min_pulse_s)
        self.final += done
        if keep:
            self.start = a + runs[keep - 1][1]
        return self.final + tail
