"""The messages, as the real rclpy classes or as wire-identical DDS structs.

``from tsquad_msgs_py import msg as M; M.Odometry`` gives ``nav_msgs.msg.Odometry`` when
the selected runtime is rclpy, else the standalone struct with the same field names,
defaults and constants. Importing this module binds nothing: the classes are bound to a
runtime at the first attribute access (PEP 562), or by ``runtime.init()`` through
:func:`bind`, from ``--runtime`` / ``$TSQUAD_RUNTIME`` (see :mod:`tsquad_msgs_py.select`).
So a node module can import it at module level and stay free of side effects; once bound,
a process keeps one runtime.
"""
from __future__ import annotations

import importlib

from .. import defs
from .. import select as _select

__all__ = [defs.short_name(full) for full in defs.PUBLIC]
_bound: str | None = None


def bind(runtime: str | None = None) -> str:
    """Bind the classes to ``runtime`` (default: what ``select.resolve()`` picks) unless already
    bound; returns the runtime the module is bound to (which may differ from the one asked)."""
    global _bound
    if _bound is None:
        name = runtime or _select.resolve()
        g = globals()
        for full in defs.PUBLIC:
            short = defs.short_name(full)
            if name == "rclpy":
                cls = getattr(importlib.import_module(full.split("/")[0] + ".msg"), short)
            else:
                from ..idl import message_class
                cls = message_class(full)
            g[short] = cls
        g["RUNTIME"] = name
        _bound = name
    return _bound


def is_bound() -> bool:
    return _bound is not None


def __getattr__(item: str):
    if item.startswith("__"):
        raise AttributeError(item)
    if item != "RUNTIME" and item not in __all__:
        raise AttributeError(f"tsquad_msgs_py.msg has no message {item!r} (known: {', '.join(__all__)})")
    bind()
    return globals()[item]


def __dir__():
    return sorted(list(globals()) + __all__ + ["RUNTIME"])


def by_type_name(full_name: str):
    """Class for ``pkg/msg/Type`` (standalone structs for internal rmw_dds_common types)."""
    short = defs.short_name(full_name)
    if full_name in defs.PUBLIC:
        bind()
        return globals()[short]
    from ..idl import message_class
    return message_class(full_name)
