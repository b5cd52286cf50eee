"""controller_node: PDC–LQR (thesis eq. 4.5) of one quadrotor on its odometry and reference.

Runs on every ``odom`` message (so the control rate is the odometry rate, 100 Hz by
default; the command is held by the plant until the next one — ZOH):
``u = PDCController.control(x, x_ref)``, the same function the offline simulator calls,
published as ``cmd_wrench`` with the stamp of the odometry it answers.

Reference: the latest ``reference`` (trajectory_msgs/MultiDOFJointTrajectory, first
point) whose stamp is earlier than the odometry's (so a lock-step simulation is
deterministic).  Bad input is dropped with a rate-limited warning (NaN/inf, wrong
``frame_id``, stale stamp).  Fall-backs, each announced once and cleared when data
returns:

* no fresh reference for ``reference_timeout_s``: hold a hover at the position and
  yaw where the reference was lost (closed loop, zero velocity);
* no fresh odometry for ``odom_timeout_s``: the watchdog (``watchdog_rate_hz``)
  commands the level hover thrust u = (m g, 0, 0, 0) open loop.
"""
from __future__ import annotations

import sys

import numpy as np

from tsquad_msgs_py import convert
from tsquad_msgs_py import runtime as rt
from tsquad_msgs_py.msg import MultiDOFJointTrajectory, Odometry, WrenchStamped

from tsquad_dynamics.config import Fields
from tsquad_dynamics.dynamics_node import declare_quad_params
from tsquad_dynamics.graph_common import (InputGate, Warner, body_frame, declare, finite_or_none, require,
                                          run_node, stamp_ns)
from tsquad_dynamics.model import PSI, X, Y, Z

from .operating_points import load_operating_points
from .pdc import PDCController, controller_config_from_fields

ODOM_QOS = rt.QoSProfile(depth=5)
REF_QOS = rt.QoSProfile(depth=5)
CMD_QOS = rt.QoSProfile(depth=50)


def hold_reference(x: np.ndarray) -> np.ndarray:
    """Hover hold at the state's position and yaw: zero velocity, level attitude."""
    r = np.zeros(12)
    r[[X, Y, Z, PSI]] = x[[X, Y, Z, PSI]]
    return r


class ReferenceMailbox:
    """The last few (stamp, reference) pairs; pick the latest strictly before a time."""

    def __init__(self, depth: int = 8):
        self.items: list[tuple[int, np.ndarray]] = []
        self.depth = depth

    def put(self, stamp: int, ref: np.ndarray) -> None:
        self.items.append((stamp, ref))
        self.items.sort(key=lambda it: it[0])
        del self.items[:-self.depth]

    def before(self, t_ns: int):
        for stamp, ref in reversed(self.items):
            if stamp < t_ns:
                return stamp, ref
        return None


class ControllerLogic:
    """Everything the controller decides, without ROS (the offline graph simulation uses it)."""

    def __init__(self, ctrl: PDCController, reference_timeout_ns: int):
        self.ctrl = ctrl
        self.timeout_ns = reference_timeout_ns
        self.refs = ReferenceMailbox()
        self.hold = None       # the hold reference while holding

    def reference_for(self, x: np.ndarray, t_ns: int):
        """(x_ref, holding: bool) for the state x at time t."""
        got = self.refs.before(t_ns)
        if got is not None and t_ns - got[0] <= self.timeout_ns:
            self.hold = None
            return got[1], False
        if self.hold is None:
            self.hold = hold_reference(x)
        return self.hold, True

    def command(self, x: np.ndarray, t_ns: int):
        ref, holding = self.reference_for(x, t_ns)
        return self.ctrl.control(x[None, :], ref[None, :])[0], holding


def build_controller(node) -> PDCController:
    p = declare_quad_params(node)
    values = {
        "controller.Q_diag": declare(node, "controller.Q_diag", [10.0, 0.5, 10.0, 0.5, 50.0, 1.0, 6.0, 5.0, 6.0, 5.0,
                                                                 6.0, 5.0], "LQR Q diagonal (state order)"),
        "controller.R_diag": declare(node, "controller.R_diag", [1.0, 2.0, 2.0, 1000.0], "LQR R diagonal (u1..u4)"),
        "controller.min_cos_tilt": declare(node, "controller.min_cos_tilt", 0.2,
                                           "lower bound of cos(phi)cos(theta) in the thrust feed-forward"),
        "controller.rate_hz": declare(node, "controller.rate_hz", 1000.0,
                                      "control rate of the offline simulator (the node runs at the odom rate)"),
    }
    cfg = controller_config_from_fields(Fields(values, f"parameters of {node.get_fully_qualified_name()}"))
    ops = declare(node, "ops", "original", "operating-point set: original, uniform or a path (config/ops)")
    return PDCController(p, load_operating_points(ops), cfg)


class ControllerNode(rt.Node):
    def __init__(self, node_name: str = "controller", **kw):
        super().__init__(node_name, **kw)
        ctrl = build_controller(self)
        self.world_frame = declare(self, "world_frame", "map", "expected frame_id of odom and reference")
        self.body_frame = body_frame(self, declare(self, "body_frame", "", "frame_id of cmd_wrench "
                                                   "(default <ns>/base_link)"))
        max_age = declare(self, "max_stamp_age_s", 0.5, "inputs older than this are dropped, s (<=0: no check)")
        odom_timeout = declare(self, "odom_timeout_s", 0.1, "no odometry for this long: open-loop hover thrust, s")
        ref_timeout = declare(self, "reference_timeout_s", 0.3, "no reference for this long: hold hover, s")
        wd_rate = declare(self, "watchdog_rate_hz", 20.0, "rate of the odometry watchdog, Hz")
        require(odom_timeout > 0, "odom_timeout_s", "must be > 0", self)
        require(ref_timeout > 0, "reference_timeout_s", "must be > 0", self)
        require(wd_rate > 0, "watchdog_rate_hz", "must be > 0", self)
        self.logic = ControllerLogic(ctrl, int(ref_timeout * 1e9))
        self.p = ctrl.p
        self.odom_timeout_ns = int(odom_timeout * 1e9)
        self.warner = Warner(self.get_logger())
        self.odom_gate = InputGate(self.warner, self.world_frame, max_age)
        self.ref_gate = InputGate(self.warner, self.world_frame, max_age)
        self.last_odom_ns = None      # node-clock time of the last accepted odometry
        self.blind = False            # open-loop hover because odometry is missing
        self.holding = False
        self.hold_episodes = 0
        self.commands = 0
        self._cmd = WrenchStamped()
        self.cmd_pub = self.create_publisher(WrenchStamped, "cmd_wrench", CMD_QOS)
        self.create_subscription(Odometry, "odom", self.on_odom, ODOM_QOS)
        self.create_subscription(MultiDOFJointTrajectory, "reference", self.on_reference, REF_QOS)
        self.create_timer(1.0 / wd_rate, self.watchdog)
        self.get_logger().info(f"PDC-LQR with {ctrl.ops.size} local models ({ctrl.ops.name}), "
                               f"max Re eig(A-BK) = {ctrl.closed_loop_max_real_eig:.3f} 1/s")

    def _now(self) -> int:
        return self.get_clock().now().nanoseconds

    def on_reference(self, msg) -> None:
        ref = finite_or_none(convert.trajectory_to_reference, msg)
        if self.ref_gate.check(self.resolve_topic_name("reference"), msg.header, ref, self._now()) is not None:
            return
        self.logic.refs.put(stamp_ns(msg.header), ref)

    def on_odom(self, msg) -> None:
        x = finite_or_none(convert.odometry_to_state, msg)
        if self.odom_gate.check(self.resolve_topic_name("odom"), msg.header, x, self._now()) is not None:
            return
        t = stamp_ns(msg.header)
        self.last_odom_ns = self._now()
        if self.blind:
            self.blind = False
            self.get_logger().info("odometry is back: closed-loop control resumed")
        u, holding = self.logic.command(x, t)
        if holding != self.holding:
            self.holding = holding
            if holding:
                self.hold_episodes += 1
                h = self.logic.hold
                self.warner.warn("hold", f"no fresh reference on {self.resolve_topic_name('reference')}: holding "
                                 f"hover at ({h[X]:.2f}, {h[Y]:.2f}, {h[Z]:.2f}) m, yaw {h[PSI]:.2f} rad")
            else:
                self.warner.warn("resume", "reference is back: tracking it again", level="info")
        self.publish(u, t)

    def publish(self, u, t_ns: int) -> None:
        convert.command_to_wrench(u, self.p.l, t_ns, self.body_frame, msg=self._cmd)
        self.cmd_pub.publish(self._cmd)
        self.commands += 1

    def watchdog(self) -> None:
        now = self._now()
        if self.last_odom_ns is None:
            return          # not started yet: nothing to command (the plant waits for a first command)
        if now - self.last_odom_ns > self.odom_timeout_ns:
            if not self.blind:
                self.blind = True
                self.get_logger().warning(
                    f"no fresh odometry on {self.resolve_topic_name('odom')} for "
                    f"{(now - self.last_odom_ns) / 1e9:.2f} s: commanding level hover thrust (open loop)")
            self.publish(np.array([self.p.m * self.p.g, 0.0, 0.0, 0.0]), now)


def main(args=None) -> int:
    return run_node(ControllerNode, args, "controller_node")


if __name__ == "__main__":
    sys.exit(main())
