"""Wire-identical Cyclone DDS structs for the messages of :mod:`defs` (standalone runtime).

Each class is a dataclass ``IdlStruct`` named ``pkg::msg::dds_::Type_``; its XCDR1
layout is what rmw_cyclonedds_cpp sends for the ROS 2 message.  Fields have
rclpy's names and defaults (0, '', [], nested default messages, Quaternion w=1).
"""
from __future__ import annotations

import dataclasses
import functools

from cyclonedds.idl import IdlMeta, IdlStruct
from cyclonedds.idl import types as t

from . import defs
from .fieldtype import FieldType, parse

_PRIM = {
    "bool": bool, "byte": t.uint8, "char": t.uint8, "int8": t.int8, "uint8": t.uint8,
    "int16": t.int16, "uint16": t.uint16, "int32": t.int32, "uint32": t.uint32,
    "int64": t.int64, "uint64": t.uint64, "float32": t.float32, "float64": t.float64,
}
_ZERO = {"bool": False, "float32": 0.0, "float64": 0.0}


def _scalar_annotation(ft: FieldType):
    if ft.is_nested:
        return message_class(ft.base)
    if ft.is_string:
        return t.bounded_str[ft.string_capacity] if ft.string_capacity else str
    return _PRIM[ft.base]


def _scalar_default(ft: FieldType):
    if ft.is_nested:
        return message_class(ft.base)
    if ft.is_string:
        return lambda: ""
    zero = _ZERO.get(ft.base, 0)
    return lambda: zero


def _field(type_str: str, default=dataclasses.MISSING):
    ft = parse(type_str)
    ann = _scalar_annotation(ft)
    if ft.container == "array":
        make = _scalar_default(ft)
        return t.array[ann, ft.size], dataclasses.field(default_factory=lambda: [make() for _ in range(ft.size)])
    if ft.container == "sequence":
        return t.sequence[ann], dataclasses.field(default_factory=list)
    if ft.container == "bounded_sequence":
        return t.sequence[ann, ft.size], dataclasses.field(default_factory=list)
    if default is not dataclasses.MISSING:
        return ann, dataclasses.field(default=default)
    if ft.is_nested:
        return ann, dataclasses.field(default_factory=ann)
    return ann, dataclasses.field(default=_scalar_default(ft)())


@functools.lru_cache(maxsize=None)
def message_class(full_name: str) -> type:
    """The IdlStruct class of ``pkg/msg/Type``."""
    fields = defs.MESSAGES[full_name]
    name = defs.short_name(full_name)
    bases = (IdlStruct,)
    ns = IdlMeta.__prepare__(name, bases, typename=defs.dds_type_name(full_name))
    for f in fields:
        ann, value = _field(*f[1:3]) if len(f) == 3 else _field(f[1])
        ns["__annotations__"][f[0]] = ann
        ns[f[0]] = value
    ns["__module__"] = "tsquad_msgs_py.msg"
    ns["__qualname__"] = name
    for cname, cval in defs.CONSTANTS.get(full_name, {}).items():
        ns[cname] = cval
    cls = IdlMeta(name, bases, ns, typename=defs.dds_type_name(full_name))
    cls = dataclasses.dataclass(cls)
    _install_codec(cls, full_name)
    cls._ros_type_name = full_name
    cls._slot_types = [f[1] for f in fields]
    return cls


def ros_type_name(msg_or_class) -> str:
    cls = msg_or_class if isinstance(msg_or_class, type) else type(msg_or_class)
    name = getattr(cls, "_ros_type_name", None)
    if name is None:
        raise TypeError(f"{cls!r} is not a tsquad standalone message class")
    return name


def _install_codec(cls, full_name):
    """Replace the generic serializer by the generated XCDR1 codec (same bytes, ~10x faster)."""
    from . import codec
    generic_ser = IdlStruct.serialize
    generic_de = IdlStruct.deserialize.__func__
    state = {}

    def serialize(self, buffer=None, endianness=None, use_version_2=None):
        if use_version_2 or endianness is not None or buffer is not None:
            return generic_ser(self, buffer=buffer, endianness=endianness, use_version_2=use_version_2)
        ser = state.get("ser")
        if ser is None:
            ser = state["ser"] = codec.serializer(full_name, message_class)
        try:
            return bytes(ser(self, bytearray(codec.HEADER_LE)))
        except (AttributeError, TypeError, ValueError, OverflowError, UnicodeError) as exc:
            raise TypeError(f"cannot serialize {full_name}: {exc}") from exc
        except Exception as exc:  # struct.error: find the offending field for the message
            raise TypeError(f"cannot serialize {full_name}: {_explain(self) or exc}") from exc

    def deserialize(klass, data, has_header=True, use_version_2=None):
        """A whole XCDR1 sample -> message; raises codec.DecodeError (only) if it is malformed."""
        if has_header and use_version_2 is None:
            de = state.get("de")
            if de is None:
                de = state["de"] = codec.decoder(full_name, message_class)
            return de(data)
        return generic_de(klass, data, has_header=has_header, use_version_2=use_version_2)

    cls.serialize = serialize
    cls.deserialize = classmethod(deserialize)
    cls.generic_serialize = generic_ser
    cls.generic_deserialize = classmethod(generic_de)


def _explain(msg, path="") -> str:
    """Human-readable reason a message does not serialize (wrong array length, bad type)."""
    name = getattr(type(msg), "_ros_type_name", None)
    if name is None:
        return ""
    for f in defs.MESSAGES[name]:
        ft, v = parse(f[1]), getattr(msg, f[0], None)
        where = f"{path}{f[0]}"
        if ft.container == "array" and (not hasattr(v, "__len__") or len(v) != ft.size):
            return f"field '{where}' needs {ft.size} elements, got {len(v) if hasattr(v, '__len__') else v!r}"
        if ft.container == "" and ft.is_nested:
            r = _explain(v, where + ".")
            if r:
                return r
        elif ft.container == "" and not ft.is_string and not isinstance(v, (int, float, bool)):
            return f"field '{where}' needs a number, got {v!r}"
    return ""
