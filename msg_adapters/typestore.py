"""Jazzy message types: schema text, type hash and CDR bytes, with or without rclpy.

Messages are built as plain nested dicts (field name -> value; arrays as lists or NumPy
arrays). :func:`serialize` turns one into CDR bytes with rail_dyn's own encoder
(:mod:`msg_adapters.cdr`) whatever is installed, so a bag and the wire carry the same bytes
with and without rclpy (rclpy's serializer leaves padding uninitialised and over-sizes
JointState). :func:`serialize_rosbags` is the reference it is tested against. Schema text
(``ros2msg``, nested definitions concatenated as rosbag2 does) and the RIHS01 type hash come
from the ``rosbags`` Jazzy typestore; :func:`deserialize` decodes with it.
"""

from __future__ import annotations

import functools
from typing import Any, Mapping

import numpy as np

from .cdr import encode

__all__ = ["serialize", "serialize_rosbags", "deserialize", "msgdef", "type_hash", "TYPES"]

#: Every message type rail_dyn publishes.
TYPES = ("rosgraph_msgs/msg/Clock", "geometry_msgs/msg/WrenchStamped", "sensor_msgs/msg/Imu",
         "sensor_msgs/msg/JointState", "diagnostic_msgs/msg/DiagnosticArray")


@functools.lru_cache(maxsize=None)
def _store():
    from rosbags.typesys import Stores, get_typestore
    return get_typestore(Stores.ROS2_JAZZY)


def msgdef(typename: str) -> str:
    """ros2msg schema text: the definition, then each nested one after a line of 80 '='
    and 'MSG: pkg/Type'."""
    return _store().generate_msgdef(typename, ros_version=2)[0]


def type_hash(typename: str) -> str:
    """RIHS01 type description hash (REP 2011)."""
    return _store().hash_rihs01(typename)


def _fields(typename: str):
    return _store().fielddefs[typename][1]


def _build_rosbags(typename: str, data: Mapping[str, Any]):
    store = _store()
    cls = store.types[typename]
    kwargs = {}
    for name, desc in _fields(typename):
        value = data.get(name)
        kwargs[name] = _value_rosbags(desc, value)
    return cls(**kwargs)


def _default(desc):
    kind = desc[0].name if hasattr(desc[0], "name") else str(desc[0])
    return kind, desc[1]


def _value_rosbags(desc, value):
    kind, arg = _default(desc)
    if kind == "NAME":  # nested message
        return _build_rosbags(_norm(arg), value or {})
    if kind == "BASE":
        base = arg[0]
        if value is None:
            return "" if base == "string" else 0
        return value
    if kind in ("ARRAY", "SEQUENCE"):
        inner, length = arg[0], arg[1] if kind == "ARRAY" else None
        ikind, iarg = _default(inner)
        if ikind == "NAME":
            return [_build_rosbags(_norm(iarg), v) for v in (value or [])]
        base = iarg[0]
        if base == "string":
            return list(value or [])
        dtype = {"float64": np.float64, "float32": np.float32, "uint8": np.uint8,
                 "int8": np.int8, "int32": np.int32, "uint32": np.uint32,
                 "int64": np.int64, "uint64": np.uint64, "octet": np.uint8}[base]
        if value is None:
            value = np.zeros(length or 0)
        return np.asarray(value, dtype=dtype)
    raise TypeError(f"unsupported field kind {kind}")


def _norm(name: str) -> str:
    return name if "/msg/" in name else name.replace("/", "/msg/")


def serialize(typename: str, data: Mapping[str, Any]) -> bytes:
    """CDR bytes (little endian, with the 4-byte encapsulation header) of a message dict."""
    return encode(typename, data)


def serialize_rosbags(typename: str, data: Mapping[str, Any]) -> bytes:
    """The same bytes through the rosbags typestore (the reference; slower)."""
    return bytes(_store().serialize_cdr(_build_rosbags(typename, data), typename))


def deserialize(typename: str, raw: bytes):
    """Decode CDR bytes with the Jazzy typestore (attribute access)."""
    return _store().deserialize_cdr(raw, typename)
