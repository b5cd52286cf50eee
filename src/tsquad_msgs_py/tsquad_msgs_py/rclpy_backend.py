"""The rclpy runtime behind :mod:`tsquad_msgs_py.runtime` (used wherever ``import rclpy`` works).

Thin: real rclpy nodes/executors; tsquad QoS profiles and string descriptions are translated.
Not exercised in CI (rclpy cannot be installed there); tests/msgs/test_selection.py runs the
shared API script against it when rclpy is importable.
"""
from __future__ import annotations

import rclpy
import rclpy.executors
from rclpy.node import Node as _RclpyNode
from rcl_interfaces.msg import ParameterDescriptor as _Descriptor

from . import qos as Q


def init(argv, domain_id=None):
    rclpy.init(args=[a for a in argv], domain_id=domain_id)


def ok():
    return rclpy.ok()


def shutdown():
    if rclpy.ok():
        rclpy.shutdown()


def _qos(profile):
    from rclpy import qos as rq
    p = Q.as_profile(profile)
    return rq.QoSProfile(
        depth=p.depth,
        history=rq.HistoryPolicy.KEEP_ALL if p.history == Q.HistoryPolicy.KEEP_ALL else rq.HistoryPolicy.KEEP_LAST,
        reliability=rq.ReliabilityPolicy.BEST_EFFORT if p.reliability == Q.ReliabilityPolicy.BEST_EFFORT
        else rq.ReliabilityPolicy.RELIABLE,
        durability=rq.DurabilityPolicy.TRANSIENT_LOCAL if p.durability == Q.DurabilityPolicy.TRANSIENT_LOCAL
        else rq.DurabilityPolicy.VOLATILE)


class _Node(_RclpyNode):
    def create_publisher(self, msg_type, topic, qos_profile=10, **kw):
        return super().create_publisher(msg_type, topic, _qos(qos_profile), **kw)

    def create_subscription(self, msg_type, topic, callback, qos_profile=10, **kw):
        kw.pop("raw", None)
        return super().create_subscription(msg_type, topic, callback, _qos(qos_profile), **kw)

    def declare_parameter(self, name, value=None, descriptor=None, ignore_override=False):
        if isinstance(descriptor, str):
            descriptor = _Descriptor(description=descriptor)
        if name == "use_sim_time" and self.has_parameter(name):
            return self.get_parameter(name)
        return super().declare_parameter(name, value, descriptor or _Descriptor(), ignore_override)

    def get_node_names_and_namespaces(self):
        return super().get_node_names_and_namespaces()


def make_node(facade, node_name, namespace, **kwargs):
    for k in ("facade",):
        kwargs.pop(k, None)
    return _Node(node_name, namespace=namespace, **kwargs)


class _ExecutorMixin:
    def add_node(self, node):
        return super().add_node(getattr(node, "_impl", node))

    def remove_node(self, node):
        return super().remove_node(getattr(node, "_impl", node))

    def spin_until_future_complete(self, future, timeout_sec=None):
        import time
        deadline = None if timeout_sec is None else time.monotonic() + timeout_sec
        while rclpy.ok() and not future.done():
            left = None if deadline is None else deadline - time.monotonic()
            if left is not None and left <= 0:
                return
            self.spin_once(timeout_sec=left if left is not None else 0.1)


class SingleThreadedExecutor(_ExecutorMixin, rclpy.executors.SingleThreadedExecutor):
    pass


class MultiThreadedExecutor(_ExecutorMixin, rclpy.executors.MultiThreadedExecutor):
    pass


def executor_class(kind):
    return SingleThreadedExecutor if kind == "single" else MultiThreadedExecutor


_GLOBAL = None


def global_executor():
    global _GLOBAL
    if _GLOBAL is None:
        _GLOBAL = SingleThreadedExecutor()
    return _GLOBAL
