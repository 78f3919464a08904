"""DDS types for ROS 2 topics, generated from the same Jazzy definitions as the bag schemas.

``dds_type("sensor_msgs/msg/Imu")`` builds (once) a cyclonedds ``IdlStruct`` named
``sensor_msgs::msg::dds_::Imu_`` with the fields of the Jazzy typestore: final, keyless structs,
so cyclonedds serialises them as XCDR1, the encoding of Jazzy's middlewares. ``to_dds`` turns a
message dict (``messages.py``) into an instance. Needs the ``cyclonedds`` package.
"""

from __future__ import annotations

import functools
from typing import Any, Mapping

import numpy as np
from cyclonedds.idl import make_idl_struct
from cyclonedds.idl import types as t

from .typestore import _store

__all__ = ["dds_type", "dds_type_name", "to_dds", "dds_topic_name"]

_BASE = {"float64": t.float64, "float32": t.float32, "int8": t.int8, "uint8": t.uint8,
         "int16": t.int16, "uint16": t.uint16, "int32": t.int32, "uint32": t.uint32,
         "int64": t.int64, "uint64": t.uint64, "bool": bool, "string": str, "byte": t.byte,
         "octet": t.byte, "char": t.int8}  # char: one byte on the wire; cyclonedds-python's
#                                           char cannot hold bytes >= 128 (GUIDs need them)


def dds_type_name(typename: str) -> str:
    """'pkg/msg/T' -> 'pkg::msg::dds_::T_' (rmw's mangling)."""
    pkg, sub, name = typename.split("/")
    return f"{pkg}::{sub}::dds_::{name}_"


def dds_topic_name(topic: str) -> str:
    """ROS topic '/a/b' -> DDS topic 'rt/a/b'; names without a leading '/' (rmw's own
    ``ros_discovery_info``) are DDS names already."""
    return "rt" + topic if topic.startswith("/") else topic


def _norm(name: str) -> str:
    return name if "/msg/" in name else name.replace("/", "/msg/")


def _field_type(desc):
    kind, arg = desc[0].name, desc[1]
    if kind == "NAME":
        return dds_type(_norm(arg))
    if kind == "BASE":
        if arg[0] == "string" and arg[1]:
            return t.bounded_str[arg[1]]
        return _BASE[arg[0]]
    inner = _field_type(arg[0])
    if kind == "ARRAY":
        return t.array[inner, arg[1]]
    return t.sequence[inner]


@functools.lru_cache(maxsize=None)
def dds_type(typename: str):
    fields = {name: _field_type(desc) for name, desc in _store().fielddefs[typename][1]}
    cls_name = typename.replace("/", "__")
    return make_idl_struct(cls_name, dds_type_name(typename), fields)


def to_dds(typename: str, data: Mapping[str, Any]):
    """A message dict -> an instance of :func:`dds_type` (missing fields take zero values)."""
    cls = dds_type(typename)
    kwargs = {}
    for name, desc in _store().fielddefs[typename][1]:
        kwargs[name] = _value(desc, data.get(name))
    return cls(**kwargs)


def _value(desc, value):
    kind, arg = desc[0].name, desc[1]
    if kind == "NAME":
        return to_dds(_norm(arg), value or {})
    if kind == "BASE":
        if value is None:
            return "" if arg[0] == "string" else (False if arg[0] == "bool" else 0)
        return value
    inner_kind, inner_arg = arg[0][0].name, arg[0][1]
    if value is None:
        value = [] if kind == "SEQUENCE" else [None] * arg[1]
    if inner_kind == "NAME":
        return [to_dds(_norm(inner_arg), v or {}) for v in value]
    if inner_arg[0] == "string":
        return [str(v) for v in value]
    if inner_arg[0] == "char":  # char[N] (rmw Gid): bytes as signed int8
        return [v - 256 if v > 127 else v for v in value]
    return [0 if v is None else v.item() if isinstance(v, np.generic) else v for v in value]
