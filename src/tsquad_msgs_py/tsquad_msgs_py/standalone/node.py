"""Standalone ``Node``: publishers, subscriptions, timers, parameters, clock, logger."""
from __future__ import annotations

import threading
import time

from .. import names, typehash
from .. import params as P
from .. import qos as Q
from ..clock import Clock, ClockType
from ..interrupts import SECTION, raise_pending
from ..param_ext import check_range
from .logger import Logger
from .param_services import publish_event


def _ros_type(msg_type) -> str:
    name = getattr(msg_type, "_ros_type_name", None)
    if name is None:
        raise TypeError(f"{msg_type!r} is not a tsquad_msgs_py.msg class for the standalone runtime "
                        "(import messages from tsquad_msgs_py.msg, not from rclpy packages)")
    return name


class Publisher:
    def __init__(self, node, msg_type, topic, qos_profile):
        from cyclonedds.pub import DataWriter
        self.msg_type = msg_type
        self.topic_name = topic
        self.qos_profile = qos_profile
        ctx = node._context
        t = ctx.topic(names.ros_to_dds_topic(topic), msg_type)
        qos = Q.to_dds(qos_profile, typehash.user_data(_ros_type(msg_type)))
        self._writer = DataWriter(ctx.participant, t, qos=qos)
        self._write = self._writer.write
        # the hot path: the generated XCDR1 serializer straight into ddspy_write, the bytes that
        # DataWriter.write would send (same codec, padded to 4) without its two Python wrappers
        # (~3 µs a message); anything unusual goes through DataWriter.write
        self._ser = None
        from cyclonedds._clayer import ddspy_write
        self._ddspy_write = ddspy_write         # also publish_serialized's: the hot outputs go as bytes (wire_bytes)
        if getattr(self._writer, "_use_version_2", True) is False:
            from .. import codec, idl
            self._ser = codec.serializer(_ros_type(msg_type), idl.message_class)
            self._header = codec.HEADER_LE

    def publish(self, msg) -> None:
        """Publish a message, or (as rclpy) an already serialized sample given as bytes."""
        if type(msg) is not self.msg_type:
            if type(msg) is bytes:
                self.publish_serialized(msg)
                return
            if isinstance(msg, (bytes, bytearray, memoryview)):
                self.publish_serialized(bytes(msg))
                return
            raise TypeError(f"publisher on {self.topic_name} expects {self.msg_type.__name__}, "
                            f"got {type(msg).__name__}")
        data = self._serialize(msg)
        if data is None:
            self._write(msg)
        else:
            self._check(self._ddspy_write(self._writer._ref, data))

    def publish_at(self, msg, source_timestamp_ns: int) -> None:
        """tsquad extension: publish ``msg`` with this DDS source timestamp instead of the wall
        time of the write (the clock node's /clock staircase, ``clock_stamps``)."""
        data = self._serialize(msg)
        if data is None:
            self._write(msg, timestamp=int(source_timestamp_ns))
        else:
            from cyclonedds._clayer import ddspy_write_ts
            self._check(ddspy_write_ts(self._writer._ref, data, int(source_timestamp_ns)))

    def _serialize(self, msg) -> bytes | None:
        """The bytes DataWriter.write would send (the generated serializer, padded to 4), or None
        where DataWriter.write is to write it: no generated codec, or a message the codec refuses
        (DataWriter.write then raises the explaining TypeError)."""
        ser = self._ser
        if ser is None:
            return None
        try:
            buf = ser(msg, bytearray(self._header))
        except Exception:       # noqa: BLE001
            return None
        if len(buf) & 3:
            buf += b"\x00" * (-len(buf) & 3)
        return bytes(buf)

    def _check(self, rc: int) -> None:
        if rc < 0:
            from cyclonedds.core import DDSException
            raise DDSException(rc, f"Occurred while writing a sample on {self.topic_name}")

    def publish_serialized(self, data: bytes) -> None:
        """Write raw XCDR bytes (encapsulation header included) as one sample, unchecked by tsquad.

        Cyclone DDS itself refuses samples whose structure does not parse (ValueError);
        what it accepts (e.g. strings that are not UTF-8) goes on the wire as given, padded
        with zeros to a multiple of 4 bytes as cyclonedds-python's DataWriter.write does (an unpadded
        payload makes the RTPS submessage that follows it misaligned, and the receiver
        drops the whole packet as malformed)."""
        if len(data) & 3:
            data = data + b"\x00" * (-len(data) & 3)
        rc = self._ddspy_write(self._writer._ref, data)
        if rc < 0:
            raise ValueError(f"Cyclone DDS refused a {len(data)}-byte serialized sample on "
                             f"{self.topic_name} (rc {rc}: it does not parse as {_ros_type(self.msg_type)})")

    def get_subscription_count(self) -> int:
        return self._writer.get_publication_matched_status().current_count

    def wait_for_subscribers(self, count: int = 1, timeout_sec: float = 5.0) -> bool:
        """tsquad extension: block until ``count`` subscriptions matched (event-driven)."""
        return _wait_matched(self._writer, lambda: self.get_subscription_count() >= count, timeout_sec)

    def destroy(self):
        self._writer = None


class Subscription:
    def __init__(self, node, msg_type, topic, callback, qos_profile, raw=False, decoder=None,
                 minimum_separation_ns: int = 0):
        from cyclonedds.core import InstanceState, ReadCondition, SampleState, ViewState
        from cyclonedds.sub import DataReader
        self.msg_type = msg_type
        self.topic_name = topic
        self.callback = callback
        self.qos_profile = qos_profile
        ctx = node._context
        t = ctx.topic(names.ros_to_dds_topic(topic), msg_type)
        self.minimum_separation_ns = int(minimum_separation_ns)
        self._reader = DataReader(ctx.participant, t, qos=Q.to_dds(qos_profile, typehash.user_data(_ros_type(msg_type)),
                                                                   self.minimum_separation_ns))
        self._condition = ReadCondition(self._reader, SampleState.Any | ViewState.Any | InstanceState.Any)
        self._mask = SampleState.Any | ViewState.Any | InstanceState.Any
        self._deserialize = msg_type.deserialize
        #: rclpy's ``raw=True``: the callback gets each sample's serialized bytes (encapsulation
        #: header included), undecoded
        self.raw = bool(raw)
        if self.raw:
            self._deserialize = bytes
        elif decoder is not None:
            # tsquad extension (``nodekit.create_read_subscription``): the callback gets
            # ``decoder(bytes)``; a DecodeError it raises drops the sample as malformed
            self._deserialize = decoder
        elif getattr(msg_type, "generic_deserialize", None) is not None:    # the generated codec (idl.py)
            from .. import codec, idl
            # compiled now (codecs are built per type on first use), not on the first sample of a flight
            codec.decoder(_ros_type(msg_type), idl.message_class)
        from cyclonedds._clayer import ddspy_take
        self._take = ddspy_take
        # malformed input (issue 12): counted here and in the node's input_diagnostics()
        self.decode_errors = 0
        self.taken = 0              # samples taken (bench/graph.py's messages/s, from the shutdown log)
        self.last_decode_error: str | None = None
        self._diag = node._input_diag.setdefault(topic, {"malformed": 0, "last_reason": None})
        self._node = node           # its logger at warning time (tests swap node._logger)
        # [time of the last warning, samples dropped since]: shared by the node's subscriptions
        # of this topic, so the warning is rate limited per topic
        self._warn = node._input_warn.setdefault(topic, [-1e18, 0])
        #: tsquad extension (``nodekit.TickInputs``): not attached to the executor's wait set, so an
        #: arriving sample wakes nobody; ``drain`` runs the callback on what arrived
        self.passive = False

    def set_passive(self, passive: bool = True) -> None:
        """Passive: samples queue in the reader until :meth:`drain` (the executor does not wake)."""
        self.passive = bool(passive)
        node = self._node
        node.generation += 1            # the executor re-reads its wait set
        if node._executor is not None:
            node._executor.wake()

    def drain(self) -> int:
        """Run the callback on every sample that has arrived; how many."""
        msgs = self.take()
        cb = self.callback
        for m in msgs:
            cb(m)
        return len(msgs)

    def get_publisher_count(self) -> int:
        return self._reader.get_subscription_matched_status().current_count

    def wait_for_publishers(self, count: int = 1, timeout_sec: float = 5.0) -> bool:
        """tsquad extension: block until ``count`` publishers matched (event-driven)."""
        return _wait_matched(self._reader, lambda: self.get_publisher_count() >= count, timeout_sec)

    def take(self, n: int = 256) -> list:
        """Every available sample (up to n) with valid data, deserialized (the codec's fast path).

        One ``ddspy_take`` for all of them; no per-sample SampleInfo bookkeeping beyond
        ``valid_data`` (dispose/unregister notifications carry no data).  A sample that
        does not decode is dropped and counted on its own (:meth:`_take_each`); the good
        samples taken with it are still returned."""
        reader = self._reader
        if reader is None:
            return []
        s = SECTION                 # a stop signal inside ddspy_take waits for its return (interrupts)
        s.depth += 1
        try:
            ret = self._take(reader._ref, self._mask, n)
        finally:
            s.depth -= 1
        if s.pending:
            raise_pending()
        if type(ret) is int:
            from cyclonedds.core import DDSException
            raise DDSException(ret, f"Occurred while taking data on {self.topic_name}")
        de = self._deserialize
        self.taken += len(ret)
        try:
            return [de(data) for data, info in ret if info.valid_data]
        except Exception:       # rare: redo this batch one sample at a time
            return self._take_each(ret)

    def _take_each(self, ret) -> list:
        from ..codec import DecodeError
        de = self._deserialize
        out = []
        for data, info in ret:
            if not info.valid_data:
                continue
            try:
                out.append(de(data))
            except DecodeError as exc:
                self._malformed(str(exc), info)
            except Exception as exc:   # a decoder bug must not kill the node either
                self._malformed(f"decoder failed on a {len(data)}-byte sample: {exc!r}", info)
        return out

    def _malformed(self, reason: str, info) -> None:
        """Count a dropped sample; warn at most once per second per topic (of this node)."""
        self.decode_errors += 1
        self.last_decode_error = reason
        self._diag["malformed"] += 1
        self._diag["last_reason"] = reason
        now = time.monotonic()
        w = self._warn
        if now - w[0] < 1.0:
            w[1] += 1
            return
        more = f" (+{w[1]} more since the last warning)" if w[1] else ""
        w[0], w[1] = now, 0
        self._node._logger.warning(f"dropped malformed sample on {self.topic_name} from writer "
                             f"{self.writer_guid(info.publication_handle)}: {reason}{more}")

    def writer_guid(self, publication_handle: int) -> str:
        """GUID of the matched writer behind a sample's publication handle (or the handle)."""
        try:
            ep = self._reader.get_matched_publication_data(publication_handle)
            if ep is not None:
                b = ep.key.bytes
                return ".".join(b[i:i + 4].hex() for i in range(0, 16, 4))
        except Exception:
            pass
        return f"handle {publication_handle:#x} (no longer matched)"

    def destroy(self):
        self._reader = None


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


def _node_args(args, cli_args):
    """(the node's ROS arguments: ``args`` extended by its ``cli_args``, the notes to log about them).
    As rcl parses a node's arguments: ROS arguments only after --ros-args; outside it a bare
    ``name:=value`` is a (deprecated) remap rule and everything else is not for ROS."""
    from .. import rosargs
    notes = []
    if not cli_args:
        return args, notes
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
    return args.extend(local), notes


class Node:
    def __init__(self, node_name: str, *, context, namespace: str | None = None, cli_args=None,
                 use_global_arguments: bool = True, parameter_overrides=None,
                 allow_undeclared_parameters: bool = False,
                 automatically_declare_parameters_from_overrides: bool = False, facade=None,
                 start_parameter_services: bool = True, enable_rosout: bool = True, **_ignored):
        from .. import rosargs
        self._context = context
        args, notes = _node_args(context.args if use_global_arguments else rosargs.RosArgs(), cli_args)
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
        self._facade = facade
        self._logger = Logger(self._fqn.lstrip("/").replace("/", "."), args.log_level or "info")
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
        from . import rosout  # /rosout, as every rclpy node (issue 14)
        self._logger = rosout.attach(self, self._logger, enable_rosout)
        for note in notes:
            self._logger.warning(note)
        # clock and time source
        self._clock = Clock(clock_type=ClockType.ROS_TIME)
        self._clock_sub = None
        self._sim_time = False              # use_sim_time; its /clock reader is made once an executor has the node
        self._clock_subsampled = False      # subsample_clock(): /clock kept at the timers' ticks only
        self._init_parameters(parameter_overrides, allow_undeclared_parameters, start_parameter_services,
                              automatically_declare_parameters_from_overrides)
        context.nodes.append(self)
        context.graph.register(self)

    def _init_parameters(self, parameter_overrides, allow_undeclared: bool, services: bool, auto_declare: bool):
        """The overrides (params files, ``-p``, ``parameter_overrides``), the callbacks, the parameter
        services and ``use_sim_time``, as rclpy's Node.__init__."""
        self._params: dict = {}
        self._descriptors: dict = {}
        self._allow_undeclared = allow_undeclared
        self._overrides = P.overrides_for(self._fqn, self._name, self._args.param_sources)
        for p in parameter_overrides or []:
            self._overrides[p.name] = (p.value, "parameter_overrides")
        self._param_callbacks: list = []
        self._post_set_callbacks: list = []
        from .param_services import ParameterServices  # ~/get_parameters ..., /parameter_events
        self._parameter_services = ParameterServices(self) if services else None
        self.declare_parameter("use_sim_time", False, "follow /clock (rosgraph_msgs/Clock) instead of the wall clock")
        if auto_declare:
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
        from .service import Service, qos_profile_services_default
        srv = Service(self, srv_type, self.resolve_topic_name(srv_name), callback,
                      Q.as_profile(qos_profile or qos_profile_services_default))
        with self._lock:
            self.services.append(srv)
        self._changed()
        return srv

    def create_client(self, srv_type, srv_name: str, *, qos_profile=None, callback_group=None):
        from .service import Client, qos_profile_services_default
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


def _wait_matched(entity, done, timeout_sec: float) -> bool:
    from cyclonedds.core import DDSStatus, WaitSet
    from cyclonedds.pub import DataWriter
    entity.set_status_mask(DDSStatus.PublicationMatched if isinstance(entity, DataWriter)
                           else DDSStatus.SubscriptionMatched)
    ws = WaitSet(entity.participant)
    ws.attach(entity)
    deadline = time.monotonic() + timeout_sec
    try:
        while not done():
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            ws.wait(int(left * 1e9))
            entity.take_status()
        return True
    finally:
        ws.detach(entity)
