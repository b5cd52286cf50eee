"""The standalone runtime: rclpy's API on Cyclone DDS (PyPI), speaking the ROS 2 wire."""
from __future__ import annotations

_CONTEXT = None


def init(ros_args, domain_id=None):
    global _CONTEXT
    from .context import Context
    if _CONTEXT is not None and _CONTEXT.ok():
        raise RuntimeError("rt.init() called twice without rt.shutdown()")
    _CONTEXT = Context(ros_args, domain_id)
    return _CONTEXT


def _current_context():
    if _CONTEXT is None or not _CONTEXT.ok():
        raise RuntimeError("the standalone runtime is not initialized: call rt.init() first")
    return _CONTEXT


def ok() -> bool:
    return _CONTEXT is not None and _CONTEXT.ok()


def shutdown():
    global _CONTEXT
    ctx, _CONTEXT = _CONTEXT, None
    if ctx is not None:
        ctx.shutdown()
        part, ctx.participant = ctx.participant, None
        _delete_participant(part)


def _delete_participant(participant) -> None:
    """Delete the DDS participant now, with every entity under it (and Cyclone's threads, when it is
    the last one), as rclpy's shutdown does: the Python objects that still refer to it (topics, the
    graph announcer, a destroyed node kept by its owner) would otherwise keep it — and its sockets
    and timed events — alive until the process exits."""
    if participant is None:
        return
    from cyclonedds.core import Entity
    ref = participant._ref
    for r, e in _entities_snapshot(Entity):       # forget the children: their handles die with it
        if r != ref and e._get_participant(r) == ref:
            Entity._entities.pop(r, None)
    if Entity._entities.pop(ref, None) is not None:
        participant._delete(ref)


def _entities_snapshot(Entity) -> list:
    """cyclonedds-python's registry of live entities (a WeakValueDictionary), copied with the cyclic
    garbage collector held off: a collection during the copy finalises unreachable entities, whose
    ``__del__`` removes them from the registry, and the copy then fails ("dictionary changed size
    during iteration"; seen at shutdown after a test whose nodes were left to the collector)."""
    import gc
    was = gc.isenabled()
    gc.disable()
    try:
        return list(Entity._entities.items())
    finally:
        if was:
            gc.enable()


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
