"""The node kit: what every tsquad node shell shares (no numerics) — input checks, warnings, spinning.

Every node of the graph (dynamics, controller, leader, formation, markers, clock)
uses these, so bad input is treated the same way everywhere:

* :class:`Warner` — rate-limited warnings with a count of what was suppressed;
* :class:`InputGate` — drops a message whose numbers are NaN/inf, whose frame is
  wrong or whose stamp is stale (older than ``max_age_s`` against the node clock),
  with a rate-limited warning naming the topic and the reason;
* :func:`announce_matched` — one log line (:data:`MATCHED_MARK`) once a node's essential
  endpoints each have a matched peer: what ``tsquad launch`` waits for before it lets the clock
  go on past a respawn (``tsquad_bringup.faults.supervisor``);
* :func:`announce_ready` — one log line (:data:`READY_MARK`) once a node's compiled code has
  loaded (or is known not to load): a respawned plant or controller answers its first lock-step
  step only then, so the launcher holds the clock for that too; in a node executable's process it
  then also takes the node's ``thread_priority`` (SCHED_FIFO, :mod:`tsquad_msgs_py.realtime`);
* :func:`run_node` — ``main()`` body of every executable: ``rt.init``, construct
  (a bad parameter or config file — a :class:`~tsquad_msgs_py.params_file.ConfigError` —
  stops the node with an error naming it, exit code 2; any other exception is a bug and
  ends it with its traceback, exit code 1), spin with a bounded wait so SIGINT/SIGTERM
  are handled within 0.1 s, shut down cleanly.

Part of the runtime package; it imports the runtime only inside functions.
"""
from __future__ import annotations

import math
import os
import signal
import sys
import time

import numpy as np

from . import interrupts, lean_imports

#: Exit code of a node that stopped at start-up because of a bad parameter/config.
EXIT_CONFIG = 2


class Warner:
    """At most one warning per ``period_s`` (wall time, ``clock``: s) and key; counts the rest."""

    def __init__(self, logger, period_s: float = 1.0, clock=time.monotonic):
        self.logger = logger
        self.period_s = float(period_s)
        self.clock = clock
        self._last: dict[str, float] = {}
        self._suppressed: dict[str, int] = {}
        self.counts: dict[str, int] = {}

    def ready(self, key: str) -> bool:
        """Whether a warning on ``key`` would be logged now (nothing counted)."""
        return self.clock() - self._last.get(key, -1e18) >= self.period_s

    def warn(self, key: str, text: str, level: str = "warning") -> bool:
        self.counts[key] = self.counts.get(key, 0) + 1
        if not self.ready(key):
            self._suppressed[key] = self._suppressed.get(key, 0) + 1
            return False
        extra = self._suppressed.pop(key, 0)
        self._last[key] = self.clock()
        getattr(self.logger, level)(text + (f" ({extra} more since the last warning)" if extra else ""))
        return True


class StateLog:
    """The changes of a two-valued state, logged through a :class:`Warner` (``on_key`` /
    ``on_level`` when it turns on, ``off_key`` / ``off_level`` when it turns off).

    The warner's rate limit must not hide a change: a hold that begins less than a period after
    the last one would otherwise never be logged, and the log would say "tracking" while the
    vehicle holds. A change whose line the limit held back is logged as soon as the limit allows,
    if the state still holds then and differs from the last state logged; a flap that ends where
    the log already stands logs nothing more. ``update(state, text_on, text_off)`` (the texts as
    callables, built only when logged) returns True on a change."""

    def __init__(self, warner: Warner, on_key: str, off_key: str, on_level: str = "warning",
                 off_level: str = "info", initial: bool = False):
        self.warner = warner
        self.on = (on_key, on_level)
        self.off = (off_key, off_level)
        self.state = self.logged = bool(initial)
        self._pending = False

    def update(self, state: bool, text_on, text_off) -> bool:
        state = bool(state)
        changed = state != self.state
        if changed:
            self.state = state
            self._pending = state != self.logged
        if self._pending:
            key, level = self.on if state else self.off
            if self.warner.ready(key):
                self.warner.warn(key, text_on() if state else text_off(), level=level)
                self.logged, self._pending = state, False
        return changed


def stamp_ns(header) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def create_read_subscription(node, msg_type, topic: str, callback, qos_profile, read, from_msg):
    """A subscription whose callback gets ``read(serialized sample)`` — a few values read straight
    from the bytes (``codec.stamped_reader``, ``codec.header_stamp_ns``) — instead of a message.

    On the standalone runtime ``read`` replaces the sample's decoder, so a sample it refuses
    (``DecodeError``) is dropped, warned about naming the topic and the writer, and counted in
    ``input_diagnostics``, as a sample the message decoder refuses is. On rclpy (its decode is
    compiled) the message arrives as usual and ``from_msg(msg)`` gives the same values.

    The formation node reads its ~10 neighbour poses per tick and the leader's odometry this way,
    the controller its odometry, the lock-step clock the stamps of its answers: the generic decode
    builds every nested object of a message, and was the largest part of what an input cost."""
    from . import runtime as rt
    if rt.get_runtime_name() == "standalone":
        return node.create_subscription(msg_type, topic, callback, qos_profile, decoder=read)
    return node.create_subscription(msg_type, topic, lambda msg: callback(from_msg(msg)), qos_profile)


def create_bytes_subscription(node, msg_type, topic: str, callback, qos_profile, read):
    """A subscription whose callback gets ``(data, read(data))``: the serialized sample (XCDR,
    encapsulation header included: what an MCAP recording stores) and the values ``read`` takes
    from it (``codec.stamped_reader``, ``codec.header_stamp_ns``, ``codec.clock_ns``).

    For a node that records what it takes (the launcher's ``GraphMonitor``): no message object is
    built and none is serialized again. On rclpy that was a third of the recording launcher's CPU
    (``serialize_message`` 18 %, the message take 16 %: it fell 16 s of sim time behind a 28 s
    flight of 4 vehicles, docs/performance.md 2026-12-24). ``read`` checks the sample; one it
    refuses (``DecodeError``) is dropped and warned about naming the topic, at most once a second,
    on both runtimes (standalone: the runtime's decoder path, counted in ``input_diagnostics``)."""
    from . import runtime as rt
    if rt.get_runtime_name() == "standalone":
        return node.create_subscription(msg_type, topic, callback, qos_profile, decoder=lambda d: (d, read(d)))
    from .codec import DecodeError
    warner = Warner(node.get_logger())

    def on_bytes(data):
        try:
            got = read(data)
        except DecodeError as exc:
            warner.warn(topic, f"dropped malformed sample on {topic}: {exc}")
            return
        callback((data, got))
    return node.create_subscription(msg_type, topic, on_bytes, qos_profile, raw=True)


def subsample_clock(node) -> None:
    """Declare that ``node`` reads the sim time only in its timers, once they exist (a subscription's
    callback may then see the time of the last tick a timer fired on). On the standalone runtime its
    /clock reader keeps only the ticks those timers fire on (DDS TIME_BASED_FILTER on the clock
    node's source timestamps, ``clock_stamps``), so it no longer wakes at every tick: the 50 Hz
    formation and leader nodes wake at half the ticks, the 10 Hz markers node at a tenth. On rclpy
    (rclpy's own time source) and on wall time nothing changes."""
    from . import runtime as rt
    if rt.get_runtime_name() == "standalone":
        node.subsample_clock()


def all_finite(*arrays) -> bool:
    """True if every element of every array is finite. A float64 ndarray whose sum is finite has only
    finite elements (an inf or NaN makes the sum inf or NaN), which is ~8x cheaper to find out than
    ``np.isfinite`` for the (12,) states of the hot path; a non-finite sum (or any other input) gets
    the exact element-wise check, so a finite array whose sum overflows is still accepted."""
    for a in arrays:
        if type(a) is np.ndarray and a.dtype == _F64 and math.isfinite(sum(a.ravel().tolist())):
            continue
        if not np.all(np.isfinite(np.asarray(a, dtype=float))):
            return False
    return True


_F64 = np.dtype(np.float64)


class InputGate:
    """Accept or drop one incoming message (see module doc).

    ``check(topic, header, values, clock_ns)`` returns None when accepted, else the
    reason (and has warned).  ``frame`` None skips the frame check; ``max_age_s``
    <= 0 skips the staleness check.  Future stamps more than ``max_age_s`` ahead are
    also rejected (a publisher on another clock).
    """

    def __init__(self, warner: Warner, frame: str | None, max_age_s: float):
        self.w = warner
        self.frame = frame
        self.max_age_ns = int(max_age_s * 1e9)
        self.dropped = 0

    def check(self, topic: str, header, values, now_ns: int) -> str | None:
        return self.check_stamped(topic, header.frame_id, stamp_ns(header), values, now_ns)

    def check_stamped(self, topic: str, frame_id: str, stamp: int, values, now_ns: int) -> str | None:
        """:meth:`check` of a message read raw: its header's ``frame_id`` and stamp (ns)."""
        reason = None
        if values is None or not all_finite(values):
            reason = "NaN/inf in the message"
        elif self.frame is not None and frame_id != self.frame:
            reason = f"frame_id '{frame_id}' is not '{self.frame}'"
        elif self.max_age_ns > 0 and now_ns > 0:
            age = now_ns - stamp
            if age > self.max_age_ns:
                reason = f"stale stamp ({age / 1e9:.3f} s old, limit {self.max_age_ns / 1e9:.3f} s)"
            elif age < -self.max_age_ns:
                reason = f"stamp {-age / 1e9:.3f} s in the future"
        if reason is not None:
            self.dropped += 1
            self.w.warn(f"{topic}:{reason.split(' ')[0]}", f"dropped a message on {topic}: {reason}")
        return reason


def finite_or_none(fn, *args):
    """Call a message->array conversion; None if it raises or gives NaN/inf."""
    try:
        out = fn(*args)
    except (ValueError, ZeroDivisionError, OverflowError, TypeError, AttributeError, IndexError):
        return None
    return out if all_finite(out) else None


def require(cond: bool, param: str, problem: str, node=None):
    """Raise ConfigError naming the parameter (and the node) when ``cond`` is false."""
    from .params_file import ConfigError
    if not cond:
        where = f"parameter '{param}'" + (f" of {node.get_fully_qualified_name()}" if node is not None else "")
        raise ConfigError("ROS parameters", where, problem)


#: the log text a node writes once its essential endpoints are matched (``announce_matched``)
MATCHED_MARK = "endpoints matched"
#: on /clock (lock-step) a plant's first step and a controller's first command wait at most this long
#: for their compiled code, so no step's result depends on how fast the machine loaded numba; the
#: clock's first step waits longer (``first_step_timeout_s``, config/nodes/clock.yaml)
WARM_WAIT_S = 30.0
#: how often ``announce_matched`` asks the graph, s, once every endpoint has a match
GRAPH_PERIOD_S = 0.1


def _graph_count(count, topic: str) -> int:
    """The graph's count of endpoints on ``topic``; 0 if the graph cannot be read (the standalone
    runtime reads the DDS built-in topics, where a peer's malformed endpoint data raises)."""
    try:
        return int(count(topic))
    except Exception:   # noqa: BLE001 - the graph is a hint here; the match count decides
        return 0


def _count(endpoint) -> int:
    """Matched peers of a publisher (subscriptions) or a subscription (publishers)."""
    if hasattr(endpoint, "get_subscription_count"):
        return endpoint.get_subscription_count()
    return endpoint.get_publisher_count()


def _graph_peers(node, endpoint) -> int:
    count = node.count_subscribers if hasattr(endpoint, "get_subscription_count") else node.count_publishers
    return _graph_count(count, endpoint.topic_name)


def announce_matched(node, endpoints, period_s: float = 0.01, give_up_s: float = 30.0):
    """Log ``MATCHED_MARK`` (INFO) once every one of ``endpoints`` (publishers: their subscriptions;
    subscriptions: their publishers) is matched with a peer and with every peer the node's graph
    lists on its topic, polled on a steady-clock timer every ``period_s`` (a held sim-time clock
    does not stop it) for at most ``give_up_s`` (a node whose peers never come says nothing);
    returns the timer.

    Matched is the DDS match of the endpoints themselves (rmw's publisher/subscription counts),
    not the graph's list of names: data flows from then on. The graph (which the standalone
    runtime reads from the DDS built-in topics, the dearer query) is asked only once every
    endpoint has a match."""
    endpoints = list(endpoints)
    next_graph = [0.0]          # the graph is asked at most every GRAPH_PERIOD_S (it grows while a fleet starts)

    def matched() -> bool:
        now = time.monotonic()
        counts = [_count(e) for e in endpoints]
        if min(counts, default=1) < 1 or now < next_graph[0]:
            return False
        next_graph[0] = now + GRAPH_PERIOD_S
        return all(n >= _graph_peers(node, e) for n, e in zip(counts, endpoints))

    return _log_once_when(node, matched, f"{MATCHED_MARK}: " + ", ".join(e.topic_name for e in endpoints),
                          period_s, give_up_s)


def _log_once_when(node, ready, line: str, period_s: float, give_up_s: float, then=None):
    """Log ``line`` (INFO) the first time ``ready()`` is true, polled on a steady-clock timer every
    ``period_s`` (a held sim-time clock does not stop it) for at most ``give_up_s``, then call
    ``then()`` if given; the timer."""
    timer = None
    until = time.monotonic() + give_up_s

    def check():
        if ready():
            timer.cancel()
            node.get_logger().info(line)
            if then is not None:
                then()
        elif time.monotonic() > until:
            timer.cancel()

    timer = node.create_wall_timer(period_s, check)
    return timer


#: the log text a node writes once the compiled code its first lock-step answer waits for is loaded
#: (``announce_ready``)
READY_MARK = "compiled code ready"


def announce_ready(node, ready, what: str, period_s: float = 0.01, give_up_s: float = WARM_WAIT_S,
                   thread_priority: int = 0):
    """Log ``READY_MARK`` (INFO) once ``ready()`` is true, polled every ``period_s`` from the first
    spin (so after the node's start-up lines) for at most ``give_up_s``; returns the timer. Then, with
    ``thread_priority`` > 0, :func:`take_thread_priority`.

    A lock-step plant's first step and a controller's first command wait for their compiled code
    (``WARM_WAIT_S``). On a slow machine numba's load takes seconds after a respawn, longer than the
    clock waits for an answer (``lockstep_timeout_s``), so the launcher's hold for a respawned node
    waits for this line as well as for ``MATCHED_MARK`` (``tsquad_bringup.faults.supervisor``). The priority
    comes after the load, so a node's start-up (imports, numba's cache) never runs ahead of the
    other nodes still starting."""
    then = (lambda: take_thread_priority(node, thread_priority)) if thread_priority > 0 else None
    return _log_once_when(node, ready, f"{READY_MARK}: {what}", period_s, give_up_s, then)


#: set by the node executables' entry points (:func:`run_node`, :func:`spin_composed`): this process
#: is a node's own, so its scheduling is the node's to change (a node built inside a test or a
#: user's script leaves its host process alone)
_NODE_PROCESS = False
#: the SCHED_FIFO priority this process's threads took, or were refused (0: not asked yet)
_priority_taken = 0


def take_thread_priority(node, priority: int) -> None:
    """In a node executable's process, put its threads (the spinning one and the DDS library's)
    under SCHED_FIFO at ``priority`` and log it once per process, or warn once why not (the node
    runs on at normal priority). Elsewhere (a node inside a test or a user's script) do nothing."""
    global _priority_taken
    from . import realtime
    if not _NODE_PROCESS or priority <= _priority_taken:
        return
    why = realtime.set_fifo(priority)
    if why is None:
        _priority_taken = priority
        node.get_logger().info(f"thread_priority {priority}: callbacks run under SCHED_FIFO")
    else:
        _priority_taken = priority          # asked once: the answer would not change
        node.get_logger().warning(f"thread_priority {priority}: {why}; callbacks run at normal priority")


class TickInputs:
    """Inputs a node reads only at its own tick: they need not wake it when they arrive.

    A formation node uses its poses and the leader's odometry once per 50 Hz tick, but each of
    them, arriving on its own, woke the process (on this 2-core VM a wake-up costs ~60 µs of CPU
    however little follows; docs/performance.md). ``add(sub)`` registers a subscription;
    :meth:`drain`, called first thing in the tick, runs the callbacks of everything that
    arrived since. On the standalone runtime the subscriptions are passive (not in the
    executor's wait set: an arrival wakes only Cyclone's receive thread) while ``enabled``;
    on rclpy, and when not enabled, the executor runs the callbacks on arrival as usual and
    ``drain`` finds nothing — the same inputs at the tick either way (lock-step: a tick's
    inputs were published before the /clock step that starts it).

    ``enabled=False`` keeps arrivals event-driven where the arrival time itself is measured
    (a node on a wall clock logs each pose's age when it arrives)."""

    def __init__(self, enabled: bool = True):
        self.enabled = enabled
        self.subs: list = []

    def add(self, sub):
        """Register ``sub`` (returned, so ``self.x = inputs.add(create_subscription(...))``)."""
        self.subs.append(sub)
        if self.enabled and hasattr(sub, "set_passive"):
            sub.set_passive(True)
        return sub

    def remove(self, sub) -> None:
        if sub in self.subs:
            self.subs.remove(sub)

    def drain(self) -> int:
        """Run the callbacks of every sample that arrived since the last drain; how many."""
        n = 0
        for s in list(self.subs):
            if getattr(s, "passive", False):
                n += s.drain()
        return n


def body_frame(node, configured: str) -> str:
    if configured:
        return configured
    ns = node.get_namespace().strip("/")
    return f"{ns}/base_link" if ns else "base_link"


def install_signal_handlers() -> None:
    """SIGTERM behaves like SIGINT (KeyboardInterrupt), so the launcher can stop nodes; never raised
    inside a C call that runs Python code (``tsquad_msgs_py.interrupts``)."""
    interrupts.install((signal.SIGINT, signal.SIGTERM))


def set_parent_death_signal() -> None:
    """Linux: get SIGTERM when the launcher dies (no orphans even if it is SIGKILLed)."""
    if not sys.platform.startswith("linux"):
        return
    try:
        import ctypes
        libc = ctypes.CDLL("libc.so.6", use_errno=True)
        libc.prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG
    except OSError:
        pass


def spin_bounded(nodes, executor, stop=lambda: False, step_s: float = 0.1) -> None:
    """Spin until shutdown/stop(); never waits longer than ``step_s`` so signals are seen.

    Before spinning, everything start-up built (modules, messages, gains, codecs) is moved out of
    the garbage collector's reach (``gc.freeze``): a full collection then walks only what the
    flight allocates, instead of stalling a node for tens of ms in the middle of a control step."""
    import gc

    from tsquad_msgs_py import runtime as rt
    for n in nodes:
        executor.add_node(n)
    gc.collect()
    gc.freeze()
    try:
        while rt.ok() and not stop():
            executor.spin_once(timeout_sec=step_s)
    finally:
        # back to normal collection before the nodes are destroyed: frozen objects are otherwise
        # finalized at interpreter exit in an order rclpy's Task.__del__ does not survive
        gc.unfreeze()


def run_node(factory, args=None, name: str = "node") -> int:
    """Body of every node executable's ``main``; returns the process exit code.

    0: stopped by SIGINT/SIGTERM or finished; 2: bad parameter/config at start-up
    (the error names it); 1: crashed.
    """
    from tsquad_msgs_py import runtime as rt

    from .params_file import ConfigError
    global _NODE_PROCESS
    _NODE_PROCESS = True
    lean_imports.install()
    install_signal_handlers()
    if os.environ.get("TSQUAD_PDEATHSIG", "") == "1":
        set_parent_death_signal()
    argv = list(sys.argv if args is None else args)
    try:
        rt.init(args=argv)
    except (ConfigError, RuntimeError) as exc:
        print(f"[FATAL] [{name}]: {exc}", file=sys.stderr, flush=True)
        return EXIT_CONFIG
    node = None
    code = 0
    try:
        try:
            node = factory()
        except ConfigError as exc:
            print(f"[FATAL] [{name}]: bad parameter or configuration, not starting: {exc}",
                  file=sys.stderr, flush=True)
            return EXIT_CONFIG
        ex = rt.SingleThreadedExecutor()
        spin_bounded([node], ex, stop=lambda: getattr(node, "finished", False))
        code = int(getattr(node, "exit_code", 0) or 0)
    except KeyboardInterrupt:
        code = 0
    finally:
        try:
            if node is not None:
                fin = getattr(node, "on_shutdown", None)
                if fin is not None:
                    fin()
                node.destroy_node()
        except Exception:
            pass
        rt.shutdown()
    return code


def spin_composed(factories, args=None, name: str = "composed", factories_fn=None) -> int:
    """Several nodes in one process on one executor (ROS 2 composition).

    ``factories``: callables building the nodes; or ``factories_fn()`` returning them
    (called after ``rt.init``, so it may read parameters)."""
    from tsquad_msgs_py import runtime as rt

    from .params_file import ConfigError
    global _NODE_PROCESS
    _NODE_PROCESS = True
    lean_imports.install()
    install_signal_handlers()
    if os.environ.get("TSQUAD_PDEATHSIG", "") == "1":
        set_parent_death_signal()
    rt.init(args=list(sys.argv if args is None else args))
    nodes = []
    try:
        try:
            if factories_fn is not None:
                factories = factories_fn()
            nodes = [f() for f in factories]
        except ConfigError as exc:
            print(f"[FATAL] [{name}]: bad parameter or configuration, not starting: {exc}",
                  file=sys.stderr, flush=True)
            return EXIT_CONFIG
        spin_bounded(nodes, rt.SingleThreadedExecutor())
    except KeyboardInterrupt:
        pass
    finally:
        for n in nodes:
            try:
                fin = getattr(n, "on_shutdown", None)     # as run_node: a plant's state record is closed
                if fin is not None:
                    fin()
                n.destroy_node()
            except Exception:
                pass
        rt.shutdown()
    return 0

