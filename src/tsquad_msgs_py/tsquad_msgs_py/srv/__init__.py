"""Service types, as the real rclpy classes or as wire-identical standalone classes.

``from tsquad_msgs_py.srv import SetBool`` gives ``std_srvs.srv.SetBool`` under rclpy, else a
class with ``Request`` / ``Response`` (DDS structs ``pkg::srv::dds_::SetBool_Request_`` ...),
bound like :mod:`tsquad_msgs_py.msg` (to the runtime the messages are bound to).
"""
from __future__ import annotations

import functools
import importlib

from .. import defs

__all__ = [defs.short_name(full) for full in defs.PUBLIC_SERVICES]


@functools.lru_cache(maxsize=None)
def standalone_service_class(full_name: str) -> type:
    """The standalone class of ``pkg/srv/Name``: ``.Request``, ``.Response``, ``_ros_type_name``."""
    from ..idl import message_class
    rq, rs = defs.SERVICES[full_name]
    return type(defs.short_name(full_name), (), {
        "Request": message_class(rq), "Response": message_class(rs), "_ros_type_name": full_name,
        "__module__": "tsquad_msgs_py.srv", "__doc__": f"{full_name} (standalone runtime)"})


def by_type_name(full_name: str):
    """The service class of ``pkg/srv/Name`` for the runtime the messages are bound to."""
    from .. import msg
    if full_name not in defs.SERVICES:
        raise KeyError(f"unknown service type {full_name!r} (known: {', '.join(defs.SERVICES)})")
    if msg.bind() == "rclpy":
        pkg, _, short = full_name.split("/")
        return getattr(importlib.import_module(pkg + ".srv"), short)
    return standalone_service_class(full_name)


def __getattr__(item: str):
    if item.startswith("__"):
        raise AttributeError(item)
    for full in defs.PUBLIC_SERVICES:
        if defs.short_name(full) == item:
            cls = by_type_name(full)
            globals()[item] = cls
            return cls
    raise AttributeError(f"tsquad_msgs_py.srv has no service {item!r} (known: {', '.join(__all__)})")
