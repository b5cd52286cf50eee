"""The standalone runtime: rclpy's API on Cyclone DDS (PyPI), speaking the ROS 2 wire."""
from __future__ import annotations

from . import context as _context


def init(ros_args, domain_id=None):
    return _context.init(ros_args, domain_id)


def _current_context():
    return _context.current()


def ok() -> bool:
    return _context.ok()


def shutdown():
    _context.shutdown()


def make_node(facade, node_name, namespace, **kwargs):
    from .node import Node
    return Node(node_name, context=_current_context(), namespace=namespace, facade=facade, **kwargs)


def executor_class(kind):
    from .executor import MultiThreadedExecutor, SingleThreadedExecutor
    return SingleThreadedExecutor if kind == "single" else MultiThreadedExecutor


_GLOBAL_EXECUTOR = None


def global_executor():
    global _GLOBAL_EXECUTOR
    ctx = _current_context()
    if _GLOBAL_EXECUTOR is None or _GLOBAL_EXECUTOR._context is not ctx:
        from .executor import SingleThreadedExecutor
        _GLOBAL_EXECUTOR = SingleThreadedExecutor(context=ctx)
    return _GLOBAL_EXECUTOR
