"""The rclpy-shaped facade every tsquad node uses; runs on rclpy or on the standalone runtime.

    from tsquad_msgs_py import runtime as rt
    class DynamicsNode(rt.Node):
        def __init__(self):
            super().__init__("dynamics")
            self.declare_parameter("rate_hz", 1000.0, "physics rate")
    def main(args=None):
        rt.init(args=args)      # --ros-args ...; runtime from --runtime / $TSQUAD_RUNTIME / auto
        node = DynamicsNode(); rt.spin(node); rt.shutdown()

Names follow rclpy: ``init shutdown ok spin spin_once spin_until_future_complete``,
``Node``, ``SingleThreadedExecutor``, ``MultiThreadedExecutor``, ``Future``,
``QoSProfile ReliabilityPolicy DurabilityPolicy HistoryPolicy qos_profile_sensor_data``,
``Parameter ParameterDescriptor``, ``Time Duration Clock ClockType``.
"""
from __future__ import annotations

import sys

from . import rosargs as _rosargs
from . import select as _select
from .clock import Clock, ClockType, Duration, Time  # noqa: F401
from .future import Future  # noqa: F401

# issue 14: the full rcl_interfaces descriptor (ranges), SetParametersResult for on-set callbacks
from .param_ext import (  # noqa: F401,E402
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
    SetParametersResult,
)
from .params import (  # noqa: F401
    Parameter,
    ParameterAlreadyDeclaredError,
    ParameterError,
    ParameterNotDeclaredError,
    ParameterType,
    ParameterTypeError,
)
from .qos import (  # noqa: F401
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
    qos_profile_clock,
    qos_profile_default,
    qos_profile_latched,
    qos_profile_parameters,
    qos_profile_sensor_data,
    qos_profile_system_default,
)
from .rosargs import RosArgsError, remove_ros_args  # noqa: F401

_backend = None     # module: tsquad_msgs_py.standalone or tsquad_msgs_py.rclpy_backend
_runtime_name = None


def init(args=None, *, context=None, domain_id=None, runtime: str | None = None) -> None:
    """Parse ``--ros-args`` from ``args`` (default ``sys.argv``) and start the runtime.

    ``runtime``: ``auto``/``rclpy``/``standalone``; default from ``--runtime`` in
    ``args``, then ``$TSQUAD_RUNTIME``, then ``auto``."""
    global _backend, _runtime_name
    argv = list(sys.argv if args is None else args)
    ros_args, _rest = _rosargs.parse(argv)
    if ros_args.unknown:
        raise RosArgsError(f"unknown ROS arguments: {' '.join(ros_args.unknown)}")
    name = _select.resolve(runtime or ros_args.runtime)
    from . import msg as _msg
    bound = _msg.bind(name)
    if bound != name:
        raise RuntimeError(
            f"tsquad_msgs_py.msg is bound to the {bound!r} runtime but init() selected {name!r}; "
            f"set {_select.ENV_VAR}={name} in the environment before starting the process")
    if name == "standalone":
        from . import standalone as backend
        backend.init(ros_args, domain_id)
    else:
        from . import rclpy_backend as backend
        backend.init(argv, domain_id)
    _backend, _runtime_name = backend, name


def _need():
    if _backend is None:
        raise RuntimeError("call tsquad_msgs_py.runtime.init() first")
    return _backend


def get_runtime_name() -> str:
    """``'rclpy'`` or ``'standalone'`` once initialized; before init, what init() would pick."""
    return _runtime_name or _select.resolve()


def ok() -> bool:
    return _backend is not None and _backend.ok()


def shutdown() -> None:
    global _backend, _runtime_name
    if _backend is not None:
        _backend.shutdown()
    _backend, _runtime_name = None, None


def try_shutdown() -> None:
    shutdown()


class Node:
    """rclpy.node.Node with tsquad's conveniences; the runtime is chosen at init().

    ``declare_parameter(name, default, description)`` also accepts a plain string
    description as third argument (or an rclpy ParameterDescriptor)."""

    def __init__(self, node_name: str, *, namespace: str | None = None, **kwargs):
        self._impl = _need().make_node(self, node_name, namespace, **kwargs)

    # everything else is forwarded
    def __getattr__(self, item):
        if item == "_impl":
            raise AttributeError(item)
        return getattr(self._impl, item)

    def create_publisher(self, msg_type, topic, qos_profile=10, **kw):
        return self._impl.create_publisher(msg_type, topic, qos_profile, **kw)

    def create_subscription(self, msg_type, topic, callback, qos_profile=10, **kw):
        return self._impl.create_subscription(msg_type, topic, callback, qos_profile, **kw)

    def create_timer(self, timer_period_sec, callback, callback_group=None, clock=None, **kw):
        return self._impl.create_timer(timer_period_sec, callback, callback_group, clock, **kw)

    def create_wall_timer(self, timer_period_sec, callback):
        """A timer on the steady clock, which runs while a sim-time clock is held."""
        return self._impl.create_wall_timer(timer_period_sec, callback)

    def declare_parameter(self, name, value=None, descriptor=None, ignore_override=False):
        return self._impl.declare_parameter(name, value, descriptor, ignore_override)

    def get_parameter(self, name):
        return self._impl.get_parameter(name)

    def get_logger(self):
        return self._impl.get_logger()

    def get_clock(self):
        return self._impl.get_clock()

    def get_name(self):
        return self._impl.get_name()

    def get_namespace(self):
        return self._impl.get_namespace()

    def get_fully_qualified_name(self):
        return self._impl.get_fully_qualified_name()

    def destroy_node(self):
        return self._impl.destroy_node()

    def add_on_set_parameters_callback(self, callback):
        """``callback(list of Parameter) -> rt.SetParametersResult``; runs before a set (from
        ``set_parameters`` or the ``~/set_parameters`` services, e.g. ``ros2 param set``) is applied,
        and refuses it with ``successful=False`` and a ``reason``."""
        return self._impl.add_on_set_parameters_callback(callback)

    def add_post_set_parameters_callback(self, callback):
        """``callback(list of Parameter)`` once a set has been applied (rclpy's post-set callback):
        where a node acts on a change its on-set callback accepted."""
        return self._impl.add_post_set_parameters_callback(callback)

    def parameter_sources(self) -> list:
        """The ``--params-file`` / ``-p`` sources of this node's arguments, in order (``rosargs``)."""
        return self._impl.parameter_sources()

    def create_service(self, srv_type, srv_name, callback, **kw):
        return self._impl.create_service(srv_type, srv_name, callback, **kw)

    def create_client(self, srv_type, srv_name, **kw):
        return self._impl.create_client(srv_type, srv_name, **kw)


def _executor_class(kind):
    b = _need()
    return b.executor_class(kind)


def SingleThreadedExecutor(**kw):  # noqa: N802 - rclpy's name
    return _executor_class("single")(**kw)


def MultiThreadedExecutor(num_threads=None, **kw):  # noqa: N802
    return _executor_class("multi")(num_threads=num_threads, **kw)


def get_global_executor():
    return _need().global_executor()


def spin(node, executor=None) -> None:
    ex = executor or get_global_executor()
    ex.add_node(node)
    try:
        ex.spin()
    finally:
        ex.remove_node(node)


def spin_once(node, *, executor=None, timeout_sec: float | None = None) -> None:
    ex = executor or get_global_executor()
    ex.add_node(node)
    try:
        ex.spin_once(timeout_sec=timeout_sec)
    finally:
        ex.remove_node(node)


def spin_until_future_complete(node, future, executor=None, timeout_sec: float | None = None) -> None:
    ex = executor or get_global_executor()
    ex.add_node(node)
    try:
        ex.spin_until_future_complete(future, timeout_sec=timeout_sec)
    finally:
        ex.remove_node(node)


def spin_nodes(nodes, executor=None) -> None:
    """Composition: spin several nodes of this process on one executor."""
    ex = executor or SingleThreadedExecutor()
    for n in nodes:
        ex.add_node(n)
    ex.spin()
