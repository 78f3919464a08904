"""Simulation values -> message dicts of the Jazzy common_interfaces types (no I/O).

Frames follow REP 103 (z up): a contact force is the rail's push on the wheel, +z, so a
compressive (positive) normal force is a positive ``wrench.force.z``; accelerations and
displacements, positive down inside rail_dyn, are negated into z-up.
"""

from __future__ import annotations

from typing import Iterable, Mapping, Sequence

__all__ = ["stamp", "clock", "wrench_stamped", "imu_accel", "joint_state", "diagnostic_array",
           "LEVELS"]

LEVELS = {"OK": 0, "WARN": 1, "ERROR": 2, "STALE": 3}


def stamp(ns: int) -> dict:
    """builtin_interfaces/Time from integer nanoseconds (exact)."""
    return {"sec": int(ns // 1_000_000_000), "nanosec": int(ns % 1_000_000_000)}


def _header(ns: int, frame_id: str) -> dict:
    return {"stamp": stamp(ns), "frame_id": frame_id}


def clock(ns: int) -> dict:
    return {"clock": stamp(ns)}


def wrench_stamped(ns: int, frame_id: str, normal_force_n: float) -> dict:
    return {"header": _header(ns, frame_id),
            "wrench": {"force": {"x": 0.0, "y": 0.0, "z": float(normal_force_n)},
                       "torque": {"x": 0.0, "y": 0.0, "z": 0.0}}}


def imu_accel(ns: int, frame_id: str, accel_down: float) -> dict:
    """Accelerometer-only Imu: orientation and angular velocity marked unreported (-1)."""
    unknown = [-1.0] + [0.0] * 8
    return {"header": _header(ns, frame_id),
            "orientation": {"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0},
            "orientation_covariance": unknown,
            "angular_velocity": {"x": 0.0, "y": 0.0, "z": 0.0},
            "angular_velocity_covariance": unknown,
            "linear_acceleration": {"x": 0.0, "y": 0.0, "z": -float(accel_down)},
            "linear_acceleration_covariance": [0.0] * 9}


def joint_state(ns: int, frame_id: str, names: Sequence[str], position: Iterable[float],
                velocity: Iterable[float], effort: Iterable[float]) -> dict:
    return {"header": _header(ns, frame_id), "name": list(names),
            "position": [float(x) for x in position], "velocity": [float(x) for x in velocity],
            "effort": [float(x) for x in effort]}


def diagnostic_array(ns: int, statuses: Sequence[Mapping]) -> dict:
    """statuses: dicts with level ('OK'...), name, message, hardware_id, values {key: value}."""
    out = []
    for s in statuses:
        out.append({"level": LEVELS[s["level"]], "name": s["name"], "message": s["message"],
                    "hardware_id": s.get("hardware_id", ""),
                    "values": [{"key": k, "value": str(v)} for k, v in s["values"].items()]})
    return {"header": _header(ns, ""), "status": out}
