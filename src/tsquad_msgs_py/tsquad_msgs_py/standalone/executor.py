"""Executors for the standalone runtime: one Cyclone WaitSet over every subscription + timers.

``spin_once`` waits until a subscription has data, the next timer is due, the
executor is woken (guard condition) or the timeout expires, then runs every
ready callback.  Timers keep their phase (deadline += period), so a 1 kHz timer
averages exactly 1 kHz.
"""
from __future__ import annotations

import threading
import time

from ..future import Future

_MAX_WAIT_NS = 3_600 * 1_000_000_000


class SingleThreadedExecutor:
    def __init__(self, *, context=None):
        from cyclonedds.core import GuardCondition, WaitSet
        from . import _current_context
        self._context = context or _current_context()
        self._nodes: list = []
        self._ws = WaitSet(self._context.participant)
        self._guard = GuardCondition(self._context.participant)
        self._ws.attach(self._guard)
        self._attached: dict = {}
        self._generation = None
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
            for s in n.subscriptions:
                if s._reader is not None:
                    wanted[id(s)] = s
        for key in list(self._attached):
            if key not in wanted:
                try:
                    self._ws.detach(self._attached.pop(key)._condition)
                except Exception:
                    pass
        for key, s in wanted.items():
            if key not in self._attached:
                self._ws.attach(s._condition)
                self._attached[key] = s
        self._generation = gen

    # --- spinning ----------------------------------------------------------------------------
    def spin_once(self, timeout_sec: float | None = None) -> None:
        with self._lock:
            self._refresh()
            subs = list(self._attached.values())
            timers = [t for n in self._nodes for t in n.timers]
        wait_ns = _MAX_WAIT_NS if timeout_sec is None or timeout_sec < 0 else int(timeout_sec * 1e9)
        for t in timers:
            left = t.time_until_next_call()
            if left is not None and not t.clock.ros_time_is_active:
                wait_ns = min(wait_ns, max(left, 0))
            elif left is not None and left <= 0:
                wait_ns = 0
        if wait_ns > 0:
            self._ws.wait(wait_ns)
        if self._guard.read():
            self._guard.set(False)
        for s in subs:
            if s._reader is None:
                continue
            for msg in s.take():
                s.callback(msg)
        for t in timers:
            if t.is_ready():
                t._advance(t.clock.now_ns())
                t.callback()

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
