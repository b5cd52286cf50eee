"""Executors for the standalone runtime: one Cyclone WaitSet over every subscription + timers.

``spin_once`` waits until a subscription has data, the next timer is due, the
executor is woken (guard condition) or the timeout expires, then runs every
ready callback.  Timers keep their phase (deadline += period), so a 1 kHz timer
averages exactly 1 kHz.

Hot path (a 100 Hz node spends most of its CPU here): every subscription's read
condition is attached with its own key, ``dds_waitset_wait`` reports which ones
triggered, and only those readers are taken from (all their samples at once); the
lists of subscriptions and timers are rebuilt only when a node's endpoints change.

A stop signal arriving while callbacks run is raised when they are done (a stop-signal section,
``tsquad_msgs_py.interrupts``): a node stops between iterations, as on rclpy, never half-way
through a callback's publishes.
"""
from __future__ import annotations

import ctypes as ct
import threading
import time

from ..future import Future
from ..interrupts import SECTION, raise_pending
from . import dds_private
from .context import current

_MAX_WAIT_NS = 3_600 * 1_000_000_000


class SingleThreadedExecutor:
    def __init__(self, *, context=None):
        from cyclonedds.core import GuardCondition, WaitSet
        self._context = context or current()
        self._nodes: list = []
        self._ws = WaitSet(self._context.participant)
        self._guard = GuardCondition(self._context.participant)
        rc = dds_private.waitset_attach(self._ws, self._guard, 1)
        if rc < 0:
            raise RuntimeError(f"cannot attach the guard condition to the wait set ({rc})")
        self._attached: dict = {}      # key -> Subscription
        self._keys: dict = {}          # id(subscription) -> key
        self._next_key = 2             # 1 is the guard condition
        self._generation = None
        self._subs: list = []
        self._timers: list = []
        self._xs = (ct.c_void_p * 1)()
        self._lock = threading.RLock()
        self._shutdown = False
        self._context.executors.append(self)

    # --- nodes -------------------------------------------------------------------------------
    def add_node(self, node) -> bool:
        node = getattr(node, "_impl", node)
        with self._lock:
            if node in self._nodes:
                return False
            if node._executor is not None and node._executor is not self:
                raise RuntimeError(f"node {node.get_fully_qualified_name()} is already in another executor")
            self._nodes.append(node)
            node._executor = self
            self._generation = None
        node._sync_clock_reader()                 # use_sim_time's /clock reader, now its timers exist
        if getattr(node, "_parameter_services", None) is not None:
            node._parameter_services.start()      # ~/get_parameters ... (standalone/param_services.py)
        self.wake()
        return True

    def remove_node(self, node) -> None:
        node = getattr(node, "_impl", node)
        with self._lock:
            if node in self._nodes:
                self._nodes.remove(node)
                node._executor = None
                self._generation = None
        self.wake()

    def get_nodes(self):
        return [n._facade or n for n in self._nodes]

    def wake(self) -> None:
        self._guard.set(True)

    def _refresh(self):
        gen = tuple(n.generation for n in self._nodes) + (len(self._nodes),)
        if gen == self._generation:
            return
        wanted = {}
        for n in self._nodes:
            for s in (*n.subscriptions, *n.services, *n.clients):   # services: standalone/service.py
                if s._reader is not None and not getattr(s, "passive", False):
                    wanted[id(s)] = s
        for sid, key in list(self._keys.items()):
            s = self._attached[key]
            if sid not in wanted or wanted[sid] is not s or s._reader is None:
                try:
                    dds_private.waitset_detach(self._ws, s._condition)
                except Exception:
                    pass
                del self._keys[sid]
                del self._attached[key]
        for sid, s in wanted.items():
            if sid not in self._keys:
                key = self._next_key
                self._next_key += 1
                rc = dds_private.waitset_attach(self._ws, s._condition, key)
                if rc < 0:
                    raise RuntimeError(f"cannot attach {s.topic_name} to the wait set ({rc})")
                self._keys[sid] = key
                self._attached[key] = s
        self._subs = list(self._attached.values())
        self._timers = [t for n in self._nodes for t in n.timers]
        self._xs = (ct.c_void_p * (len(self._attached) + 1))()
        self._generation = gen

    # --- spinning ----------------------------------------------------------------------------
    def spin_once(self, timeout_sec: float | None = None) -> None:
        with self._lock:
            self._refresh()
            attached = self._attached
            timers = self._timers
            xs = self._xs
        wait_ns = _MAX_WAIT_NS if timeout_sec is None or timeout_sec < 0 else int(timeout_sec * 1e9)
        for t in timers:
            left = t.time_until_next_call()
            if left is not None and not t.clock.ros_time_is_active:
                if left < wait_ns:
                    wait_ns = left if left > 0 else 0
            elif left is not None and left <= 0:
                wait_ns = 0
        # which conditions triggered (a zero timeout polls)
        n = dds_private.waitset_wait(self._ws, xs, wait_ns)
        if n < 0:
            raise RuntimeError(f"dds_waitset_wait failed ({n})")
        ready = [xs[i] for i in range(min(n, len(xs)))]
        if n > len(xs):  # more triggered than the array holds (cannot happen: one slot per attachment)
            ready = list(attached)
        sec = SECTION
        sec.depth += 1
        try:
            for key in ready:
                if key == 1:
                    self._guard.set(False)
                    continue
                s = attached.get(key)
                if s is None or s._reader is None:
                    continue
                cb = s.callback
                for msg in s.take():
                    cb(msg)
            for t in timers:
                if t.is_ready():
                    t._advance(t.clock.now_ns())
                    t.callback()
        finally:
            sec.depth -= 1
            if sec.pending:
                raise_pending()

    def spin(self) -> None:
        while self._context.ok() and not self._shutdown:
            self.spin_once(None)

    def spin_until_future_complete(self, future: Future, timeout_sec: float | None = None) -> None:
        deadline = None if timeout_sec is None else time.monotonic() + timeout_sec
        if not future.done():
            future.add_done_callback(lambda _f: self.wake())
        while self._context.ok() and not self._shutdown and not future.done():
            left = None if deadline is None else deadline - time.monotonic()
            if left is not None and left <= 0:
                return
            self.spin_once(left)

    def shutdown(self, timeout_sec: float | None = None) -> bool:
        self._shutdown = True
        self.wake()
        for n in list(self._nodes):
            self.remove_node(n)
        if self in self._context.executors:
            self._context.executors.remove(self)
        return True


#: Callbacks run on the spinning thread; tsquad nodes need no parallel callbacks.
class MultiThreadedExecutor(SingleThreadedExecutor):
    def __init__(self, num_threads: int | None = None, *, context=None):
        super().__init__(context=context)
