"""CDR (XCDR1, little endian) encoders for the fixed layouts rail_dyn publishes.

One deterministic encoder for bags and for the wire, whatever is installed: padding bytes are
zero, sizes are exact (rclpy's serializer leaves padding uninitialised and returned
JointState 8 bytes too long). The bytes equal those of the ``rosbags`` Jazzy typestore,
which stays the reference (tested byte for byte, and decoded by rclpy and mcap-ros2-support).

Rules used (OMG CDR as Fast CDR writes it): a 4-byte encapsulation header ``00 01 00 00``,
alignment counted from after it; a primitive aligns to its own size; a string is a uint32
length including the NUL, the bytes, the NUL; a sequence is a uint32 count then its elements,
and an empty sequence of doubles adds no alignment padding.

Messages come as the plain dicts of :mod:`msg_adapters.messages` (``encode``), or, on the
publishing loop's hot path, as bare values (``clock``, ``wrench_stamped``, ``imu_accel``,
``joint_state``), with the constant parts of a topic's layout prepared once.
"""

from __future__ import annotations

import struct
from typing import Any, Callable, Mapping, Sequence

import numpy as np

__all__ = ["encode", "ENCODERS", "clock", "wrench_stamped", "imu_accel", "joint_state",
           "diagnostic_array", "CdrError"]

_HEADER = b"\x00\x01\x00\x00"
_TIME = struct.Struct("<iI")
_U32 = struct.Struct("<I")


class CdrError(ValueError):
    """A message that does not fit its type (wrong field type or value range)."""


class _Buf:
    """Growing byte buffer; ``pos`` counts from after the encapsulation header."""

    __slots__ = ("b",)

    def __init__(self):
        self.b = bytearray(_HEADER)

    def align(self, n: int) -> None:
        pad = -(len(self.b) - 4) % n
        if pad:
            self.b += b"\x00" * pad

    def time(self, sec: int, nanosec: int) -> None:
        self.align(4)
        if not (-2**31 <= sec < 2**31 and 0 <= nanosec < 2**32):
            raise CdrError(f"builtin_interfaces/Time: sec {sec}, nanosec {nanosec} out of range")
        self.b += _TIME.pack(sec, nanosec)

    def string(self, s: str) -> None:
        raw = s.encode("utf-8")
        if b"\x00" in raw:
            raise CdrError(f"string {s!r}: contains NUL")
        self.align(4)
        self.b += _U32.pack(len(raw) + 1) + raw + b"\x00"

    def u32(self, n: int) -> None:
        self.align(4)
        self.b += _U32.pack(n)

    def f64s(self, values: Sequence[float]) -> None:
        """Fixed-size double array (no count)."""
        if len(values):
            self.align(8)
            self.b += struct.pack(f"<{len(values)}d", *values)

    def f64_seq(self, values: Sequence[float]) -> None:
        self.u32(len(values))
        self.f64s(values)

    def byte(self, v: int) -> None:
        self.b.append(v)

    def header(self, h: Mapping[str, Any]) -> None:
        st = h.get("stamp", {})
        self.time(int(st.get("sec", 0)), int(st.get("nanosec", 0)))
        self.string(h.get("frame_id", ""))


def _xyz(v: Mapping | None, keys="xyz") -> list:
    v = v or {}
    return [float(v.get(k, 0.0)) for k in keys]


def _arr(values, n: int, name: str) -> list:
    out = [float(x) for x in (values if values is not None else [0.0] * n)]
    if len(out) != n:
        raise CdrError(f"{name}: {len(out)} values; the type has exactly {n}")
    return out


def _enc_clock(m) -> bytes:
    b = _Buf()
    c = m.get("clock", {})
    b.time(int(c.get("sec", 0)), int(c.get("nanosec", 0)))
    return bytes(b.b)


def _enc_wrench(m) -> bytes:
    b = _Buf()
    b.header(m.get("header", {}))
    w = m.get("wrench", {})
    b.f64s(_xyz(w.get("force")) + _xyz(w.get("torque")))
    return bytes(b.b)


def _enc_imu(m) -> bytes:
    b = _Buf()
    b.header(m.get("header", {}))
    q = m.get("orientation") or {"w": 1.0}  # the message default is (0, 0, 0, 1)
    b.f64s(_xyz(q, "xyzw") + _arr(m.get("orientation_covariance"), 9, "orientation_covariance")
           + _xyz(m.get("angular_velocity"))
           + _arr(m.get("angular_velocity_covariance"), 9, "angular_velocity_covariance")
           + _xyz(m.get("linear_acceleration"))
           + _arr(m.get("linear_acceleration_covariance"), 9, "linear_acceleration_covariance"))
    return bytes(b.b)


def _enc_joint_state(m) -> bytes:
    b = _Buf()
    b.header(m.get("header", {}))
    names = list(m.get("name") or [])
    b.u32(len(names))
    for n in names:
        b.string(n)
    for key in ("position", "velocity", "effort"):
        b.f64_seq([float(x) for x in (m.get(key) if m.get(key) is not None else [])])
    return bytes(b.b)


def _enc_diagnostic_array(m) -> bytes:
    b = _Buf()
    b.header(m.get("header", {}))
    statuses = list(m.get("status") or [])
    b.u32(len(statuses))
    for s in statuses:
        level = s.get("level", 0)
        level = level[0] if isinstance(level, (bytes, bytearray)) else int(level)
        if not 0 <= level <= 255:
            raise CdrError(f"DiagnosticStatus.level: got {level}; allowed: 0..255 (a byte)")
        b.byte(level)
        for key in ("name", "message", "hardware_id"):
            b.string(s.get(key, ""))
        values = list(s.get("values") or [])
        b.u32(len(values))
        for kv in values:
            b.string(kv.get("key", ""))
            b.string(kv.get("value", ""))
    return bytes(b.b)


#: type name -> encoder of a message dict
ENCODERS: dict[str, Callable[[Mapping], bytes]] = {
    "rosgraph_msgs/msg/Clock": _enc_clock,
    "geometry_msgs/msg/WrenchStamped": _enc_wrench,
    "sensor_msgs/msg/Imu": _enc_imu,
    "sensor_msgs/msg/JointState": _enc_joint_state,
    "diagnostic_msgs/msg/DiagnosticArray": _enc_diagnostic_array,
}


def encode(typename: str, msg: Mapping[str, Any]) -> bytes:
    """CDR bytes of a message dict of one of :data:`ENCODERS`' types."""
    try:
        enc = ENCODERS[typename]
    except KeyError:
        raise CdrError(f"{typename}: no encoder; rail_dyn encodes {', '.join(ENCODERS)}") \
            from None
    return enc(msg)


# ---- hot path: bare values, constant parts prepared once per topic

def _split_ns(ns: int) -> tuple[int, int]:
    return ns // 1_000_000_000, ns % 1_000_000_000


def clock(ns: int) -> bytes:
    return _HEADER + _TIME.pack(*_split_ns(ns))


def _frame(frame_id: str) -> bytes:
    """frame_id as it follows the 8-byte stamp (offset 8: already 4-aligned)."""
    raw = frame_id.encode("utf-8")
    return _U32.pack(len(raw) + 1) + raw + b"\x00"


def _pad_to(offset: int, n: int) -> bytes:
    return b"\x00" * (-offset % n)


def _many(template: bytes, ns, columns) -> list[bytes]:
    """S messages of one fixed layout: ``template`` with the stamp (bytes 4-12) and the
    doubles at the byte offsets of ``columns`` ({offset: (S,) or (S, k) values}) replaced,
    row by row, in one pass of NumPy over the S x len(template) bytes."""
    ns = np.asarray(ns, dtype=np.int64)
    S, L = ns.size, len(template)
    buf = np.empty((S, L), dtype=np.uint8)
    buf[:] = np.frombuffer(template, dtype=np.uint8)
    stamp = np.empty((S, 2), dtype="<u4")
    stamp[:, 0], stamp[:, 1] = np.divmod(ns, 1_000_000_000)
    buf[:, 4:12] = stamp.view(np.uint8).reshape(S, 8)
    for off, vals in columns.items():
        v = np.ascontiguousarray(np.asarray(vals, dtype="<f8").reshape(S, -1))
        buf[:, off:off + 8 * v.shape[1]] = v.view(np.uint8).reshape(S, -1)
    raw = buf.tobytes()
    return [raw[i * L:(i + 1) * L] for i in range(S)]


class _Stamped:
    """Header (stamp + a fixed frame_id) followed by 8-aligned doubles."""

    def __init__(self, frame_id: str, n_doubles: int):
        frame = _frame(frame_id)
        self.frame = frame + _pad_to(8 + len(frame), 8)
        self.body = struct.Struct(f"<{n_doubles}d")
        self.start = 12 + len(self.frame)  # byte offset of the first double


class wrench_stamped(_Stamped):
    """``wrench_stamped(frame_id)(ns, normal_force_n)``: force.z only, the rest zero."""

    def __init__(self, frame_id: str):
        super().__init__(frame_id, 6)

    def __call__(self, ns: int, fz: float) -> bytes:
        return (_HEADER + _TIME.pack(*_split_ns(ns)) + self.frame
                + self.body.pack(0.0, 0.0, fz, 0.0, 0.0, 0.0))

    def many(self, ns, fz) -> list[bytes]:
        """The messages of stamps ``ns`` (S,) and forces ``fz`` (S,) at once."""
        return _many(self(0, 0.0), ns, {self.start + 16: fz})


class imu_accel(_Stamped):
    """``imu_accel(frame_id)(ns, accel_z_up)``: accelerometer only, orientation and angular
    velocity unreported (covariance[0] = -1), as :func:`msg_adapters.messages.imu_accel`."""

    def __init__(self, frame_id: str):
        super().__init__(frame_id, 4 + 9 + 3 + 9 + 3 + 9)
        unknown = (-1.0,) + (0.0,) * 8
        self.pre = (0.0, 0.0, 0.0, 1.0) + unknown + (0.0, 0.0, 0.0) + unknown + (0.0, 0.0)
        self.post = (0.0,) * 9

    def __call__(self, ns: int, az: float) -> bytes:
        return (_HEADER + _TIME.pack(*_split_ns(ns)) + self.frame
                + self.body.pack(*self.pre, az, *self.post))

    def many(self, ns, az) -> list[bytes]:
        """The messages of stamps ``ns`` (S,) and accelerations ``az`` (S,) at once."""
        return _many(self(0, 0.0), ns, {self.start + 8 * len(self.pre): az})


class joint_state:
    """``joint_state(frame_id, names, with_position, with_velocity)(ns, position, velocity,
    effort)``: the names fixed per topic; position/velocity empty where not carried."""

    def __init__(self, frame_id: str, names: Sequence[str], with_position: bool = True,
                 with_velocity: bool = True):
        b = _Buf()
        b.time(0, 0)
        b.string(frame_id)
        b.u32(len(names))
        for n in names:
            b.string(n)
        self.n = len(names)
        self.prefix = bytes(b.b[12:])  # after the header and stamp
        self.flags = (with_position, with_velocity, True)
        self.offset = len(b.b) - 4
        self.seq = struct.Struct(f"<{self.n}d")

    def __call__(self, ns: int, position=(), velocity=(), effort=()) -> bytes:
        out = [_HEADER, _TIME.pack(*_split_ns(ns)), self.prefix]
        off = self.offset
        for carried, values in zip(self.flags, (position, velocity, effort)):
            n = self.n if carried else 0
            if carried and len(values) != n:
                raise CdrError(f"JointState: {len(values)} values for {n} names")
            out.append(_pad_to(off, 4))
            off += -off % 4
            out.append(_U32.pack(n))
            off += 4
            if n:
                out.append(_pad_to(off, 8))
                off += -off % 8
                out.append(self.seq.pack(*values))
                off += 8 * n
        return b"".join(out)

    def many(self, ns, position=None, velocity=None, effort=None) -> list[bytes]:
        """The messages of stamps ``ns`` (S,) and the carried sequences (S, n) at once."""
        zeros = [0.0] * self.n
        args = [zeros if c else () for c in self.flags]
        template = self(0, *args)
        columns, off = {}, self.offset  # offsets in the CDR payload, as in __call__
        for carried, values in zip(self.flags, (position, velocity, effort)):
            off += -off % 4 + 4
            if carried and self.n:
                off += -off % 8
                columns[4 + off] = values  # + the encapsulation header
                off += 8 * self.n
        return _many(template, ns, columns)


def diagnostic_array(msg: Mapping[str, Any]) -> bytes:
    return _enc_diagnostic_array(msg)
