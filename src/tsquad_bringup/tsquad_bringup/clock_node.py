"""clock_node: the simulation's clock owner — publishes ``/clock`` (rosgraph_msgs/Clock).

Sim time advances in steps of ``1/rate_hz`` (the control/odom period, 10 ms by
default) from t = 0, paced to ``real_time_factor`` × the wall clock (0: as fast as
the graph can go).  With ``lockstep`` the next step is published only once every
topic of ``lockstep_topics`` (the vehicles' ``cmd_wrench``) has answered the current
one (a message stamped ≥ t) and every topic of ``lockstep_reference_topics`` (the formation
and leader references, at their own period: ``tsquad_bringup.lockstep``) its latest, or after
``lockstep_timeout_s`` of wall time (counted
and reported as a late step; the topics that did not answer are dropped from the lock-step
set — a dead or frozen vehicle does not stall the fleet — and re-added when they answer a
step again, or at the step after a hold: ``tsquad_bringup.lockstep``).  So a loaded machine slows the
simulation down instead
of breaking it, and the multi-process graph computes the same numbers as the offline
graph simulation (``tsquad_bringup.graph_metrics``).

Before the first step it waits (event-driven) until ``expect_clock_subscribers``
readers of /clock and a publisher on every lock-step topic are matched.  It stops
after ``duration_s`` (0: never) with exit code 0.
"""
from __future__ import annotations

import sys
import time
from functools import partial

from tsquad_bringup.graph.lockstep import LockstepSet
from tsquad_msgs_py import msg as M
from tsquad_msgs_py import runtime as rt
from tsquad_msgs_py.clock_stamps import source_stamp
from tsquad_msgs_py.codec import header_stamp_ns
from tsquad_msgs_py.events import event
from tsquad_msgs_py.nodekit import (
    WARM_WAIT_S,
    create_read_subscription,
    declare,
    declare_thread_priority,
    require,
    stamp_ns,
    take_thread_priority,
)

CLOCK_QOS = rt.QoSProfile(depth=10)


class ClockNode(rt.Node):
    def __init__(self, node_name: str = "clock", **kw):
        super().__init__(node_name, **kw)
        rate = declare(self, "rate_hz", 100.0, "sim-time step rate, Hz (step = 1/rate_hz)")
        self.rtf = declare(self, "real_time_factor", 1.0, "sim seconds per wall second (0: unpaced)")
        self.duration = declare(self, "duration_s", 0.0, "stop after this much sim time, s (0: never)")
        self.lockstep = declare(self, "lockstep", True, "wait for every lock-step topic before the next step")
        topics = declare(self, "lockstep_topics", [""], "topics (WrenchStamped) that answer each step")
        refs = declare(self, "lockstep_reference_topics", [""], "topics (MultiDOFJointTrajectory: the "
                       "formation and leader references) that answer at their own period")
        ref_periods = declare(self, "lockstep_reference_periods_s", [0.0], "their periods, s (whole "
                              "multiples of the step), one per topic")
        self.timeout = declare(self, "lockstep_timeout_s", 1.0, "wall time to wait for a late answer, s; "
                               "a topic still silent then is dropped from lock-step until it answers again")
        self.first_timeout = declare(self, "first_step_timeout_s", WARM_WAIT_S + 10.0, "wall time the first "
                                     "step waits for its answers, s: each plant and controller loads its compiled "
                                     f"code first (at most {WARM_WAIT_S:g} s each, on a cold numba cache)")
        self.expect_subs = declare(self, "expect_clock_subscribers", 0, "wait for this many /clock readers")
        self.discovery_timeout = declare(self, "discovery_timeout_s", 30.0, "give up waiting for them, s")
        pauses = declare(self, "pause_at_s", [-1.0], "sim times (s) at which to hold the clock until a Clock "
                         "message >= that time on /clock_resume (the launcher injecting a fault); < 0: none")
        self.pause_timeout = declare(self, "pause_timeout_s", 180.0, "wall time to hold a pause at most, s")
        self.thread_priority = declare_thread_priority(self)
        require(rate > 0, "rate_hz", "must be > 0", self)
        require(self.rtf >= 0, "real_time_factor", "must be >= 0", self)
        self.step_ns = int(round(1e9 / rate))
        self.topics = [t for t in topics if t]
        refs = [t for t in refs if t]
        periods = [int(round(p * 1e9)) for p in ref_periods if p > 0]
        require(len(periods) == len(refs), "lockstep_reference_periods_s", "needs one period > 0 per topic of "
                f"lockstep_reference_topics ({len(refs)}), got {list(ref_periods)}", self)
        require(all(p % self.step_ns == 0 for p in periods), "lockstep_reference_periods_s",
                f"each must be a whole multiple of the step ({self.step_ns / 1e9:g} s), got {list(ref_periods)}", self)
        periodic = dict(zip(refs, periods))
        self.set = LockstepSet(self.topics, periodic, self.step_ns)
        self.answered = self.set.answered
        self.subs = []
        # only the stamps matter here: read from the serialized header, the rest not decoded
        for kind, topics in ((M.WrenchStamped, self.topics), (M.MultiDOFJointTrajectory, refs)):
            read = partial(header_stamp_ns, type_name=kind.__name__)
            for t in topics:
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
        self.pause_k = {int(round(p * 1e9 / self.step_ns)) for p in pauses if p >= 0}
        self.resumed = -1
        if self.pause_k:
            self.create_subscription(M.Clock, "/clock_resume", self._resume, rt.QoSProfile(depth=10))
        self.k = 0
        self.late_steps = 0
        self.finished = False
        self.exit_code = 0
        self.wall_start = None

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
        if not self.wait_for_graph():
            self.get_logger().error("the graph did not come up (missing /clock readers or command publishers)")
            self.exit_code = 1
            self.finished = True
            return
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
        end_k = int(round(self.duration * 1e9 / self.step_ns)) if self.duration > 0 else None
        after_hold = None           # the topics dropped before the last hold
        while rt.ok():
            t = self.publish_step()
            if end_k is not None and self.k >= end_k:
                break
            if self.lockstep and self.topics:
                # after a hold, the vehicles dropped before it are waited for from this step on
                # (lockstep module doc); otherwise a dropped one is back after READMIT_STEPS answers
                back = self.set.readmit_all(after_hold) if after_hold else self.set.readmit(t - self.step_ns)
                for topic in back:
                    self.get_logger().info(event(t, "lockstep_readmit", topic,
                                                 "waited for again after the hold" if after_hold
                                                 else "answers again: back in lock-step"))
            after_hold = None
            if self.k in self.pause_k:
                dropped = self.set.dropped if self.lockstep and self.topics else []
                self._pause(t, executor)
                after_hold = dropped
            if self.lockstep and self.topics:
                # The first step waits longer and is re-sent every 0.1 s: a /clock reader can have
                # matched this writer on our side before its own side has matched us, and would
                # miss a single t = 0 (nodes ignore a repeated step, so re-sending is harmless).
                # It waits for the compiled code the plants and controllers load before answering
                # (a cold numba cache compiles for seconds; a 5 s limit once dropped every vehicle
                # and the flight raced unsynchronised).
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
                        self.late_steps += 1
                        late = self.set.drop_late(t)
                        if self.late_steps in (1, 10, 100, 1000):
                            self.get_logger().warning(f"step t = {t / 1e9:.2f} s: no answer on {late} after "
                                                      f"{wait:g} s; advancing ({self.late_steps} late)")
                        for topic in late:
                            self.get_logger().warning(event(t, "lockstep_drop", topic, f"silent for {self.timeout:g} s "
                                                            "(wall): dropped from lock-step, the fleet flies on"))
                        break
                    executor.spin_once(timeout_sec=min(left, 0.05))
                if first:       # pace from the answered first step, as after a pause (no rush to catch up)
                    self.wall_start = time.monotonic()
            self.k += 1
            if self.rtf > 0:
                due = self.wall_start + self.k * self.step_ns / 1e9 / self.rtf
                while rt.ok():
                    left = due - time.monotonic()
                    if left <= 0:
                        break
                    executor.spin_once(timeout_sec=left)
            else:
                executor.spin_once(timeout_sec=0)
        wall = time.monotonic() - self.wall_start
        self.get_logger().info(f"done: {self.k * self.step_ns / 1e9:.2f} s sim in {wall:.2f} s wall "
                               f"(rtf {self.k * self.step_ns / 1e9 / max(wall, 1e-9):.2f}), "
                               f"{self.late_steps} late steps")
        self.finished = True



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
