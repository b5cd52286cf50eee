"""Standalone ``Node``: publishers, subscriptions, timers, parameters, clock, logger."""
from __future__ import annotations

import threading

from .. import names, rosargs
from .. import params as P
from .. import qos as Q
from ..clock import Clock, ClockType
from ..param_ext import check_range
from . import rosout
from .logger import Logger
from .param_services import ParameterServices, publish_event
from .pubsub import Publisher, Subscription
from .service import Client, Service, qos_profile_services_default


class Timer:
    def __init__(self, period_sec: float, callback, clock: Clock, autostart: bool = True):
        if period_sec <= 0:
            raise ValueError(f"timer period must be > 0, got {period_sec}")
        self.timer_period_ns = int(round(period_sec * 1e9))
        self.callback = callback
        self.clock = clock
        self._canceled = not autostart
        self._next = clock.now_ns() + self.timer_period_ns
        self.on_rephase = None      # its node refits its /clock filter when the deadlines move (reset)

    @property
    def timer_period_sec(self):
        return self.timer_period_ns / 1e9

    def cancel(self):
        self._canceled = True

    def is_canceled(self) -> bool:
        return self._canceled

    def reset(self):
        self._canceled = False
        self._next = self.clock.now_ns() + self.timer_period_ns
        if self.on_rephase is not None:      # its deadlines moved: the node's /clock filter may no longer fit
            self.on_rephase()

    def time_until_next_call(self) -> int | None:
        if self._canceled:
            return None
        return self._next - self.clock.now_ns()

    def is_ready(self) -> bool:
        return not self._canceled and self.clock.now_ns() >= self._next

    def _advance(self, now_ns: int):
        # like rcl: keep the phase, skip the periods that were missed entirely
        self._next += self.timer_period_ns
        if now_ns >= self._next:
            missed = (now_ns - self._next) // self.timer_period_ns + 1
            self._next += missed * self.timer_period_ns
        if now_ns < self._next - 2 * self.timer_period_ns:  # clock jumped back (sim time reset)
            self._next = now_ns + self.timer_period_ns

    def destroy(self):
        self._canceled = True


def node_arguments(context, cli_args, use_global_arguments: bool) -> tuple:
    """(the node's ROS arguments, warnings to log once its logger exists): the context's (or none)
    extended by ``cli_args`` as rcl parses a node's arguments: ROS arguments only after --ros-args;
    outside it a bare ``name:=value`` is a (deprecated) remap rule and everything else is not for ROS."""
    args = context.args if use_global_arguments else rosargs.RosArgs()
    notes = []
    if cli_args:
        local, outside = rosargs.parse(list(cli_args))
        ignored = []
        for a in outside:
            if ":=" in a and not a.startswith("-"):
                local.remaps.append(rosargs.split_rule(a, "remap rule"))
                notes.append(f"Found remap rule '{a}'. This syntax is deprecated. Use '--ros-args "
                             f"--remap {a}' instead.")
            else:
                ignored.append(a)
        if ignored:
            notes.append(f"cli_args {ignored} are outside --ros-args: not ROS arguments, ignored "
                         "(rclpy ignores them too)")
        args = args.extend(local)
    return args, notes


class Node:
    def __init__(self, node_name: str, *, context, namespace: str | None = None, cli_args=None,
                 use_global_arguments: bool = True, parameter_overrides=None,
                 allow_undeclared_parameters: bool = False,
                 automatically_declare_parameters_from_overrides: bool = False, facade=None,
                 start_parameter_services: bool = True, enable_rosout: bool = True, **_ignored):
        self._context = context
        args, notes = node_arguments(context, cli_args, use_global_arguments)
        self._init_names(args, node_name, namespace)
        self._facade = facade
        self._init_endpoints(enable_rosout)
        for note in notes:
            self._logger.warning(note)
        self._init_parameters(parameter_overrides, allow_undeclared_parameters, start_parameter_services,
                              automatically_declare_parameters_from_overrides)
        context.nodes.append(self)
        context.graph.register(self)

    def _init_names(self, args, node_name: str, namespace: str | None) -> None:
        """Name, namespace and remap rules after the ROS arguments' ``__node`` / ``__ns`` remaps."""
        self._args = args
        names.validate_node_name(node_name)
        name = args.node_remap("__node", node_name) or node_name
        ns = args.node_remap("__ns", node_name)
        if ns is None:
            ns = namespace
        elif namespace and not ns.startswith("/"):
            ns = names.normalize_namespace(namespace) + "/" + ns
        self._name = names.validate_node_name(name)
        self._original_name = node_name
        self._ns = names.normalize_namespace(ns)
        self._fqn = names.fully_qualified_node_name(self._ns, self._name)
        self._remaps = [r for r in args.remaps]

    def _init_endpoints(self, enable_rosout: bool) -> None:
        """The endpoint lists, input diagnostics and the logger (with its /rosout writer)."""
        self._logger = Logger(self._fqn.lstrip("/").replace("/", "."), self._args.log_level or "info")
        self._lock = threading.RLock()
        self._input_diag: dict = {}     # topic -> {"malformed": n, "last_reason": str | None}
        self._input_warn: dict = {}     # topic -> [monotonic time of the last warning, unwarned drops]
        self._destroyed = False
        self._taken_gone = 0            # samples taken by subscriptions destroyed since
        self.publishers: list = []
        self.subscriptions: list = []
        self.timers: list = []
        self.services: list = []      # standalone/service.py (the executor waits on them as on subscriptions)
        self.clients: list = []
        self.generation = 0
        self._executor = None
        self._logger = rosout.attach(self, self._logger, enable_rosout)   # /rosout, as every rclpy node (issue 14)

    def _init_parameters(self, parameter_overrides, allow_undeclared_parameters: bool,
                         start_parameter_services: bool, automatically_declare_parameters_from_overrides: bool):
        """Overrides from the ROS arguments and ``parameter_overrides``, the clock, the parameter
        services and ``use_sim_time``."""
        self._params: dict = {}
        self._descriptors: dict = {}
        self._allow_undeclared = allow_undeclared_parameters
        self._overrides = P.overrides_for(self._fqn, self._name, self._args.param_sources)
        for p in parameter_overrides or []:
            self._overrides[p.name] = (p.value, "parameter_overrides")
        self._param_callbacks: list = []
        self._post_set_callbacks: list = []
        # clock and time source
        self._clock = Clock(clock_type=ClockType.ROS_TIME)
        self._clock_sub = None
        self._sim_time = False              # use_sim_time; its /clock reader is made once an executor has the node
        self._clock_subsampled = False      # subsample_clock(): /clock kept at the timers' ticks only
        # ~/get_parameters ..., /parameter_events
        self._parameter_services = ParameterServices(self) if start_parameter_services else None
        self.declare_parameter("use_sim_time", False, "follow /clock (rosgraph_msgs/Clock) instead of the wall clock")
        if automatically_declare_parameters_from_overrides:
            for k, (v, _) in self._overrides.items():
                if k not in self._params:
                    self.declare_parameter(k, v)

    # --- names -----------------------------------------------------------------------------
    def get_name(self) -> str:
        return self._name

    def get_namespace(self) -> str:
        return self._ns

    def get_fully_qualified_name(self) -> str:
        return self._fqn

    def resolve_topic_name(self, topic: str, *, only_expand: bool = False) -> str:
        expanded = names.expand_topic_name(topic, self._name, self._ns)
        if only_expand:
            return expanded
        return names.remap_topic(expanded, self._original_name, self._ns, self._remaps) if self._remaps else expanded

    def get_logger(self) -> Logger:
        return self._logger

    def get_clock(self) -> Clock:
        return self._clock

    @property
    def context(self):
        return self._context

    # --- endpoints -------------------------------------------------------------------------
    def _changed(self):
        self.generation += 1
        self._context.graph.publish()
        ex = self._executor
        if ex is not None:
            ex.wake()

    def create_publisher(self, msg_type, topic: str, qos_profile=10, *, callback_group=None, **_):
        pub = Publisher(self, msg_type, self.resolve_topic_name(topic), Q.as_profile(qos_profile))
        with self._lock:
            self.publishers.append(pub)
        self._changed()
        return pub

    def create_subscription(self, msg_type, topic: str, callback, qos_profile=10, *, callback_group=None,
                            raw: bool = False, decoder=None, minimum_separation_ns: int = 0, **_):
        sub = Subscription(self, msg_type, self.resolve_topic_name(topic), callback, Q.as_profile(qos_profile), raw,
                           decoder, minimum_separation_ns)
        with self._lock:
            self.subscriptions.append(sub)
        self._changed()
        return sub

    def create_wall_timer(self, timer_period_sec: float, callback):
        """A timer on the steady clock: it runs while a sim-time clock is held (rclcpp's create_wall_timer)."""
        return self.create_timer(timer_period_sec, callback, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def create_timer(self, timer_period_sec: float, callback, callback_group=None, clock=None, autostart=True):
        t = Timer(timer_period_sec, callback, clock or self._clock, autostart)
        with self._lock:
            self.timers.append(t)
        if t.clock is self._clock:      # a sim-time timer: the /clock filter may have to fit it
            t.on_rephase = self._refit_clock_filter
            self._refit_clock_filter()
        self.generation += 1
        if self._executor is not None:
            self._executor.wake()
        return t

    def create_service(self, srv_type, srv_name: str, callback, *, qos_profile=None, callback_group=None):
        srv = Service(self, srv_type, self.resolve_topic_name(srv_name), callback,
                      Q.as_profile(qos_profile or qos_profile_services_default))
        with self._lock:
            self.services.append(srv)
        self._changed()
        return srv

    def create_client(self, srv_type, srv_name: str, *, qos_profile=None, callback_group=None):
        cli = Client(self, srv_type, self.resolve_topic_name(srv_name),
                     Q.as_profile(qos_profile or qos_profile_services_default))
        with self._lock:
            self.clients.append(cli)
        self._changed()
        return cli

    def destroy_service(self, srv) -> bool:
        with self._lock:
            if srv in self.services:
                self.services.remove(srv)
        srv.destroy()
        self._changed()
        return True

    def destroy_client(self, cli) -> bool:
        with self._lock:
            if cli in self.clients:
                self.clients.remove(cli)
        cli.destroy()
        self._changed()
        return True

    def destroy_publisher(self, pub) -> bool:
        with self._lock:
            if pub in self.publishers:
                self.publishers.remove(pub)
        pub.destroy()
        self._changed()
        return True

    def destroy_subscription(self, sub) -> bool:
        with self._lock:
            if sub in self.subscriptions:
                self.subscriptions.remove(sub)
                self._taken_gone += sub.taken
        sub.destroy()
        self._changed()
        return True

    def destroy_timer(self, timer) -> bool:
        with self._lock:
            if timer in self.timers:
                self.timers.remove(timer)
        timer.destroy()
        self.generation += 1
        return True

    def input_diagnostics(self) -> dict:
        """tsquad extension: ``{topic: {"malformed": n, "last_reason": str | None}}`` for every
        topic this node subscribed to, counting the samples dropped because they did not decode."""
        return {t: dict(d) for t, d in self._input_diag.items()}

    def destroy_node(self) -> None:
        if not self._destroyed:
            self._destroyed = True
            taken = self._taken_gone + sum(s.taken for s in self.subscriptions)
            if taken:
                self._logger.info(f"inputs: {taken} samples taken on {len(self.subscriptions)} subscriptions")
            bad = {t: d for t, d in self._input_diag.items() if d["malformed"]}
            if bad:
                self._logger.warning("input diagnostics: dropped malformed samples: " + "; ".join(
                    f"{t}: {d['malformed']} (last: {d['last_reason']})" for t, d in bad.items()))
        if self._executor is not None:
            self._executor.remove_node(self)
        for p in list(self.publishers):
            p.destroy()
        for s in list(self.subscriptions) + list(self.services) + list(self.clients):
            s.destroy()
        self.services.clear()
        self.clients.clear()
        self.publishers.clear()
        self.subscriptions.clear()
        self.timers.clear()
        if self in self._context.nodes:
            self._context.nodes.remove(self)
            self._context.graph.unregister(self)

    def _reader_gids(self):
        """The Gid messages of this node's readers (ros_discovery_info, ``discovery.entity_gid``)."""
        from .discovery import entity_gid
        return [entity_gid(s, s._reader) for s in self.subscriptions if s._reader is not None] + \
            [g for s in (*self.services, *self.clients) for g in s._reader_gids()]

    def _writer_gids(self):
        from .discovery import entity_gid
        return [entity_gid(p, p._writer) for p in self.publishers if p._writer is not None] + \
            [g for s in (*self.services, *self.clients) for g in s._writer_gids()]

    def get_node_names_and_namespaces(self):
        return self._context.graph.graph_nodes()

    def get_node_names(self):
        return [n for n, _ in self.get_node_names_and_namespaces()]

    def count_publishers(self, topic: str) -> int:
        return self._context.census.count("rt" + self.resolve_topic_name(topic), True)

    def count_subscribers(self, topic: str) -> int:
        return self._context.census.count("rt" + self.resolve_topic_name(topic), False)

    # --- parameters ------------------------------------------------------------------------
    def declare_parameter(self, name: str, value=None, descriptor=None, ignore_override: bool = False):
        if name in self._params:
            raise P.ParameterAlreadyDeclaredError(f"parameter '{name}' of node '{self._fqn}' is already declared")
        if isinstance(descriptor, str):
            descriptor = P.ParameterDescriptor(name=name, description=descriptor)
        descriptor = descriptor or P.ParameterDescriptor(name=name)
        if isinstance(value, P.Parameter.Type):  # declare_parameter(name, Parameter.Type.DOUBLE)
            declared, value = value, None
        else:
            declared = P.type_of(value)
        if descriptor.dynamic_typing:
            declared = P.ParameterType.NOT_SET
        origin = "default"
        if not ignore_override and name in self._overrides:
            value, origin = self._overrides[name]
        value = P.coerce(name, declared, value, origin) if value is not None else None
        reason = check_range(name, value, descriptor) if value is not None else None
        if reason:
            raise P.ParameterError(f"parameter '{name}' of node '{self._fqn}': {reason} (from {origin})")
        if declared == P.ParameterType.NOT_SET and not descriptor.dynamic_typing and value is not None:
            declared = P.type_of(value)
        descriptor.type = int(declared)
        self._descriptors[name] = descriptor
        self._params[name] = P.Parameter(name, declared, value) if value is not None else P.Parameter(name, declared)
        if name == "use_sim_time":
            self._apply_sim_time(bool(value))
        if value is not None:
            publish_event(self, new=[self._params[name]])
        return self._params[name]

    def declare_parameters(self, namespace: str, parameters):
        out = []
        for item in parameters:
            name = f"{namespace}.{item[0]}" if namespace else item[0]
            out.append(self.declare_parameter(name, *item[1:]))
        return out

    def has_parameter(self, name: str) -> bool:
        return name in self._params

    def get_parameter(self, name: str):
        if name not in self._params:
            if self._allow_undeclared:
                return P.Parameter(name, P.ParameterType.NOT_SET)
            raise P.ParameterNotDeclaredError(f"parameter '{name}' of node '{self._fqn}' is not declared")
        return self._params[name]

    def get_parameters(self, names_):
        return [self.get_parameter(n) for n in names_]

    def get_parameter_or(self, name: str, alternative_value=None):
        return self._params.get(name, alternative_value)

    def describe_parameter(self, name: str):
        self.get_parameter(name)
        return self._descriptors[name]

    def add_on_set_parameters_callback(self, callback):
        self._param_callbacks.append(callback)

    def add_post_set_parameters_callback(self, callback):
        """rclpy's: ``callback(parameters)`` once a set has been applied (not on declaration)."""
        self._post_set_callbacks.append(callback)

    def parameter_sources(self) -> list:
        """tsquad: the ``--params-file`` / ``-p`` sources of this node's arguments, in order
        (``rosargs.RosArgs.param_sources``)."""
        return list(self._args.param_sources)

    def set_parameters(self, parameter_list):
        """rclpy's: a SetParametersResult per parameter (read-only, out of range or refused by an
        on-set callback: successful=False with the reason); a wrong type raises ParameterTypeError,
        an undeclared name ParameterNotDeclaredError (as the rclpy backend)."""
        from .param_services import set_parameters
        return set_parameters(self, parameter_list)

    def set_parameters_atomically(self, parameter_list):
        from .param_services import set_parameters_atomically
        return set_parameters_atomically(self, parameter_list)

    def list_parameters(self, prefixes, depth):
        from .param_services import list_parameters
        return list_parameters(self, list(prefixes), int(depth))

    # --- sim time --------------------------------------------------------------------------
    def _apply_sim_time(self, enabled: bool):
        self._sim_time = enabled
        if self._executor is not None:
            self._sync_clock_reader()
        self._clock._set_ros_time_override_active(enabled)

    def _sync_clock_reader(self) -> None:
        """The /clock reader that use_sim_time asks for, made or destroyed. A node declares
        use_sim_time in its constructor, before its timers and its ``subsample_clock``; so the
        reader is made only when an executor takes the node (``add_node``, before the node can take
        a sample), with the filter those timers need, rather than made and at once replaced: that
        cost every sim-time node a second reader's discovery at start-up, and a step sent while the
        clock knew only the first could miss the second."""
        with self._lock:
            if self._sim_time and self._clock_sub is None:
                self._clock_sub = self._clock_subscription()
            elif not self._sim_time and self._clock_sub is not None:
                self.destroy_subscription(self._clock_sub)
                self._clock_sub = None


    def _clock_subscription(self):
        from ..codec import clock_ns
        from ..msg import by_type_name
        # the time read from the sample's bytes (codec.clock_ns): a refused sample is dropped,
        # warned about and counted as a decoder's refusal is
        return self.create_subscription(by_type_name("rosgraph_msgs/msg/Clock"), "/clock", self._clock._set_sim_time,
                                        Q.qos_profile_clock, decoder=clock_ns,
                                        minimum_separation_ns=self._clock_separation_ns())

    def subsample_clock(self) -> None:
        """tsquad extension (``nodekit.subsample_clock``): this node reads the sim time only in its
        timers, so its /clock reader keeps only the ticks they fire on: DDS TIME_BASED_FILTER on
        the clock node's staircase of source timestamps (``clock_stamps``; a /clock stamped with the
        wall time is never filtered). Timers created or reset later refit the filter."""
        self._clock_subsampled = True
        self._refit_clock_filter()

    def _clock_separation_ns(self) -> int:
        if not self._clock_subsampled:
            return 0
        from ..clock_stamps import separation_ns
        with self._lock:
            timers = [(t.timer_period_ns, t._next) for t in self.timers
                      if t.clock is self._clock and not t.is_canceled()]
        return separation_ns(timers)

    def _refit_clock_filter(self) -> None:
        """A new /clock reader when the filter its timers need changed (Cyclone fixes a reader's
        TIME_BASED_FILTER when it is created). The new one is made first and what the old one still
        holds is taken before it goes, so no step is lost (one may come twice: the same time)."""
        with self._lock:
            old = self._clock_sub
            if old is None or old.minimum_separation_ns == self._clock_separation_ns():
                return          # also every node that does not subsample: 0 == 0
            self._clock_sub = self._clock_subscription()
            old.drain()
            self.destroy_subscription(old)
