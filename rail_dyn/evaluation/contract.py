"""What a detector plugin must return, checked where it returns it: every path that runs a
detector (``rail-dyn detect``, ``detect --live``, the rclpy detector node, campaigns) builds
it through ``detector_plugins.DetectorSpec.make``, which wraps it in :class:`Checked`. A
violation ends the run in one line naming the plugin, the wheel and the field; an exception
inside the plugin likewise (its type and text kept, no traceback)."""

from __future__ import annotations

import math
import numbers

from ..model.errors import RailDynError

__all__ = ["DetectorContractError", "Checked", "check_passage", "MAX_FORCE_N", "LEVELS"]

LEVELS = ("OK", "WARN", "ERROR")
#: no wheel/rail contact force comes near this (25x the 90 kips condemnable level): a
#: reading above it is a unit or scaling fault, not a load
MAX_FORCE_N = 1e7


class DetectorContractError(RailDynError):
    """A detector returned something a WheelPassage may not hold, or raised."""


def _number(name: str, value, detector: str, who: str, lo: float, hi: float,
            nan_ok: bool = False) -> None:
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise DetectorContractError(f"detector {detector!r}: wheel {who}: {name}: got {value!r}"
                                    f" ({type(value).__name__}); allowed: a number")
    v = float(value)
    if math.isnan(v) and nan_ok:
        return
    if not (math.isfinite(v) and lo <= v <= hi):
        raise DetectorContractError(f"detector {detector!r}: wheel {who}: {name}: got {v!r}; "
                                    f"allowed: a finite number in [{lo:g}, {hi:g}]"
                                    + (" (or NaN: unknown)" if nan_ok else ""))


def check_passage(p, detector: str) -> None:
    """Raise :class:`DetectorContractError` unless ``p`` is a WheelPassage within bounds."""
    from ..wayside.impact_detector import WheelPassage
    if not isinstance(p, WheelPassage):
        raise DetectorContractError(f"detector {detector!r}: returned {type(p).__name__} "
                                    f"{p!r:.80}; allowed: WheelPassage objects "
                                    f"(rail_dyn.wayside.impact_detector)")
    wheel = p.wheel if isinstance(p.wheel, str) else repr(p.wheel)
    who = f"{wheel} {p.side}"
    if not isinstance(p.wheel, str) or not p.wheel.startswith("axle_") \
            or not p.wheel[5:].isdigit() or int(p.wheel[5:]) < 1:
        raise DetectorContractError(f"detector {detector!r}: wheel {who}: wheel: got "
                                    f"{p.wheel!r}; allowed: 'axle_<k>', k = 1, 2, ... in "
                                    f"order of passage")
    if p.side not in ("left", "right"):
        raise DetectorContractError(f"detector {detector!r}: wheel {who}: side: got "
                                    f"{p.side!r}; allowed: 'left' or 'right'")
    if p.level not in LEVELS:
        raise DetectorContractError(f"detector {detector!r}: wheel {who}: level: got "
                                    f"{p.level!r}; allowed: {', '.join(LEVELS)}")
    _number("peak_n", p.peak_n, detector, who, 0.0, MAX_FORCE_N)
    _number("nominal_n", p.nominal_n, detector, who, 0.0, MAX_FORCE_N)
    _number("time_s", p.time_s, detector, who, 0.0, 1e9)
    _number("speed_kmh", p.speed_kmh, detector, who, -1e4, 1e4, nan_ok=True)


class Checked:
    """A detector whose every returned passage is checked and whose exceptions end in one
    line; other attributes are the detector's own."""

    def __init__(self, detector, name: str):
        self.inner = detector
        self.name = name

    def __getattr__(self, item):
        return getattr(self.inner, item)

    def _checked(self, out, call: str):
        if out is None:
            return []
        if not isinstance(out, (list, tuple)):
            raise DetectorContractError(f"detector {self.name!r}: {call} returned "
                                        f"{type(out).__name__}; allowed: a list of "
                                        f"WheelPassage")
        for p in out:
            check_passage(p, self.name)
        return list(out)

    def feed(self, t, load, accel=None):
        try:
            out = self.inner.feed(t, load, accel)
        except DetectorContractError:
            raise
        except Exception as exc:  # noqa: BLE001 - a plugin's fault, said in one line
            raise DetectorContractError(f"detector {self.name!r}: feed() raised at t = "
                                        f"{t:.6f} s: {type(exc).__name__}: {exc}") from None
        return self._checked(out, "feed()")

    def feed_many(self, t, loads, accels=None):
        """``feed`` of each row in turn (a plugin's own ``feed`` checked at each sample); the
        built-in detector's ``feed_many`` in one call, its passages checked as ``feed``'s."""
        from ..wayside.impact_detector import feed_rows, has_builtin_feed
        if not has_builtin_feed(self.inner):
            return feed_rows(self.feed, t, loads, accels)
        try:
            out = self.inner.feed_many(t, loads, accels)
        except DetectorContractError:
            raise
        except Exception as exc:  # noqa: BLE001 - a plugin's fault, said in one line
            raise DetectorContractError(f"detector {self.name!r}: feed() raised: "
                                        f"{type(exc).__name__}: {exc}") from None
        return self._checked(out, "feed()")

    def flush(self):
        try:
            out = self.inner.flush()
        except Exception as exc:  # noqa: BLE001
            raise DetectorContractError(f"detector {self.name!r}: flush() raised: "
                                        f"{type(exc).__name__}: {exc}") from None
        return self._checked(out, "flush()")
