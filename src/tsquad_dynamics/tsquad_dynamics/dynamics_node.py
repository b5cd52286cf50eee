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
period, starting at t = 0, so a lock-step clock owner makes the run deterministic; a ``/clock``
that skipped ticks is caught up tick by tick, each published);
otherwise on a wall-clock timer.  Before the first command arrives the vehicle is
frozen at its initial state (``wait_for_command``), so a fleet started process by
process does not fall while the controllers come up.

Lost setpoints: no command for ``command_timeout_s`` (after a first one) engages the failsafe of
``tsquad_dynamics.failsafe`` — hold position level for ``failsafe_hold_s``, then descend at
``failsafe_descent_m_s`` to ``ground_z_m`` — logged as events, ended by the first fresh command.

Commands are read at the tick, before it integrates: the command answering the odometry of t is
integrated over [t, t + dt] by the tick of t + dt, so reading it on arrival changes nothing (on the
standalone runtime its arrival then wakes nobody, ``nodekit.TickInputs``). With ``latency_log``
set they are taken on arrival, to time the odometry -> command latency.

Topics (relative, so ``-r __ns:=/quadK`` places them):
  sub ``cmd_wrench`` geometry_msgs/WrenchStamped (u1 = force.z [N], torque = l·(u2,u3,u4) [N m])
  pub ``odom`` nav_msgs/Odometry (odom_rate_hz), ``pose`` geometry_msgs/PoseStamped (pose_rate_hz),
      ``/tf`` tf2_msgs/TFMessage ``world_frame -> body_frame`` (pose_rate_hz, ``publish_tf``)
"""
from __future__ import annotations

import sys
import time

import numpy as np

from tsquad_dynamics.dynamics_params import DYNAMICS_PARAMS
from tsquad_dynamics.failsafe import CommandFailsafe, FailsafeConfig
from tsquad_dynamics.params import declare_quad_params
from tsquad_dynamics.plant import HeldInputPlant
from tsquad_msgs_py import convert
from tsquad_msgs_py import runtime as rt
from tsquad_msgs_py.codec import clock_msg_ns, clock_ns, stamped_reader, stamped_values
from tsquad_msgs_py.events import event
from tsquad_msgs_py.nodekit import (
    WARM_WAIT_S,
    InputGate,
    TickInputs,
    Warner,
    all_finite,
    announce_matched,
    announce_ready,
    body_frame,
    create_read_subscription,
    finite_or_none,
    require,
    run_node,
)
from tsquad_msgs_py.param_table import declare_table, watch_parameters

#: /clock ticks skipped by at most this many are caught up tick by tick (each published); beyond, tick()
#: treats the gap as a stall and skips ahead (one tick's physics)
MAX_CATCH_UP_TICKS = 100

#: QoS depths: the published state is reliable, keep-last 50 (a slow recorder loses nothing;
#: reliable so both reliable and best-effort subscribers match); commands keep the last 1.
STATE_DEPTH, CMD_DEPTH, TF_DEPTH = 50, 1, 100


class DynamicsNode(rt.Node):
    def __init__(self, node_name: str = "dynamics", **kw):
        super().__init__(node_name, **kw)
        v = self._init_parameters()
        self._init_plant(v)
        essential = self._init_topics_and_services()
        self._init_timers(essential, v)

    def _init_parameters(self) -> dict:
        """``quad.*`` and ``DYNAMICS_PARAMS``, the rates checked against each other; the values."""
        self.p = declare_quad_params(self)
        v = declare_table(self, DYNAMICS_PARAMS, {"body_frame": body_frame(self, "")})
        watch_parameters(self)
        self.physics_rate, self.odom_rate = v["physics_rate_hz"], v["odom_rate_hz"]
        ratio = self.physics_rate / self.odom_rate
        require(abs(ratio - round(ratio)) < 1e-9 and round(ratio) >= 1, "physics_rate_hz",
                f"must be a whole multiple of odom_rate_hz ({self.odom_rate}), got {self.physics_rate}", self)
        pr = self.odom_rate / v["pose_rate_hz"]
        require(pr >= 1 and abs(pr - round(pr)) < 1e-9, "pose_rate_hz",
                f"must divide odom_rate_hz ({self.odom_rate}) a whole number of times, got {v['pose_rate_hz']}", self)
        self.pose_every, self.substeps = int(round(pr)), int(round(ratio))
        self.dt_phys = 1.0 / self.physics_rate
        self.tick_ns = int(round(1e9 / self.odom_rate))
        self.world_frame, self.body_frame = v["world_frame"], body_frame(self, v["body_frame"])
        self.wait_for_command, self.latency_log = v["wait_for_command"], v["latency_log"]
        self.publish_tf = v["publish_tf"]
        self.failsafe = CommandFailsafe(self.p, FailsafeConfig(
            command_timeout_s=v["command_timeout_s"], hold_s=v["failsafe_hold_s"],
            descent_m_s=v["failsafe_descent_m_s"], ground_z_m=v["ground_z_m"]))
        return v

    def _init_plant(self, v: dict) -> None:
        """The held-input plant (with the disturbances' flown parameters, actuators and sensor), its
        initial state and the state record."""
        dist = v["disturbances"]
        self.wind = self._disturbances(dist)
        flown = self.wind.flown_params(self.p) if self.wind else self.p
        self.plant = HeldInputPlant(flown, v["plant"], v["ops"])
        self.actuators = self.sensor = None
        self._t_start = None
        self.u_cmd = None
        if self.wind:
            from tsquad_dynamics.disturbances import Actuators, OdometrySensor
            w, d = self.wind, self.wind.d
            act = Actuators(self.p, flown, d.motor_lag_s, d.delay_s, self.dt_phys)
            self.actuators = act if act.active else None
            self.sensor = OdometrySensor(d, w.vehicle) if d.odometry.active else None
            self.get_logger().info(f"disturbances '{dist}': wind {'on' if w.on else 'off'}"
                                   + (f" (W20 {w.d.wind.w20_m_s:.2f} m/s, K_w {w.K_w.tolist()} N s/m)" if w.on else "")
                                   + f", parameter errors {w.d.errors}")
        self._warm_waited = False
        self.x = np.zeros(12)
        self.x[[6, 8, 10]] = v["initial_position"]
        self.x[4] = v["initial_yaw"]
        self.commanded = False
        self.last_t = None
        self._ticks = 0
        self.record = None
        if v["state_record"]:
            from tsquad_dynamics.state_record import StateRecord
            self.record = StateRecord(v["state_record"])

    def _init_topics_and_services(self) -> list:
        """odom, pose, /tf and cmd_wrench (and /clock on sim time); the endpoints essential to a flight."""
        from tsquad_msgs_py.msg import Clock, Odometry, PoseStamped, WrenchStamped
        self.warner = Warner(self.get_logger())
        self.gate = InputGate(self.warner, self.body_frame, self.get_parameter("max_stamp_age_s").value)
        self._pose = PoseStamped()
        self._pub_wall: dict[int, int] = {}
        self.latencies_ms: list[float] = []
        self.odom_pub = self.create_publisher(Odometry, "odom", rt.QoSProfile(depth=STATE_DEPTH))
        self.pose_pub = self.create_publisher(PoseStamped, "pose", rt.QoSProfile(depth=STATE_DEPTH))
        # each command as (stamp, frame, force xyz + torque xyz), read from the bytes. The pose is
        # essential too: a restarted vehicle is "up" (the clock's hold ends) only once the
        # neighbours' formation nodes and the markers listening to its pose are matched; before, the
        # held clock went on while they were still discovering it, and its first poses after a
        # restart were lost (member_back 0.14-0.26 s instead of < 0.1 s on rclpy, a slow VM)
        cmd_sub = create_read_subscription(
            self, WrenchStamped, "cmd_wrench", self.on_command, rt.QoSProfile(depth=CMD_DEPTH),
            stamped_reader("geometry_msgs/msg/WrenchStamped"), stamped_values("geometry_msgs/msg/WrenchStamped"))
        # a command is used from the next step on: read at the step (the tick drains it; its arrival
        # wakes nobody), unless latencies are logged, which are measured when a command arrives
        self.inputs = TickInputs(enabled=not self.latency_log)
        self.inputs.add(cmd_sub)
        essential = [self.odom_pub, self.pose_pub, cmd_sub]
        self._cmd_topic = self.resolve_topic_name("cmd_wrench")
        if self.publish_tf:
            from tsquad_msgs_py import msg as M
            # absolute /tf with tf2_ros's broadcaster QoS (reliable, volatile, keep-last 100)
            self.tf_pub = self.create_publisher(M.TFMessage, "/tf", rt.QoSProfile(depth=TF_DEPTH))
            self._tf = M.TFMessage(transforms=[M.TransformStamped()])
        self.sim_time = bool(self.get_parameter("use_sim_time").value)
        self.next_tick = 0
        if self.sim_time:
            essential.append(create_read_subscription(self, Clock, "/clock", self.on_clock,
                                                      rt.qos_profile_clock.replace(depth=10),
                                                      clock_ns, clock_msg_ns))
        return essential

    def _init_timers(self, essential: list, v: dict) -> None:
        """The wall-clock tick (off sim time), the matched and ready announcements; the plant's compiled
        code loads in the background."""
        if not self.sim_time:
            self.create_timer(1.0 / self.odom_rate, lambda: self.tick(self.get_clock().now().nanoseconds))
        announce_matched(self, essential)
        self.get_logger().info(
            f"{v['plant']} plant, physics {self.physics_rate:g} Hz ({self.substeps} RK4 steps per tick, "
            f"{self.plant.backend}), odom {self.odom_rate:g} Hz on {'/clock' if self.sim_time else 'wall clock'}, "
            f"start at {list(v['initial_position'])}")
        # the compiled plant (numba's import and cache: ~0.5 s of CPU) loads on a thread once the node is
        # up; the frozen vehicle needs no physics meanwhile, a lock-step plant's first step waits for it
        # (on_clock), and a wall-clock first command before it is loaded flies the numpy path (same RK4)
        self.plant.warm_in_background()
        announce_ready(self, lambda: self.plant.wait_warm(0), "the plant", thread_priority=v["thread_priority"])

    def _failsafe_step(self, stamp: int, x=None) -> None:
        """After publishing tick ``stamp`` (or between the physics steps of a late tick, with that
        step's state ``x``): the failsafe's command for the next interval, if it is on."""
        u, ev = self.failsafe.step(stamp, self.x if x is None else x)
        if ev is not None:
            fs = self.failsafe
            text = {"hold": f"no command for {fs.cfg.command_timeout_s:g} s: failsafe, holding level at "
                            f"({fs.hold_pos[0]:.2f}, {fs.hold_pos[1]:.2f}, {fs.hold_pos[2]:.2f}) m",
                    "descend": f"still no command after {fs.cfg.hold_s:g} s of hold: descending at "
                               f"{fs.cfg.descent_m_s:g} m/s",
                    "landed": f"landed at z = {self.x[10]:.2f} m"}[ev]
            self.get_logger().warning(event(stamp, f"failsafe_{ev}", self.get_namespace(), text))
        if u is not None:
            self.plant.set_command(u)
            self.u_cmd = u

    def _advance(self, n: int, force, t0_ns: int | None = None):
        """n physics steps: the command held (ZOH), or through the actuator model step by step.

        In failsafe the hold law runs at every tick interval of those steps, however late the tick
        (a vehicle out of lock-step may see its /clock skip ticks): holding one failsafe command over
        several ticks would let the vehicle sag."""
        if t0_ns is not None and self.failsafe.state != "ok" and n > self.substeps:
            x, step_ns = self.x, int(round(self.dt_phys * 1e9))
            for i in range(0, n, self.substeps):
                if i:
                    self._failsafe_step(t0_ns + i * step_ns, x)
                x = self._advance_held(x, min(self.substeps, n - i), force)
            return x
        return self._advance_held(self.x, n, force)

    def _advance_held(self, x, n: int, force):
        if self.actuators is None or self.u_cmd is None:
            return self.plant.advance(x, self.dt_phys, n, force=force)
        for _ in range(n):
            self.plant.set_applied(*self.actuators.step(self.u_cmd))
            x = self.plant.advance(x, self.dt_phys, 1, force=force)
        return x

    def _measured(self, stamp_ns: int):
        """The state odometry and pose report (with the configured sensor noise and bias)."""
        return self.x if self.sensor is None else self.sensor.measure(self.x, self._since_start(stamp_ns))

    def _since_start(self, t_ns: int) -> float:
        """Seconds since the first tick: where the wind and noise series start (sim time starts at 0;
        the wall clock at the epoch)."""
        if self._t_start is None:
            self._t_start = t_ns
        return (t_ns - self._t_start) / 1e9

    def _disturbances(self, spec: str):
        """``VehicleWind`` of this vehicle from the ``disturbances`` parameter (None: undisturbed)."""
        if not spec:
            return None
        from tsquad_dynamics.disturbances import VehicleWind, disturbances_for
        ns = self.get_namespace().strip("/")
        vehicle = int(ns[len(ns.rstrip("0123456789")):] or 0)
        return VehicleWind(disturbances_for(spec), vehicle)

    # --- inputs ----------------------------------------------------------------------------
    def on_command(self, got) -> None:
        """One command (stamp ns, frame_id, (force x, y, z, torque x, y, z), ()): held from now on."""
        now = self.get_clock().now().nanoseconds
        stamp, frame, w, _ = got
        u = finite_or_none(convert.wrench_values_to_command, w, self.p.l)
        if self.gate.check_stamped(self._cmd_topic, frame, stamp, u, now) is not None:
            return
        self.plant.set_command(u)
        self.u_cmd = u
        if self.failsafe.command(now) == "recovered":
            self.get_logger().info(event(now, "failsafe_recovered", self.get_namespace(),
                                         "commands are back: failsafe ended"))
        if not self.commanded:
            self.commanded = True
            self.get_logger().info("first command received: flying")
        sent = self._pub_wall.pop(stamp, None)       # filled only with latency_log
        if sent is not None:
            self.latencies_ms.append((time.monotonic_ns() - sent) / 1e6)

    def on_clock(self, t: int) -> None:
        """A /clock time ``t`` (ns; read from the sample's bytes, ``codec.clock_ns``; on rclpy from the message)."""
        if not self._warm_waited:
            self._warm_waited = True
            if not self.plant.wait_warm(WARM_WAIT_S):
                self.warner.warn("warm", f"compiled plant not loaded after {WARM_WAIT_S:g} s: flying the numpy "
                                 "path until it is")
        if self.last_t is not None and t < self.last_t:  # clock reset: restart the grid
            self.last_t, self.next_tick = None, 0
        if t < self.next_tick:
            return
        target = t - (t % self.tick_ns)
        if self.last_t is not None:
            # a /clock that skipped ticks (a vehicle out of lock-step: the clock does not wait for it,
            # and a best-effort reader may miss samples): every tick of the grid up to it, each with its
            # own odometry, so the state record and the recorder see every step; a long stall
            # (a suspended process) is skipped ahead in tick()
            behind = (target - self.last_t) // self.tick_ns
            if 1 < behind <= MAX_CATCH_UP_TICKS:
                for _ in range(int(behind) - 1):
                    self.tick(self.last_t + self.tick_ns)
        self.tick(target)

    # --- the tick --------------------------------------------------------------------------
    def tick(self, t_ns: int) -> None:
        self.inputs.drain()             # the commands that arrived since the last step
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
                force = self.wind.force(self._since_start(self.last_t)) if self.wind else None
                new = self._advance(int(n), force, self.last_t)
                if all_finite(new):
                    self.x = new
                else:
                    self.warner.warn("diverged", "the state diverged to NaN/inf: holding the last finite state")
            self.last_t += int(n) * step_ns
        self.next_tick = self.last_t + self.tick_ns
        stamp = self.last_t
        # pose on the tick before each multiple of the pose period (sim time: by stamp; wall clock: by count)
        k = stamp // self.tick_ns if self.sim_time else self._ticks
        self._ticks += 1
        pose_tick = (k + 1) % self.pose_every == 0
        if pose_tick:
            # before the odometry: the formation nodes read it at the next step, the odometry
            # answer (cmd_wrench) is what lets the clock advance to that step
            convert.state_to_pose_stamped(self._measured(stamp), stamp, self.world_frame, msg=self._pose)
            self.pose_pub.publish(self._pose)
            # nobody listening (no RViz, no recorder): nothing built; /tf is volatile, so a reader
            # that matches later misses nothing it could have had
            if self.publish_tf and self.tf_pub.get_subscription_count() > 0:
                convert.state_to_transform(self.x, stamp, self.world_frame, self.body_frame, msg=self._tf.transforms[0])
                self.tf_pub.publish(self._tf)
        odom = convert.state_to_odometry_bytes(self._measured(stamp), stamp, self.world_frame, self.body_frame)
        if self.latency_log:
            self._pub_wall[stamp] = time.monotonic_ns()
            if len(self._pub_wall) > 64:
                for k in sorted(self._pub_wall)[:-32]:
                    del self._pub_wall[k]
        self.odom_pub.publish(odom)          # its bytes (wire_bytes.stamped_writer): no message built
        if self.record is not None:
            self.record.write(stamp, self.x, pose_tick)
        self._failsafe_step(stamp)

    def on_shutdown(self) -> None:
        if self.record is not None:
            self.record.close()
        if self.latency_log and self.latencies_ms:
            np.savetxt(self.latency_log, np.asarray(self.latencies_ms))


def main(args=None) -> int:
    return run_node(DynamicsNode, args, "dynamics_node")


if __name__ == "__main__":
    sys.exit(main())
