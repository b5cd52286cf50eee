"""Parsing of the ROS field type strings used in :mod:`tsquad_msgs_py.defs`."""
from __future__ import annotations

import re
from dataclasses import dataclass

#: ROS .msg primitive -> the IDL type rosidl maps it to (REP-2011 hashes use the IDL name).
PRIMITIVES = {
    "bool": "boolean", "byte": "octet", "char": "uint8",
    "int8": "int8", "uint8": "uint8", "int16": "int16", "uint16": "uint16",
    "int32": "int32", "uint32": "uint32", "int64": "int64", "uint64": "uint64",
    "float32": "float", "float64": "double",
}

_RE = re.compile(r"^(?P<base>[A-Za-z0-9_/]+?)(?:<=(?P<slen>\d+))?(?:\[(?P<bound><=)?(?P<size>\d*)\])?$")


@dataclass(frozen=True)
class FieldType:
    base: str                 # primitive name, "string", or nested full type name
    string_capacity: int = 0  # for string<=N
    container: str = ""       # "", "array", "sequence", "bounded_sequence"
    size: int = 0             # array size or sequence bound

    @property
    def is_nested(self) -> bool:
        return "/" in self.base

    @property
    def is_string(self) -> bool:
        return self.base == "string"


def parse(type_str: str) -> FieldType:
    m = _RE.match(type_str)
    if not m:
        raise ValueError(f"bad field type {type_str!r}")
    base = m.group("base")
    if "/" not in base and base != "string" and base not in PRIMITIVES:
        raise ValueError(f"unknown primitive type {base!r} in {type_str!r}")
    slen = int(m.group("slen") or 0)
    if m.group("size") is None:
        return FieldType(base, slen)
    if m.group("bound"):
        return FieldType(base, slen, "bounded_sequence", int(m.group("size")))
    if m.group("size") == "":
        return FieldType(base, slen, "sequence", 0)
    return FieldType(base, slen, "array", int(m.group("size")))
