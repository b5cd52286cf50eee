"""REP-2011 type descriptions and RIHS01 type hashes, computed from :mod:`defs`.

The hash is ``RIHS01_`` + sha256 of the JSON of the *full* type description
(``type_description`` + the ``referenced_type_descriptions`` sorted by name,
``default_value`` left out), serialized with ``separators=(', ', ': ')`` and
no sorting, exactly as rosidl_generator_type_description does.  Field type ids
are those of type_description_interfaces/msg/FieldType.msg.
"""
from __future__ import annotations

import functools
import hashlib
import json

from . import defs
from .fieldtype import parse

# type_description_interfaces/msg/FieldType.msg
_BASE_IDS = {
    "nested": 1, "int8": 2, "uint8": 3, "int16": 4, "uint16": 5, "int32": 6, "uint32": 7,
    "int64": 8, "uint64": 9, "float": 10, "double": 11, "long double": 12, "char": 13,
    "wchar": 14, "boolean": 15, "octet": 16, "string": 17, "wstring": 18,
    "fixed_string": 19, "fixed_wstring": 20, "bounded_string": 21, "bounded_wstring": 22,
}
_CONTAINER_OFFSET = {"": 0, "array": 48, "bounded_sequence": 96, "sequence": 144}


def field_type_id(type_str: str) -> int:
    ft = parse(type_str)
    if ft.is_nested:
        base = "nested"
    elif ft.is_string:
        base = "bounded_string" if ft.string_capacity else "string"
    else:
        from .fieldtype import PRIMITIVES
        base = PRIMITIVES[ft.base]
    return _BASE_IDS[base] + _CONTAINER_OFFSET[ft.container]


def _field_description(name: str, type_str: str) -> dict:
    ft = parse(type_str)
    return {
        "name": name,
        "type": {
            "type_id": field_type_id(type_str),
            # array size or sequence bound (rosidl: ParameterDescriptor's FloatingPointRange[<=1]
            # has capacity 1); unbounded sequences 0
            "capacity": ft.size if ft.container in ("array", "bounded_sequence") else 0,
            "string_capacity": ft.string_capacity,
            "nested_type_name": ft.base if ft.is_nested else "",
        },
    }


def individual_description(type_name: str) -> dict:
    return {
        "type_name": type_name,
        "fields": [_field_description(f[0], f[1]) for f in defs.MESSAGES[type_name]],
    }


def referenced_types(type_name: str) -> list[str]:
    seen: set[str] = set()
    queue = [parse(f[1]).base for f in defs.MESSAGES[type_name] if parse(f[1]).is_nested]
    while queue:
        name = queue.pop()
        if name not in seen:
            seen.add(name)
            queue.extend(parse(f[1]).base for f in defs.MESSAGES[name] if parse(f[1]).is_nested)
    return sorted(seen)


def type_description(type_name: str) -> dict:
    """The full TypeDescription (without default values) of a message, as a dict."""
    return {
        "type_description": individual_description(type_name),
        "referenced_type_descriptions": [individual_description(n) for n in referenced_types(type_name)],
    }


@functools.lru_cache(maxsize=None)
def type_hash(type_name: str) -> str:
    """``RIHS01_<64 hex>`` for a message in :data:`defs.MESSAGES`, e.g. ``std_msgs/msg/String``."""
    text = json.dumps(
        type_description(type_name), skipkeys=False, ensure_ascii=True, check_circular=True,
        allow_nan=False, indent=None, separators=(", ", ": "), sort_keys=False,
    )
    return "RIHS01_" + hashlib.sha256(text.encode("utf-8")).hexdigest()


def user_data(type_name: str) -> bytes:
    """The endpoint USER_DATA rmw_cyclonedds_cpp writes: ``typehash=RIHS01_...;``."""
    return f"typehash={type_hash(type_name)};".encode("ascii")
