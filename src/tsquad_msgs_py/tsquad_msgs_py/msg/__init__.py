"""The messages, as the real rclpy classes or as wire-identical DDS structs.

``from tsquad_msgs_py.msg import Odometry`` gives ``nav_msgs.msg.Odometry`` when
the selected runtime is rclpy, else the standalone struct with the same field
names, defaults and constants.  The choice is made at first import from
``--runtime`` / ``$TSQUAD_RUNTIME`` (see :mod:`tsquad_msgs_py.select`).
"""
from __future__ import annotations

import importlib

from .. import defs
from .. import select as _select

#: "rclpy" or "standalone": which classes this module exports.
RUNTIME = _select.resolve()

__all__ = []


def _load():
    g = globals()
    for full in defs.PUBLIC:
        short = defs.short_name(full)
        if RUNTIME == "rclpy":
            pkg = full.split("/")[0]
            cls = getattr(importlib.import_module(pkg + ".msg"), short)
        else:
            from ..idl import message_class
            cls = message_class(full)
        g[short] = cls
        __all__.append(short)


_load()


def by_type_name(full_name: str):
    """Class for ``pkg/msg/Type`` (standalone structs for internal rmw_dds_common types)."""
    short = defs.short_name(full_name)
    if full_name in defs.PUBLIC:
        return globals()[short]
    from ..idl import message_class
    return message_class(full_name)
