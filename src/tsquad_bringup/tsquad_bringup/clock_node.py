"""clock_node: the simulation's clock owner — publishes ``/clock`` (rosgraph_msgs/Clock).

Sim time advances in steps of ``1/rate_hz`` (the control/odom period, 10 ms by
default) from t = 0, paced to ``real_time_factor`` × the wall clock (0: as fast as
the graph can go).  With ``lockstep`` the next step is published only once every
topic of ``lockstep_topics`` (the vehicles' ``cmd_wrench``) has answered the current
one (a message stamped ≥ t) and every topic of ``lockstep_reference_topics`` (the formation
and leader references, at their own period: ``tsquad_bringup.graph.lockstep``) its latest, or after
``lockstep_timeout_s`` of wall time (counted
and reported as a late step; the topics that did not answer are dropped from the lock-step
set — a dead or frozen vehicle does not stall the fleet — and re-added when they answer a
step again, or at the step after a hold: ``tsquad_bringup.graph.lockstep``).  So a loaded machine slows the
simulation down instead
of breaking it, and the multi-process graph computes the same numbers as the offline
graph simulation (``tsquad_bringup.graph.metrics``).

Before the first step it waits (event-driven) until ``expect_clock_subscribers``
readers of /clock and a publisher on every lock-step topic are matched.  It stops
after ``duration_s`` (0: never) with exit code 0.
"""
from __future__ import annotations

import sys
import time
from functools import partial

from tsquad_bringup.clock_params import CLOCK_PARAMS
from tsquad_bringup.graph.lockstep import LockstepSet
from tsquad_msgs_py import msg as M
from tsquad_msgs_py import runtime as rt
from tsquad_msgs_py.clock_stamps import source_stamp
from tsquad_msgs_py.codec import header_stamp_ns
from tsquad_msgs_py.events import event
from tsquad_msgs_py.nodekit import create_read_subscription, require, stamp_ns, take_thread_priority
from tsquad_msgs_py.param_table import declare_table, watch_parameters

CLOCK_QOS = rt.QoSProfile(depth=10)


class ClockNode(rt.Node):
    def __init__(self, node_name: str = "clock", **kw):
        super().__init__(node_name, **kw)
        self._init_topics_and_services(*self._init_parameters())
        self.k = 0
        self.late_steps = 0
        self.finished = False
        self.exit_code = 0
        self.wall_start = None

    def _init_parameters(self) -> tuple:
        """``CLOCK_PARAMS``, the lock-step set they describe; the (command, reference) topics."""
        v = declare_table(self, CLOCK_PARAMS)
        watch_parameters(self)
        self.rtf, self.duration, self.lockstep = v["real_time_factor"], v["duration_s"], v["lockstep"]
        self.timeout, self.first_timeout = v["lockstep_timeout_s"], v["first_step_timeout_s"]
        self.expect_subs, self.discovery_timeout = v["expect_clock_subscribers"], v["discovery_timeout_s"]
        self.pause_timeout, self.thread_priority = v["pause_timeout_s"], v["thread_priority"]
        self.step_ns = int(round(1e9 / v["rate_hz"]))
        topics = [t for t in v["lockstep_topics"] if t]
        refs = [t for t in v["lockstep_reference_topics"] if t]
        ref_periods = list(v["lockstep_reference_periods_s"])
        periods = [int(round(p * 1e9)) for p in ref_periods if p > 0]
        require(len(periods) == len(refs), "lockstep_reference_periods_s", "needs one period > 0 per topic of "
                f"lockstep_reference_topics ({len(refs)}), got {ref_periods}", self)
        require(all(p % self.step_ns == 0 for p in periods), "lockstep_reference_periods_s",
                f"each must be a whole multiple of the step ({self.step_ns / 1e9:g} s), got {ref_periods}", self)
        self.set = LockstepSet(topics, dict(zip(refs, periods)), self.step_ns)
        self.answered = self.set.answered
        self.pause_k = {int(round(p * 1e9 / self.step_ns)) for p in v["pause_at_s"] if p >= 0}
        self.resumed = -1
        return topics, refs

    def _init_topics_and_services(self, topics: list, refs: list) -> None:
        """The answers' stamps (cmd_wrench, references), /clock and /clock_resume (with pauses)."""
        self.subs = []
        # only the stamps matter here: read from the serialized header, the rest not decoded
        for kind, names in ((M.WrenchStamped, topics), (M.MultiDOFJointTrajectory, refs)):
            read = partial(header_stamp_ns, type_name=kind.__name__)
            for t in names:
                self.subs.append(create_read_subscription(
                    self, kind, t, lambda stamp, k=t: self.set.answer(k, stamp), rt.QoSProfile(depth=10),
                    read, lambda m: stamp_ns(m.header)))
        self.topics = self.set.topics
        self.pub = self.create_publisher(M.Clock, "/clock", CLOCK_QOS)
        # each tick's DDS source timestamp climbs a staircase that lets a reader keep only the ticks
        # its timers need (tsquad_msgs_py.clock_stamps); from the wall time now, so a restarted clock
        # stamps after this one
        self._publish_at = getattr(self.pub, "publish_at", None)
        self._stamp_anchor = time.time_ns()
        if self.pause_k:
            self.create_subscription(M.Clock, "/clock_resume", self._resume, rt.QoSProfile(depth=10))

    def _resume(self, msg) -> None:
        self.resumed = max(self.resumed, msg.clock.sec * 1_000_000_000 + msg.clock.nanosec)

    def _pause(self, t: int, executor) -> None:
        """Hold step t until /clock_resume says go (at most pause_timeout_s); the wall pacing shifts by
        the pause, so the flight does not rush afterwards."""
        t0 = time.monotonic()
        while rt.ok() and self.resumed < t and time.monotonic() - t0 < self.pause_timeout:
            executor.spin_once(timeout_sec=0.05)
        if self.resumed < t:
            self.get_logger().warning(f"pause at t = {t / 1e9:.2f} s: no resume after {self.pause_timeout:g} s; "
                                      "going on")
        self.wall_start += time.monotonic() - t0

    def wait_for_graph(self) -> bool:
        deadline = time.monotonic() + self.discovery_timeout
        ok = True
        if self.expect_subs > 0:
            ok = self.pub.wait_for_subscribers(self.expect_subs, max(0.0, deadline - time.monotonic()))
        for s in self.subs:
            ok = ok and s.wait_for_publishers(1, max(0.0, deadline - time.monotonic()))
        return ok

    def publish_step(self) -> int:
        t = self.k * self.step_ns
        msg = M.Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(t, 1_000_000_000)
        if self._publish_at is not None:        # the standalone runtime: readers subsample by stamp
            self._publish_at(msg, source_stamp(self._stamp_anchor, t))
        else:
            self.pub.publish(msg)
        return t

    def run(self, executor) -> None:
        """The flight: wait for the graph, then each step published, its pause held, its answers
        awaited (lock-step) and its wall time paced, until ``duration_s``."""
        if not self.wait_for_graph():
            self.get_logger().error("the graph did not come up (missing /clock readers or command publishers)")
            self.exit_code = 1
            self.finished = True
            return
        self._start()
        end_k = int(round(self.duration * 1e9 / self.step_ns)) if self.duration > 0 else None
        after_hold = None           # the topics dropped before the last hold
        while rt.ok():
            t = self.publish_step()
            if end_k is not None and self.k >= end_k:
                break
            self._readmit(t, after_hold)
            after_hold = self._hold(t, executor)
            if self.lockstep and self.topics:
                self._await_answers(t, executor)
            self.k += 1
            self._pace(executor)
        wall = time.monotonic() - self.wall_start
        self.get_logger().info(f"done: {self.k * self.step_ns / 1e9:.2f} s sim in {wall:.2f} s wall "
                               f"(rtf {self.k * self.step_ns / 1e9 / max(wall, 1e-9):.2f}), "
                               f"{self.late_steps} late steps")
        self.finished = True

    def _start(self) -> None:
        """The start of sim time: said, the priority taken, the wall pacing from now."""
        self.get_logger().info(f"graph ready: starting sim time (step {self.step_ns / 1e6:g} ms, "
                               f"rtf {self.rtf:g}, lockstep {'on' if self.lockstep else 'off'})")
        # the clock is a link of the lock-step chain (step -> plants -> controllers -> clock): it takes
        # the chain's priority when the flight starts, unless it runs free (no lock-step, unpaced),
        # where it never sleeps and would hold a core under SCHED_FIFO
        if self.thread_priority > 0:
            if self.lockstep or self.rtf > 0:
                take_thread_priority(self, self.thread_priority)
            else:
                self.get_logger().info(f"thread_priority {self.thread_priority}: not taken (a free-running clock "
                                       "never sleeps); normal priority")
        self.wall_start = time.monotonic()

    def _readmit(self, t: int, after_hold) -> None:
        """After a hold, the vehicles dropped before it are waited for from this step on (lockstep
        module doc); otherwise a dropped one is back after READMIT_STEPS answers."""
        if not (self.lockstep and self.topics):
            return
        back = self.set.readmit_all(after_hold) if after_hold else self.set.readmit(t - self.step_ns)
        for topic in back:
            self.get_logger().info(event(t, "lockstep_readmit", topic, "waited for again after the hold"
                                         if after_hold else "answers again: back in lock-step"))

    def _hold(self, t: int, executor):
        """Step ``t`` held if a pause is planned there (``_pause``); the topics dropped before, or None."""
        if self.k not in self.pause_k:
            return None
        dropped = self.set.dropped if self.lockstep and self.topics else []
        self._pause(t, executor)
        return dropped

    def _await_answers(self, t: int, executor) -> None:
        """Spin until every lock-step topic has answered step ``t``, or ``lockstep_timeout_s`` (the
        late ones dropped). The first step waits longer and is re-sent every 0.1 s: a /clock reader
        can have matched this writer on our side before its own side has matched us, and would miss
        a single t = 0 (nodes ignore a repeated step, so re-sending is harmless). It waits for the
        compiled code the plants and controllers load before answering (a cold numba cache compiles
        for seconds; a 5 s limit once dropped every vehicle and the flight raced unsynchronised)."""
        first = self.k == 0
        wait = max(self.timeout, self.first_timeout) if first else self.timeout
        limit = time.monotonic() + wait
        resend = time.monotonic() + 0.1
        say_at = time.monotonic() + 5.0
        while rt.ok() and self.set.waiting_for(t):
            if first and time.monotonic() >= resend:
                self.publish_step()
                resend = time.monotonic() + 0.1
            if first and time.monotonic() >= say_at:
                say_at = float("inf")
                self.get_logger().info(f"step t = 0: still waiting for {self.set.waiting_for(t)} "
                                       "(loading compiled code?)")
            left = limit - time.monotonic()
            if left <= 0:
                self._late(t, wait)
                break
            executor.spin_once(timeout_sec=min(left, 0.05))
        if first:       # pace from the answered first step, as after a pause (no rush to catch up)
            self.wall_start = time.monotonic()

    def _late(self, t: int, wait: float) -> None:
        """Step ``t`` unanswered after ``wait`` s: counted, the silent topics dropped from lock-step."""
        self.late_steps += 1
        late = self.set.drop_late(t)
        if self.late_steps in (1, 10, 100, 1000):
            self.get_logger().warning(f"step t = {t / 1e9:.2f} s: no answer on {late} after "
                                      f"{wait:g} s; advancing ({self.late_steps} late)")
        for topic in late:
            self.get_logger().warning(event(t, "lockstep_drop", topic, f"silent for {self.timeout:g} s "
                                            "(wall): dropped from lock-step, the fleet flies on"))

    def _pace(self, executor) -> None:
        """Spin until step ``k`` is due at ``real_time_factor`` (unpaced: one spin without waiting)."""
        if self.rtf > 0:
            due = self.wall_start + self.k * self.step_ns / 1e9 / self.rtf
            while rt.ok():
                left = due - time.monotonic()
                if left <= 0:
                    break
                executor.spin_once(timeout_sec=left)
        else:
            executor.spin_once(timeout_sec=0)


def main(args=None) -> int:
    from tsquad_msgs_py import nodekit as gc

    def factory():
        node = ClockNode()
        ex = rt.SingleThreadedExecutor()
        ex.add_node(node)
        try:
            node.run(ex)
        finally:
            ex.remove_node(node)
        return node

    return gc.run_node(factory, args, "clock_node")


if __name__ == "__main__":
    sys.exit(main())
