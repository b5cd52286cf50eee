"""leader_node: publishes the leader's reference r_0(t) from a scenario file (thesis §5.4).

``reference`` (trajectory_msgs/MultiDOFJointTrajectory, one point: position, yaw
quaternion, world velocity, world acceleration) at ``rate_hz``, computed by
``tsquad_formation.scenario.leader_reference`` — the function the offline simulator
uses — at t = the node clock (sim time from the clock owner: t = 0 at the start of
the flight; wall clock: t = 0 at the first tick, or ``start_time_s`` if given). With
``wait_for_start`` the wall-clock leader publishes the t = 0 reference until ``start_time_s``
is set (``ros2 param set /quad0/leader start_time_s T``; ``tsquad launch --clock wall`` does it
once the graph is up, so every host's flight and the launcher's measurement share t = 0).
"""
from __future__ import annotations

import sys

from tsquad_msgs_py import convert
from tsquad_msgs_py import runtime as rt
from tsquad_msgs_py.nodekit import announce_matched, run_node, subsample_clock
from tsquad_msgs_py.param_table import declare_table, watch_parameters

from . import reference_record
from .leader_params import LEADER_PARAMS
from .scenario import declare_scenario, leader_reference_accel

REF_DEPTH = 5


class LeaderNode(rt.Node):
    def __init__(self, node_name: str = "leader", **kw):
        super().__init__(node_name, **kw)
        rate = self._init_parameters()
        self._init_topics_and_services()
        self._init_timers(rate)
        self.get_logger().info(f"scenario '{self.sc.name}' ({self.sc.path}), {self.sc.duration:.1f} s, "
                               f"reference at {rate:g} Hz")

    def _init_parameters(self) -> float:
        """The scenario and ``LEADER_PARAMS``; the rate."""
        self.sc = declare_scenario(self)
        v = declare_table(self, LEADER_PARAMS)
        watch_parameters(self, apply=self._start_time_set)
        self.world_frame, self.wait_for_start = v["world_frame"], v["wait_for_start"]
        self.sim_time = bool(self.get_parameter("use_sim_time").value)
        start = v["start_time_s"]
        self.t0_ns = 0 if self.sim_time else (None if start < 0 else int(start * 1e9))
        self.ref_record = reference_record.open_reference_record(v["reference_record"])
        return v["rate_hz"]

    def _init_topics_and_services(self) -> None:
        from tsquad_msgs_py.msg import MultiDOFJointTrajectory
        self.pub = self.create_publisher(MultiDOFJointTrajectory, "reference", rt.QoSProfile(depth=REF_DEPTH))
        announce_matched(self, [self.pub])          # what the launcher waits for after a restart
        self.published = 0

    def _init_timers(self, rate: float) -> None:
        self.create_timer(1.0 / rate, self.tick)
        subsample_clock(self)           # the time is read at the tick only: /clock wakes it at its ticks

    def _start_time_set(self, params) -> None:
        """After a set of ``start_time_s`` (wall clock; the table has checked it): scenario t = 0 then."""
        for p in params:
            if p.name == "start_time_s" and not self.sim_time:
                self.t0_ns = int(p.value * 1e9) if p.value >= 0 else None
                self.get_logger().info(f"start time set: t = 0 at {p.value:.6f} s (wall clock)")

    def tick(self) -> None:
        now = self.get_clock().now().nanoseconds
        if self.t0_ns is None and not self.wait_for_start:
            self.t0_ns = now
        t = max(0.0, (now - self.t0_ns) / 1e9) if self.t0_ns is not None else 0.0
        ref, acc = leader_reference_accel(self.sc, t)
        self.pub.publish(convert.reference_to_trajectory_bytes(ref, now, self.world_frame, accel=acc))
        self.published += 1
        if self.ref_record is not None:
            self.ref_record.write(now, ref, False)

    def destroy_node(self):
        if self.ref_record is not None:
            self.ref_record.close()
        return super().destroy_node()


def main(args=None) -> int:
    return run_node(LeaderNode, args, "leader_node")


if __name__ == "__main__":
    sys.exit(main())
