"""Naming detected axles from an AEI reader's consist: the k-th axle a rail's
cribs saw is the train's k-th axle, and the reader's car events say how many axles each
car has. No ROS, no I/O: the live detector node and the offline scoring feed it the same
events (``wayside/aei`` statuses' values)."""

from __future__ import annotations

from typing import Mapping, Optional

__all__ = ["AxleNames"]


class AxleNames:
    """Car and axle of the train's k-th axle (1-based), from the AEI car events so far."""

    def __init__(self):
        self._axles: list[tuple[int, int]] = []
        self._cars: set = set()
        self.train: Optional[str] = None

    def add(self, values: Mapping) -> None:
        """One AEI event's values (event train_start / car / train_end)."""
        ev = values.get("event")
        if ev == "train_start":
            self._axles, self._cars, self.train = [], set(), values.get("train")
        elif ev == "car":
            car = int(values["car"])
            if car in self._cars:  # transient local: a late joiner may get it twice
                return
            self._cars.add(car)
            self._axles += [(car, a) for a in range(1, int(values.get("axles", 4)) + 1)]

    def __call__(self, k: int) -> Optional[tuple[int, int]]:
        return self._axles[k - 1] if 1 <= k <= len(self._axles) else None

    def key(self, wheel: str, side: str) -> Optional[str]:
        """``car/axle/side`` of a detector's ``axle_k`` on ``side``, or None (unknown)."""
        try:
            k = int(wheel.split("_")[1])
        except (IndexError, ValueError):
            return None
        ca = self(k)
        return None if ca is None else f"{ca[0]}/{ca[1]}/{side}"
