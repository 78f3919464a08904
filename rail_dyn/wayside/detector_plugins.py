"""Wayside detector plugins: your own detector where the built-in crib-circuit one runs.

A detector is a class. The wayside feed (``wayside_feed.CribFeed``: bags, live DDS, the rclpy
detector node alike) constructs it once the crib circuits are known and feeds it every crib
sample in time order:

    det = Cls(names, params)
        names:  the crib circuits, e.g. ['crib_1_left', ..., 'crib_6_right'] ('crib_<k>_<side>':
                between sleepers k and k+1 of that rail; ``impact_detector.crib_chainage``)
        params: an instance of ``Cls.Params`` (a frozen dataclass whose fields are declared
                with ``rail_dyn.model.schema.param``: validated, named in errors) when the class
                has one, else a plain dict of the given values
    det.feed(t, load, accel) -> list[WheelPassage]
        t:      sample time, s (simulation time of the crib sample)
        load:   (n_cribs,) crib-circuit loads, N, compression positive; NaN for a crib outside
                the simulated window
        accel:  (n_cribs,) downward rail accelerations at the crib centres, m/s^2, or None /
                NaN where an accelerometer has not reported
        returns the wheel passages it has finished with (each once)
    det.flush() -> list[WheelPassage]
        end of the run: what is left

``WheelPassage`` (``impact_detector``): wheel ('axle_1' ... in order of passage), side, time
of the peak, peak and nominal load (N), speed, cribs used, level ('OK', 'WARN', 'ERROR').
Everything that runs a detector scores it the same way against the simulator's truth.

Names: 'crib' (the built-in, ``impact_detector.StreamingDetector``), 'package.module:Class'
(importable), or 'path/to/file.py:Class'.
"""

from __future__ import annotations

import dataclasses
import importlib
import importlib.util
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Mapping

from ..model.errors import ScenarioError
from .impact_detector import StreamingDetector
from ..model.schema import build

__all__ = ["BUILTIN", "DetectorSpec", "detector_spec", "resolve"]

BUILTIN = {"crib": StreamingDetector}


def resolve(name: str) -> type:
    """The detector class ``name`` stands for (see the module's doc)."""
    if name in BUILTIN:
        return BUILTIN[name]
    mod_name, sep, cls_name = name.rpartition(":")
    if not sep or not mod_name or not cls_name:
        raise ScenarioError(f"detector: got {name!r}; allowed: {', '.join(BUILTIN)}, "
                            f"'package.module:Class' or 'path/to/file.py:Class'")
    if mod_name.endswith(".py"):
        path = Path(mod_name)
        if not path.is_file():
            raise ScenarioError(f"detector: got {name!r}; no file {str(path)!r}")
        spec = importlib.util.spec_from_file_location(f"rail_dyn_plugin_{path.stem}", path)
        module = importlib.util.module_from_spec(spec)
        sys.modules[spec.name] = module  # dataclasses look their module up by name
        try:
            spec.loader.exec_module(module)
        except Exception as exc:
            raise ScenarioError(f"detector: {str(path)!r} failed to import: "
                                f"{type(exc).__name__}: {exc}") from exc
    else:
        try:
            module = importlib.import_module(mod_name)
        except ImportError as exc:
            raise ScenarioError(f"detector: got {name!r}; module {mod_name!r} does not "
                                f"import ({exc})") from exc
    cls = getattr(module, cls_name, None)
    if not isinstance(cls, type):
        raise ScenarioError(f"detector: got {name!r}; {mod_name!r} has no class {cls_name!r}")
    missing = [m for m in ("feed", "flush") if not callable(getattr(cls, m, None))]
    if missing:
        lacks = ", ".join(m + "()" for m in missing)
        raise ScenarioError(f"detector: {name!r} lacks {lacks}; a detector has feed(t, load, "
                            f"accel) and flush() (rail_dyn.wayside.detector_plugins)")
    return cls


@dataclass(frozen=True)
class DetectorSpec:
    """A detector class with its validated parameters: ``make(names)`` builds one."""

    name: str
    cls: type
    params: Any

    def make(self, names):
        return self.cls(list(names), self.params)


def detector_spec(name: str = "crib", values: Mapping[str, Any] | None = None) -> DetectorSpec:
    """Resolve ``name`` and check ``values`` against its ``Params`` (before any work)."""
    cls = resolve(name)
    values = dict(values or {})
    params_cls = getattr(cls, "Params", None)
    if params_cls is not None and dataclasses.is_dataclass(params_cls):
        return DetectorSpec(name, cls, build(params_cls, values, "detector"))
    return DetectorSpec(name, cls, values)
