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

import math
import sys

from tsquad_msgs_py import convert
from tsquad_msgs_py import runtime as rt
from tsquad_msgs_py.nodekit import announce_matched, declare, require, run_node, subsample_clock

from . import reference_record
from .scenario import declare_scenario, leader_reference_accel

REF_DEPTH = 5


class LeaderNode(rt.Node):
    def __init__(self, node_name: str = "leader", **kw):
        super().__init__(node_name, **kw)
        from tsquad_msgs_py.msg import MultiDOFJointTrajectory
        self.sc = declare_scenario(self)
        rate = declare(self, "rate_hz", 50.0, "reference publication rate, Hz")
        self.world_frame = declare(self, "world_frame", "map", "frame_id of the reference")
        start = declare(self, "start_time_s", -1.0, "wall-clock mode: scenario t = 0 at this ROS time, s "
                        "(< 0: at the first tick); ignored on sim time (t = clock)")
        self.wait_for_start = declare(self, "wait_for_start", False, "wall-clock mode: hold t = 0 until "
                                      "start_time_s is set (in flight)")
        require(rate > 0 and math.isfinite(rate), "rate_hz", "must be > 0", self)
        self.sim_time = bool(self.get_parameter("use_sim_time").value)
        self.t0_ns = None if (self.sim_time or start < 0) else int(start * 1e9)
        if self.sim_time:
            self.t0_ns = 0
        self.add_on_set_parameters_callback(self._on_set)
        self.pub = self.create_publisher(MultiDOFJointTrajectory, "reference", rt.QoSProfile(depth=REF_DEPTH))
        announce_matched(self, [self.pub])          # what the launcher waits for after a restart
        self.create_timer(1.0 / rate, self.tick)
        subsample_clock(self)           # the time is read at the tick only: /clock wakes it at its ticks
        self.published = 0
        self.ref_record = reference_record.open_reference_record(
            declare(self, "reference_record", "", reference_record.HELP))
        self.get_logger().info(f"scenario '{self.sc.name}' ({self.sc.path}), {self.sc.duration:.1f} s, "
                               f"reference at {rate:g} Hz")

    def _on_set(self, params):
        for p in params:
            if p.name == "start_time_s" and not self.sim_time:
                if not (isinstance(p.value, (int, float)) and math.isfinite(p.value)):
                    return rt.SetParametersResult(successful=False, reason="start_time_s must be a finite number")
                self.t0_ns = int(p.value * 1e9) if p.value >= 0 else None
                self.get_logger().info(f"start time set: t = 0 at {p.value:.6f} s (wall clock)")
        return rt.SetParametersResult(successful=True)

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
