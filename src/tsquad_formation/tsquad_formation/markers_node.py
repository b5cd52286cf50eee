"""markers_node: one fleet-wide ``/markers`` (visualization_msgs/MarkerArray) for RViz / Foxglove.

At ``rate_hz``: a sphere per vehicle (leader red, followers blue), the desired formation
circle of radius R around the leader (LINE_STRIP, 64 segments) and each vehicle's trail
(LINE_STRIP of the last ``trail_length`` positions), all in ``world_frame``.
Subscribes to ``/quadK/pose`` (PoseStamped, ``dynamics_node``'s ``pose_rate_hz``, 50 Hz) of
every vehicle of the scenario: a 10 Hz drawing needs positions only, at half the messages of
the 100 Hz odometry.

It also publishes the fleet summary ``/fleet/poses`` (tf2_msgs/TFMessage, ``fleet_poses_rate_hz``,
10 Hz; one transform map -> quadK/base_link per vehicle, stamped with that vehicle's latest pose):
the low-rate view from which each ``formation_node`` picks the neighbours whose 50 Hz poses it
needs (``neighbour_set``; docs/graph.md "Formation inputs").
"""
from __future__ import annotations

import math
import sys

import numpy as np

from tsquad_msgs_py import convert
from tsquad_msgs_py import msg as M
from tsquad_msgs_py import runtime as rt
from tsquad_msgs_py.codec import stamped_reader, stamped_values
from tsquad_msgs_py.nodekit import (
    InputGate,
    TickInputs,
    Warner,
    create_read_subscription,
    finite_or_none,
    run_node,
    subsample_clock,
    take_thread_priority,
)
from tsquad_msgs_py.param_table import declare_table, watch_parameters

from .markers_params import MARKERS_PARAMS
from .scenario import declare_scenario

#: poses are taken best effort, depth 2 (a marker may skip a pose); one MarkerArray kept
POSE_DEPTH, MARKER_DEPTH = 2, 1


def _point(p):
    return M.Point(x=float(p[0]), y=float(p[1]), z=float(p[2]))


class MarkersNode(rt.Node):
    def __init__(self, node_name: str = "markers", **kw):
        super().__init__(node_name, **kw)
        v = self._init_parameters()
        self._init_topics_and_services(v)
        self._init_timers(v)

    def _init_parameters(self) -> dict:
        """The scenario and ``MARKERS_PARAMS``; the values."""
        self.sc = declare_scenario(self)
        v = declare_table(self, MARKERS_PARAMS)
        watch_parameters(self)
        self.trail, self.world_frame = v["trail_length"], v["world_frame"]
        # /fleet/poses picks the formation nodes' neighbours: a markers process starved by a saturated
        # SCHED_FIFO fleet fell seconds behind the clock, refused every pose as "in the future", and
        # each formation node fell back to all its neighbours (32 vehicles split: 0.5x real time
        # instead of 1.0x; docs/performance.md, 2026-12-22). Taken at the first tick, once flying.
        self.thread_priority = v["thread_priority"]
        return v

    def _init_topics_and_services(self, v: dict) -> None:
        """Every vehicle's pose, /markers and (at a rate > 0) /fleet/poses."""
        prefix = v["namespace_prefix"]
        self.gate = InputGate(Warner(self.get_logger()), self.world_frame, v["max_stamp_age_s"])
        n = self.sc.n_vehicles
        pose_qos = rt.QoSProfile(depth=POSE_DEPTH, reliability=rt.ReliabilityPolicy.BEST_EFFORT)
        self.latest = [None] * n
        self._pending: list[list] = [[] for _ in range(n)]   # taken, not yet older than the clock
        self.trails: list[list] = [[] for _ in range(n)]
        # only each vehicle's latest pose is kept: read at the tick, an arrival does not wake the node
        self.inputs = TickInputs()
        # each pose as (stamp, frame, its 7 values), read from the bytes (nodekit.create_read_subscription)
        read, values = stamped_reader("geometry_msgs/msg/PoseStamped"), stamped_values("geometry_msgs/msg/PoseStamped")
        for k in range(n):
            self.inputs.add(create_read_subscription(self, M.PoseStamped, f"{prefix}{k}/pose",
                                                     lambda got, k=k: self._pose(k, got), pose_qos, read, values))
        self.pub = self.create_publisher(M.MarkerArray, "/markers", rt.QoSProfile(depth=MARKER_DEPTH))
        if v["fleet_poses_rate_hz"] > 0:
            self._frames = [f"{prefix.strip('/')}{k}/base_link" for k in range(n)]
            self._summary = M.TFMessage()
            self.summary_pub = self.create_publisher(M.TFMessage, "/fleet/poses", rt.QoSProfile(depth=1))

    def _init_timers(self, v: dict) -> None:
        self.create_timer(1.0 / v["rate_hz"], self.tick)
        self._tick_n = 0
        if v["fleet_poses_rate_hz"] > 0:
            self.create_timer(1.0 / v["fleet_poses_rate_hz"], self.publish_summary)
        subsample_clock(self)           # poses are read at the ticks: /clock wakes it at its ticks only

    def _pose(self, k: int, got) -> None:
        stamp, frame, v, _ = got
        x = finite_or_none(convert.pose_values_to_position_euler, v)
        if self.gate.check_stamped(f"quad{k}/pose", frame, stamp, x, self.get_clock().now().nanoseconds) is None:
            self._pending[k].append((stamp, x[:3], x[3:]))

    def _take(self) -> None:
        """Each vehicle's newest pose stamped before now. A pose of the current step itself is
        left for the next read: whether it has arrived yet is a race (lock-step: it is published
        in answer to the same /clock step), and the summary feeds the formation nodes' choice of
        neighbours, which must not depend on it."""
        if self.thread_priority > 0:
            take_thread_priority(self, self.thread_priority)       # once per process
            self.thread_priority = 0
        self.inputs.drain()
        now = self.get_clock().now().nanoseconds
        for k, pend in enumerate(self._pending):
            if pend:
                old = [p for p in pend if p[0] < now]
                if old:
                    self.latest[k] = max(old, key=lambda p: p[0])
                pend[:] = [p for p in pend if p[0] >= now]

    def publish_summary(self) -> None:
        """``/fleet/poses``: one transform per vehicle with a pose so far, each with its pose's stamp."""
        self._take()
        have = [k for k, got in enumerate(self.latest) if got is not None]
        if not have:
            return
        if len(self._summary.transforms) != len(have):
            self._summary.transforms = [M.TransformStamped() for _ in have]
        for t, k in zip(self._summary.transforms, have):
            stamp, p, (phi, theta, psi) = self.latest[k]
            x = np.zeros(12)
            x[[6, 8, 10]], x[[0, 2, 4]] = p, (phi, theta, psi)
            convert.state_to_transform(x, stamp, self.world_frame, self._frames[k], msg=t)
        self.summary_pub.publish(self._summary)

    def _marker(self, ns: str, mid: int, mtype: int, stamp):
        m = M.Marker()
        m.header.frame_id = self.world_frame
        m.header.stamp = stamp
        m.ns, m.id, m.type, m.action = ns, mid, mtype, M.Marker.ADD
        m.pose.orientation.w = 1.0
        return m

    def tick(self) -> None:
        self._take()
        now = self.get_clock().now().nanoseconds
        stamp = convert.stamp_from_ns(now)
        for k, got in enumerate(self.latest):       # the trails grow whether anyone draws them or not
            if got is not None:
                tr = self.trails[k]
                tr.append(_point(got[1]))
                del tr[:-self.trail]
        if self.pub.get_subscription_count() == 0:
            return      # no viewer (RViz, a recording): nothing built; /markers keeps no history to miss
        arr = M.MarkerArray()
        markers = []
        for k, got in enumerate(self.latest):
            if got is None:
                continue
            p = got[1]
            tr = self.trails[k]
            s = self._marker("vehicles", k, M.Marker.SPHERE, stamp)
            s.pose.position = _point(p)
            s.scale.x = s.scale.y = s.scale.z = 0.3
            s.color = M.ColorRGBA(r=1.0, g=0.2, b=0.2, a=1.0) if k == 0 else M.ColorRGBA(r=0.2, g=0.4, b=1.0, a=1.0)
            markers.append(s)
            t = self._marker("trails", k, M.Marker.LINE_STRIP, stamp)
            t.scale.x = 0.03
            t.color = M.ColorRGBA(r=0.6, g=0.6, b=0.6, a=0.8)
            t.points = list(tr)
            markers.append(t)
        if self.latest[0] is not None:
            c = self._marker("formation_circle", 0, M.Marker.LINE_STRIP, stamp)
            p0 = self.latest[0][1]
            ang = np.linspace(0.0, 2 * math.pi, 65)
            c.points = [_point(p0 + self.sc.radius * np.array([math.cos(a), math.sin(a), 0.0])) for a in ang]
            c.scale.x = 0.02
            c.color = M.ColorRGBA(r=0.1, g=0.8, b=0.1, a=0.8)
            markers.append(c)
        arr.markers = markers
        self.pub.publish(arr)


def main(args=None) -> int:
    return run_node(MarkersNode, args, "markers_node")


if __name__ == "__main__":
    sys.exit(main())
