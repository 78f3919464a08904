"""Collected outputs of a run: named time histories as NumPy arrays (SI units).

Per-wheel arrays have columns ``w1_left, w1_right, w2_left, w2_right``; per-sleeper arrays are
(n, window) and go with ``sleeper_index`` (n, window), the ground index of each column's sleeper
at that sample; :meth:`Result.sleeper_history` picks one ground sleeper out of them.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..model.params import WHEEL_NAMES
from ..model.vehicle import DOF_NAMES

__all__ = ["Result"]


class Result:
    wheel_names = WHEEL_NAMES
    vehicle_dof_names = DOF_NAMES

    def __init__(self, data: dict, meta: dict):
        self._data = data
        self.meta = meta

    @classmethod
    def from_samples(cls, samples: list[dict], sim, peak=None, minimum=None) -> "Result":
        data = {k: np.array([s[k] for s in samples]) for k in samples[0]}
        return cls.from_arrays(data, sim, peak, minimum)

    @classmethod
    def from_arrays(cls, data: dict, sim, peak=None, minimum=None) -> "Result":
        """From arrays with a leading sample axis (``Simulation.record``)."""
        sc = sim.scenario
        meta = {"scenario": sc.name, "speed_kmh": sc.speed_kmh, "dt_s": sim.dt,
                "static_wheel_load_n": sim.system.static_load,
                "static_contact_force_n": sim.static.contact_force.copy(),
                "static_rail_deflection_m": sim.static.rail_deflection.copy(),
                "cuts": sim.cuts, "steps": sim.step_index}
        if peak is not None:
            meta["peak_contact_force_n"] = peak
            meta["min_contact_force_n"] = minimum
        return cls(data, meta)

    def __getattr__(self, name):
        try:
            return self.__dict__["_data"][name]
        except KeyError:
            raise AttributeError(f"Result has no output {name!r}; outputs: "
                                 f"{', '.join(sorted(self.__dict__['_data']))}") from None

    def __getitem__(self, name):
        return self._data[name]

    @property
    def names(self) -> list[str]:
        return sorted(self._data)

    @property
    def peak_contact_force(self) -> np.ndarray:
        """Largest contact force of each wheel over every step (not just output samples)."""
        return self.meta.get("peak_contact_force_n", self._data["contact_force"].max(0))

    def sleeper_history(self, index: int, name: str = "pad_force") -> np.ndarray:
        """Time history of a per-sleeper output for ground sleeper ``index``; NaN while that
        sleeper is outside the window."""
        idx = self._data["sleeper_index"]
        vals = self._data[name]
        out = np.full((idx.shape[0],) + vals.shape[2:], np.nan)
        rows, cols = np.nonzero(idx == index)
        out[rows] = vals[rows, cols]
        return out

    def save_npz(self, path: str | Path) -> None:
        """All outputs into one compressed ``.npz`` (``np.load`` reads it), streamed from
        their files where the run stored them on disk (``Simulation.run(store=...)``)."""
        from .npy_store import write_npz
        write_npz(path, self._data)
