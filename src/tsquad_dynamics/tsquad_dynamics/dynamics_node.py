"""dynamics_node: one simulated quadrotor (thesis eq. 3.2 with rotor saturation, or the T-S model).

Integrates the plant at ``physics_rate_hz`` (RK4, ``physics_rate_hz / odom_rate_hz``
sub-steps per tick) with the latest command held (ZOH), and publishes the state at
``odom_rate_hz`` as ``odom`` (nav_msgs/Odometry: pose in ``world_frame``, twist in the
body frame ``<ns>/base_link``, REP-105), and ``pose`` (geometry_msgs/PoseStamped) at
``pose_rate_hz`` (a whole divisor of the odom rate; 50 Hz: every other tick), on the
tick *just before* each multiple of the pose period (stamps 10, 30, 50 … ms at 50 Hz),
so a formation node ticking at t = k·20 ms finds the fleet's positions of t − 10 ms —
what it read from the 100 Hz odometry before, at half the messages.

Time: with ``use_sim_time`` the node ticks on ``/clock`` (every multiple of the odom
period, starting at t = 0, so a lock-step clock owner makes the run deterministic);
otherwise on a wall-clock timer.  Before the first command arrives the vehicle is
frozen at its initial state (``wait_for_command``), so a fleet started process by
process does not fall while the controllers come up.

Topics (relative, so ``-r __ns:=/quadK`` places them):
  sub ``cmd_wrench`` geometry_msgs/WrenchStamped (u1 = force.z [N], torque = l·(u2,u3,u4) [N m])
  pub ``odom`` nav_msgs/Odometry (odom_rate_hz), ``pose`` geometry_msgs/PoseStamped (pose_rate_hz)
"""
from __future__ import annotations

import math
import sys
import time

import numpy as np

from tsquad_msgs_py import convert
from tsquad_msgs_py import runtime as rt
from tsquad_msgs_py.msg import Clock, Odometry, PoseStamped, WrenchStamped

from tsquad_dynamics import compiled, model
from tsquad_dynamics.config import Fields
from tsquad_dynamics.graph_common import (InputGate, Warner, body_frame, declare, finite_or_none, require,
                                          run_node, stamp_ns)
from tsquad_dynamics.integrate import rk4_step
from tsquad_dynamics.params import _KEYS as QUAD_KEYS
from tsquad_dynamics.params import QuadParams, params_from_fields

#: QoS of the published state: reliable so both reliable (recorder) and best-effort
#: (controller) subscribers match; keep-last 50 (a slow recorder loses nothing), volatile.
STATE_QOS = rt.QoSProfile(depth=50)
#: command subscription: reliable, keep-last 1 (only the latest command matters).
CMD_QOS = rt.QoSProfile(depth=1)


# --- the held-input plant step: tsquad_dynamics.compiled.held_rk4 (eq. 3.2, numba), or numpy
NUMBA = compiled.AVAILABLE


class HeldInputPlant:
    """One vehicle's plant, advanced with a command held over the interval (ZOH).

    ``set_command(u)`` applies the actuator saturation once (``model.saturate``);
    ``advance(x, dt, n)`` takes ``n`` RK4 steps of ``dt``.  ``plant``: ``nonlinear``
    (compiled when numba is present, else ``rk4_step`` + ``model.derivatives``) or
    ``ts`` (the T-S model of the controller's operating points, numpy).
    The offline reference simulation of the graph (``graph_metrics``) uses this class
    too, so graph and offline integrate the same equations the same way.
    """

    def __init__(self, p: QuadParams, plant: str = "nonlinear", ops: str = "original", backend: str = "auto"):
        if plant not in ("nonlinear", "ts"):
            raise ValueError(f"plant must be 'nonlinear' or 'ts', got {plant!r}")
        self.p = p
        self.plant = plant
        self.ts = None
        if plant == "ts":
            # The T-S matrices come from the exact linearisation in tsquad_controller
            # (imported lazily: tsquad_controller depends on this package).
            from tsquad_controller.linearize import ts_model  # dep-check: ignore (tsquad_controller depends on us)
            from tsquad_controller.operating_points import load_operating_points  # dep-check: ignore (cycle)
            self.ts = ts_model(load_operating_points(ops), p)
        self.backend = ("numba" if NUMBA and plant == "nonlinear" else "numpy") if backend == "auto" else backend
        if self.backend == "numba" and not (NUMBA and plant == "nonlinear"):
            raise ValueError("the numba backend needs numba and the nonlinear plant")
        self.pp = compiled.pack_params(p)
        self.u_applied = np.zeros(4)
        self.omega_r = 0.0
        self.set_command(model.hover_input(np.zeros(12), p))

    def set_command(self, u) -> None:
        ua, om = model.saturate(np.asarray(u, dtype=float).reshape(4), self.p)
        self.u_applied = np.ascontiguousarray(ua, dtype=float)
        self.omega_r = float(om)

    def advance(self, x: np.ndarray, dt: float, n: int) -> np.ndarray:
        x = np.ascontiguousarray(x, dtype=float)
        if n <= 0:
            return x.copy()
        if self.backend == "numba":
            out = np.empty(12)
            compiled.held_rk4(x, self.u_applied, self.omega_r, float(dt), int(n), self.pp, out)
            return out
        if self.plant == "ts":
            fun = lambda s: self.ts.f(s[None, :], self.u_applied[None, :])[0]  # noqa: E731
        else:
            fun = lambda s: model.derivatives(s, self.u_applied, self.omega_r, self.p)  # noqa: E731
        for _ in range(int(n)):
            x = rk4_step(fun, x, dt)
        return x


def declare_quad_params(node) -> QuadParams:
    """Declare ``quad.*`` (defaults: thesis Table 3.4 + SPEC §2) and validate them.

    Values normally come from ``--params-file config/quadrotor.yaml``; a bad one
    raises ConfigError naming the parameter."""
    defaults = QuadParams()
    values = {}
    for key, attr in QUAD_KEYS.items():
        values[key] = declare(node, key, float(getattr(defaults, attr)), f"quadrotor parameter {attr} (SI)")
    return params_from_fields(Fields(values, f"parameters of {node.get_fully_qualified_name()}"))


class DynamicsNode(rt.Node):
    def __init__(self, node_name: str = "dynamics", **kw):
        super().__init__(node_name, **kw)
        self.p = declare_quad_params(self)
        plant = declare(self, "plant", "nonlinear", "plant model: nonlinear (eq. 3.2) or ts (eq. 3.13)")
        ops = declare(self, "ops", "original", "operating-point set of the ts plant")
        self.physics_rate = declare(self, "physics_rate_hz", 500.0, "RK4 integration rate, Hz")
        self.odom_rate = declare(self, "odom_rate_hz", 100.0, "odom/pose publication (tick) rate, Hz")
        pose_rate = declare(self, "pose_rate_hz", 50.0, "pose publication rate, Hz (a whole divisor of "
                            "odom_rate_hz; published on the tick before each multiple of its period)")
        init_pos = declare(self, "initial_position", [0.0, 0.0, 0.0], "initial position (x, y, z), m, world frame")
        init_yaw = declare(self, "initial_yaw", 0.0, "initial yaw, rad")
        self.world_frame = declare(self, "world_frame", "map", "frame_id of odom/pose (world-fixed ENU)")
        self.body_frame = body_frame(self, declare(self, "body_frame", "", "child_frame_id of odom and frame_id "
                                                   "of cmd_wrench (default <ns>/base_link)"))
        max_age = declare(self, "max_stamp_age_s", 0.5, "commands older than this are dropped, s (<=0: no check)")
        self.wait_for_command = declare(self, "wait_for_command", True, "freeze the vehicle until the first command")
        self.latency_log = declare(self, "latency_log", "", "if set, write odom->command latencies (ms) here at exit")
        require(self.physics_rate > 0 and math.isfinite(self.physics_rate), "physics_rate_hz", "must be > 0", self)
        require(self.odom_rate > 0 and math.isfinite(self.odom_rate), "odom_rate_hz", "must be > 0", self)
        ratio = self.physics_rate / self.odom_rate
        require(abs(ratio - round(ratio)) < 1e-9 and round(ratio) >= 1, "physics_rate_hz",
                f"must be a whole multiple of odom_rate_hz ({self.odom_rate}), got {self.physics_rate}", self)
        pr = self.odom_rate / pose_rate if pose_rate > 0 and math.isfinite(pose_rate) else 0.0
        require(pr >= 1 and abs(pr - round(pr)) < 1e-9, "pose_rate_hz",
                f"must divide odom_rate_hz ({self.odom_rate}) a whole number of times, got {pose_rate}", self)
        self.pose_every = int(round(pr))
        self._ticks = 0
        require(len(init_pos) == 3 and all(math.isfinite(v) for v in init_pos), "initial_position",
                "needs 3 finite numbers", self)
        require(math.isfinite(init_yaw), "initial_yaw", "must be finite", self)
        require(plant in ("nonlinear", "ts"), "plant", f"must be 'nonlinear' or 'ts', got {plant!r}", self)
        self.substeps = int(round(ratio))
        self.dt_phys = 1.0 / self.physics_rate
        self.tick_ns = int(round(1e9 / self.odom_rate))
        self.plant = HeldInputPlant(self.p, plant, ops)
        self.plant.advance(np.zeros(12), self.dt_phys, 1)   # compile / load the JIT cache now, not mid-flight
        self.x = np.zeros(12)
        self.x[[6, 8, 10]] = init_pos
        self.x[4] = init_yaw
        self.commanded = False
        self.last_t = None
        self.warner = Warner(self.get_logger())
        self.gate = InputGate(self.warner, self.body_frame, max_age)
        self._odom = Odometry()
        self._pose = PoseStamped()
        self._pub_wall: dict[int, int] = {}
        self.latencies_ms: list[float] = []
        self.odom_pub = self.create_publisher(Odometry, "odom", STATE_QOS)
        self.pose_pub = self.create_publisher(PoseStamped, "pose", STATE_QOS)
        self.create_subscription(WrenchStamped, "cmd_wrench", self.on_command, CMD_QOS)
        self.sim_time = bool(self.get_parameter("use_sim_time").value)
        self.next_tick = 0
        if self.sim_time:
            self.create_subscription(Clock, "/clock", self.on_clock, rt.qos_profile_clock.replace(depth=10))
        else:
            self.create_timer(1.0 / self.odom_rate, lambda: self.tick(self.get_clock().now().nanoseconds))
        self.get_logger().info(
            f"{plant} plant, physics {self.physics_rate:g} Hz ({self.substeps} RK4 steps per tick, "
            f"{self.plant.backend}), odom {self.odom_rate:g} Hz on {'/clock' if self.sim_time else 'wall clock'}, "
            f"start at {list(init_pos)}")

    # --- inputs ----------------------------------------------------------------------------
    def on_command(self, msg) -> None:
        now = self.get_clock().now().nanoseconds
        u = finite_or_none(convert.wrench_to_command, msg, self.p.l)
        if self.gate.check(self.resolve_topic_name("cmd_wrench"), msg.header, u, now) is not None:
            return
        self.plant.set_command(u)
        if not self.commanded:
            self.commanded = True
            self.get_logger().info("first command received: flying")
        sent = self._pub_wall.pop(stamp_ns(msg.header), None)
        if sent is not None:
            self.latencies_ms.append((time.monotonic_ns() - sent) / 1e6)

    def on_clock(self, msg) -> None:
        t = msg.clock.sec * 1_000_000_000 + msg.clock.nanosec
        if self.last_t is not None and t < self.last_t:  # clock reset: restart the grid
            self.last_t, self.next_tick = None, 0
        if t >= self.next_tick:
            self.tick(t - (t % self.tick_ns))

    # --- the tick --------------------------------------------------------------------------
    def tick(self, t_ns: int) -> None:
        if self.last_t is None:
            self.last_t = t_ns
        else:
            step_ns = int(round(self.dt_phys * 1e9))
            n = (t_ns - self.last_t) // step_ns
            if n > 100 * self.substeps:  # a long stall (suspended process): do not integrate seconds at once
                self.warner.warn("stall", f"tick {((t_ns - self.last_t) / 1e9):.3f} s late: skipping ahead")
                n = self.substeps
                self.last_t = t_ns - n * step_ns
            if n > 0 and (self.commanded or not self.wait_for_command):
                new = self.plant.advance(self.x, self.dt_phys, int(n))
                if np.all(np.isfinite(new)):
                    self.x = new
                else:
                    self.warner.warn("diverged", "the state diverged to NaN/inf: holding the last finite state")
            self.last_t += int(n) * step_ns
        self.next_tick = self.last_t + self.tick_ns
        stamp = self.last_t
        # pose on the tick before each multiple of the pose period (sim time: by stamp; wall clock: by count)
        k = stamp // self.tick_ns if self.sim_time else self._ticks
        self._ticks += 1
        if (k + 1) % self.pose_every == 0:
            # before the odometry: the formation nodes read it at the next step, the odometry
            # answer (cmd_wrench) is what lets the clock advance to that step
            convert.state_to_pose_stamped(self.x, stamp, self.world_frame, msg=self._pose)
            self.pose_pub.publish(self._pose)
        convert.state_to_odometry(self.x, stamp, self.world_frame, self.body_frame, msg=self._odom)
        self._pub_wall[stamp] = time.monotonic_ns()
        if len(self._pub_wall) > 64:
            for k in sorted(self._pub_wall)[:-32]:
                del self._pub_wall[k]
        self.odom_pub.publish(self._odom)

    def on_shutdown(self) -> None:
        if self.latency_log and self.latencies_ms:
            np.savetxt(self.latency_log, np.asarray(self.latencies_ms))


def main(args=None) -> int:
    return run_node(DynamicsNode, args, "dynamics_node")


if __name__ == "__main__":
    sys.exit(main())
