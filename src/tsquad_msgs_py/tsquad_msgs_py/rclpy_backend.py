"""The rclpy runtime behind :mod:`tsquad_msgs_py.runtime` (used wherever ``import rclpy`` works).

Thin: real rclpy nodes/executors; tsquad QoS profiles and string descriptions are translated.
rclpy cannot be installed from the registries; CI exercises this module when a ROS 2 Jazzy build
lies beside the clone (``.ci/ros2_stage.sh``): tests/msgs and tests/graph then run against it
(``TSQUAD_TEST_RUNTIME=rclpy``) and the cross-runtime tests use it as the peer.
"""
from __future__ import annotations

import os
import threading

import rclpy
import rclpy.executors
from rcl_interfaces.msg import ParameterDescriptor as _Descriptor
from rclpy.executors import ConditionReachedException, ShutdownException, TimeoutException
from rclpy.impl import rcutils_logger as _rcutils_logger
from rclpy.node import Node as _RclpyNode
from rclpy.parameter import Parameter

from . import params as P
from . import qos as Q
from . import rosargs as _rosargs
from .interrupts import c_call

_ROS_ARGS = _rosargs.RosArgs()   # the process' parsed --ros-args (for parameter error messages)


def init(argv, domain_id=None):
    # same default as the standalone runtime: DDS stays on this machine unless CYCLONEDDS_URI
    # says otherwise (only read by rmw_cyclonedds_cpp; harmless for other RMWs)
    from .standalone.config import ensure_cyclonedds_uri
    ensure_cyclonedds_uri()
    global _ROS_ARGS
    _ROS_ARGS = _rosargs.parse(list(argv))[0]
    rclpy.init(args=[a for a in argv], domain_id=domain_id)


def ok():
    return rclpy.ok()


def shutdown():
    global _GLOBAL
    if _GLOBAL is not None:     # bound to this context; a later init() gets a fresh one
        _GLOBAL.shutdown()
        _GLOBAL = None
    if rclpy.ok():
        rclpy.shutdown()


def _qos(profile):
    """tsquad QoSProfile / int depth -> rclpy QoSProfile; rclpy profiles pass through unchanged
    (rclpy's own Node.__init__ creates /parameter_events etc. with them)."""
    from rclpy import qos as rq
    if isinstance(profile, rq.QoSProfile):
        return profile
    p = Q.as_profile(profile)
    return rq.QoSProfile(
        depth=p.depth,
        history=rq.HistoryPolicy(int(p.history)),
        reliability=rq.ReliabilityPolicy(int(p.reliability)),
        durability=rq.DurabilityPolicy(int(p.durability)))


def _wait(count_fn, count, timeout_sec):
    import time
    deadline = time.monotonic() + timeout_sec
    while count_fn() < count:
        if time.monotonic() >= deadline:
            return False
        time.sleep(0.01)
    return True


def _check_type(msg_type):
    # rclpy raises AttributeError deep inside for a non-message class; the standalone runtime a TypeError
    if not hasattr(msg_type, "_TYPE_SUPPORT") and not hasattr(msg_type, "__import_type_support__"):
        raise TypeError(f"{msg_type!r} is not a ROS 2 message class (import messages from tsquad_msgs_py.msg)")


class _Logger(_rcutils_logger.RcutilsLogger):
    """rclpy's logger, but one call site may log at several severities.

    rclpy keeps one filter context per call site and raises ``ValueError: Logger severity cannot
    be changed between calls`` when the same line logs at another level, e.g.
    ``getattr(logger, level)(text)`` (graph_common's rate-limited warner) or any logger wrapper;
    the standalone runtime has no such rule. Here the contexts are kept per severity, so the
    ``once``/``throttle_duration_sec``/``skip_first`` filters still work per call site and level."""

    def __init__(self, name=""):
        super().__init__(name)
        self._by_severity = {}
        self._lock = threading.Lock()

    def log(self, message, severity, **kwargs):
        sev = _rcutils_logger.LoggingSeverity(severity)
        with self._lock:
            self.contexts = self._by_severity.setdefault(sev, {})
            return super().log(message, sev, **kwargs)

    def get_child(self, name):
        if not name:
            raise ValueError("Child logger name must not be empty.")
        child = _Logger(f"{self.name}.{name}" if self.name else name)
        # as rclpy's get_child: register the sub-logger so its records also reach the node's /rosout
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
        if self.name and _rclpy.rclpy_logging_rosout_add_sublogger(self.name, name):
            child.logger_sublogger_namepair = (self.name, name)
        return child


# the caller of a log call is the first frame outside rclpy's logging files: skip this file too
_rcutils_logger._internal_callers.append(os.path.realpath(__file__))


class _NotDeclared(P.ParameterNotDeclaredError,
                   __import__("rclpy.exceptions").exceptions.ParameterNotDeclaredException):
    def __init__(self, message):
        P.ParameterNotDeclaredError.__init__(self, message)


class _Node(_RclpyNode):
    def __init__(self, node_name, **kwargs):
        super().__init__(node_name, **kwargs)
        self._logger = _Logger(self._logger.name)
        # what rcl applies to this node's parameters: the process' --ros-args, then its own cli_args
        local = _rosargs.parse(list(kwargs.get("cli_args") or []))[0].param_sources
        self._param_sources = (list(_ROS_ARGS.param_sources) if kwargs.get("use_global_arguments", True)
                               else []) + local

    def parameter_sources(self):
        """tsquad (as the standalone runtime): the ``--params-file`` / ``-p`` sources of this node."""
        return list(self._param_sources)

    def create_wall_timer(self, timer_period_sec, callback):
        """A timer on the steady clock: it runs while a sim-time clock is held (rclcpp's create_wall_timer)."""
        from rclpy.clock import Clock, ClockType
        return self.create_timer(timer_period_sec, callback, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def create_publisher(self, msg_type, topic, qos_profile=10, **kw):
        _check_type(msg_type)
        pub = super().create_publisher(msg_type, topic, _qos(qos_profile), **kw)
        # tsquad extension of the standalone runtime (polling here)
        pub.wait_for_subscribers = lambda count=1, timeout_sec=5.0: _wait(
            pub.get_subscription_count, count, timeout_sec)
        return pub

    def create_subscription(self, msg_type, topic, callback, qos_profile=10, **kw):
        _check_type(msg_type)
        sub = super().create_subscription(msg_type, topic, callback, _qos(qos_profile), **kw)
        sub.wait_for_publishers = lambda count=1, timeout_sec=5.0: _wait(
            lambda: self.count_publishers(sub.topic_name), count, timeout_sec)
        return sub

    def create_service(self, srv_type, srv_name, callback, *, qos_profile=None, **kw):
        if qos_profile is None:
            return super().create_service(srv_type, srv_name, callback, **kw)
        return super().create_service(srv_type, srv_name, callback, qos_profile=_qos(qos_profile), **kw)

    def create_client(self, srv_type, srv_name, *, qos_profile=None, **kw):
        if qos_profile is None:
            return super().create_client(srv_type, srv_name, **kw)
        return super().create_client(srv_type, srv_name, qos_profile=_qos(qos_profile), **kw)

    def declare_parameter(self, name, value=None, descriptor=None, ignore_override=False):
        from rclpy import exceptions as rx
        if isinstance(descriptor, str):
            descriptor = _Descriptor(description=descriptor)
        elif isinstance(descriptor, P.ParameterDescriptor):
            descriptor = _descriptor_msg(descriptor)
        if name == "use_sim_time" and self.has_parameter(name):
            return self.get_parameter(name)
        # as the standalone runtime: an integer override (-p rate_hz:=400) of a double parameter
        # is taken as a double (rclpy alone raises InvalidParameterTypeException)
        over = self._parameter_overrides.get(name)
        if (not ignore_override and over is not None and isinstance(value, float)
                and over.type_ == Parameter.Type.INTEGER):
            self._parameter_overrides[name] = Parameter(name, Parameter.Type.DOUBLE, float(over.value))
        try:
            return super().declare_parameter(name, value, descriptor or _Descriptor(), ignore_override)
        except rx.ParameterAlreadyDeclaredException as exc:
            raise P.ParameterAlreadyDeclaredError(str(exc)) from None
        except rx.InvalidParameterTypeException as exc:
            origin = P.overrides_for(self.get_fully_qualified_name(), self.get_name(),
                                     _ROS_ARGS.param_sources).get(name, (None, ""))[1]
            raise P.ParameterTypeError(f"parameter '{name}': {exc}" + (f" (from {origin})" if origin else "")) \
                from None
        except rx.InvalidParameterValueException as exc:   # e.g. an override outside the descriptor's range
            origin = P.overrides_for(self.get_fully_qualified_name(), self.get_name(),
                                     _ROS_ARGS.param_sources).get(name, (None, ""))[1]
            raise P.ParameterError(f"parameter '{name}' of node '{self.get_fully_qualified_name()}': {exc}"
                                   + (f" (from {origin})" if origin else "")) from None

    def get_parameter(self, name):
        from rclpy import exceptions as rx
        try:
            return super().get_parameter(name)
        except rx.ParameterNotDeclaredException:
            # also an rclpy ParameterNotDeclaredException: rclpy's own ParameterService (get_parameters)
            # catches that one and answers "not set"; tsquad's class alone crashed the service
            raise _NotDeclared(
                f"parameter '{name}' of node '{self.get_fully_qualified_name()}' is not declared") from None

    def set_parameters(self, parameter_list):
        """Accepts tsquad or rclpy Parameters; a wrong type raises ParameterTypeError (as standalone)."""
        from rclpy import exceptions as rx
        params = [Parameter(p.name, Parameter.Type(int(p.type_)), p.value) if isinstance(p, P.Parameter) else p
                  for p in parameter_list]
        try:
            results = super().set_parameters(params)
        except rx.ParameterNotDeclaredException as exc:
            raise P.ParameterNotDeclaredError(str(exc)) from None
        for p, r in zip(params, results):
            if not r.successful and r.reason.startswith("Wrong parameter type"):
                raise P.ParameterTypeError(f"parameter '{p.name}': {r.reason}")
        return results

    def get_node_names_and_namespaces(self):
        return super().get_node_names_and_namespaces()

    def add_on_set_parameters_callback(self, callback):
        """As rclpy's, but the callback may return tsquad's ``rt.SetParametersResult`` (or None for
        success): rclpy puts the result into its service reply, which needs the rcl_interfaces message."""
        from rcl_interfaces.msg import SetParametersResult

        def wrapped(params):
            res = callback(params)
            if res is None:
                return SetParametersResult(successful=True)
            if isinstance(res, SetParametersResult):
                return res
            return SetParametersResult(successful=bool(res.successful), reason=str(getattr(res, "reason", "") or ""))
        wrapped.__wrapped__ = callback
        return super().add_on_set_parameters_callback(wrapped)


def _descriptor_msg(d):
    """tsquad's ParameterDescriptor (short or full, ``param_ext``) -> rcl_interfaces message."""
    from rcl_interfaces.msg import FloatingPointRange, IntegerRange
    return _Descriptor(
        description=d.description, read_only=d.read_only, dynamic_typing=d.dynamic_typing,
        additional_constraints=getattr(d, "additional_constraints", "") or "",
        floating_point_range=[FloatingPointRange(from_value=float(r.from_value), to_value=float(r.to_value),
                                                 step=float(r.step))
                             for r in getattr(d, "floating_point_range", [])[:1]],
        integer_range=[IntegerRange(from_value=int(r.from_value), to_value=int(r.to_value), step=int(r.step))
                       for r in getattr(d, "integer_range", [])[:1]])


def make_node(facade, node_name, namespace, **kwargs):
    for k in ("facade",):
        kwargs.pop(k, None)
    return _Node(node_name, namespace=namespace, **kwargs)


class _ExecutorMixin:
    # A stop signal's KeyboardInterrupt must not come out of rclpy's executor machinery at an
    # arbitrary bytecode. Seen: raised inside the message __init__ that take_message calls from C++,
    # it came out as pybind11's "RuntimeError: Unable to convert call argument to Python object" (the
    # node exited 1 with a traceback); raised inside Task.__init__, it left a half-built Task whose
    # __del__ printed "AttributeError: 'Task' object has no attribute '_exception'" (a CI failure of
    # the rclpy fuzz run). So rclpy's spin_once runs in a stop-signal section
    # (tsquad_msgs_py.interrupts): the interrupt comes when it returns, between callbacks.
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
    #: wall-time bound of one spin_once's drain (so a flood cannot hold the caller's loop forever)
    DRAIN_MAX_S = 0.5

    def spin_once(self, timeout_sec=None):
        """Wait up to ``timeout_sec``, then run every callback that is ready (the standalone
        runtime's spin_once). rclpy's runs one callback per call: a loop that polls spin_once
        between other work (the launcher's) falls behind a busy graph, and a reliable KEEP_LAST
        reader then overwrites samples it has not taken (the recording lost half the odometry)."""
        import time
        c_call(super().spin_once, timeout_sec)
        deadline = time.monotonic() + self.DRAIN_MAX_S
        while time.monotonic() < deadline and self._context.ok():
            if not c_call(self._run_one_ready):
                return

    def _run_one_ready(self) -> bool:
        """One ready callback, if any (False: none is ready)."""
        try:
            handler, _entity, _node = self.wait_for_ready_callbacks(0.0, None, _never)
        except (TimeoutException, ShutdownException, ConditionReachedException):
            return False
        handler()
        if handler.exception() is not None:
            raise handler.exception()
        handler.result()
        return True


def _never():
    return False


class MultiThreadedExecutor(_ExecutorMixin, rclpy.executors.MultiThreadedExecutor):
    def spin_once(self, timeout_sec=None):
        """rclpy's, in a stop-signal section (see _ExecutorMixin)."""
        c_call(super().spin_once, timeout_sec)


def executor_class(kind):
    return SingleThreadedExecutor if kind == "single" else MultiThreadedExecutor


_GLOBAL = None


def global_executor():
    global _GLOBAL
    if _GLOBAL is None:
        _GLOBAL = SingleThreadedExecutor()
    return _GLOBAL
