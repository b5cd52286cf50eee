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
from dataclasses import replace

import numpy as np

from tsquad_dynamics.model import PSI, X, Y, Z
from tsquad_dynamics.operating_points import load_operating_points
from tsquad_dynamics.params import declare_quad_params
from tsquad_msgs_py import convert
from tsquad_msgs_py import runtime as rt
from tsquad_msgs_py.codec import stamped_reader, stamped_values
from tsquad_msgs_py.nodekit import (
    WARM_WAIT_S,
    InputGate,
    StateLog,
    TickInputs,
    Warner,
    announce_matched,
    announce_ready,
    body_frame,
    create_read_subscription,
    finite_or_none,
    run_node,
    subsample_clock,
)
from tsquad_msgs_py.param_table import declare_table, watch_parameters
from tsquad_msgs_py.params_file import ConfigError, Fields
from tsquad_msgs_py.wire_bytes import trajectory_reader, trajectory_values

from .baselines import make_controller
from .controller_params import CONTROLLER_NODE_PARAMS
from .integral_config import INTEGRAL_PARAMS
from .logic import ControllerLogic, GainRedesign
from .pdc import CONTROLLER_PARAMS, ControllerConfig, PDCController, controller_config_from_fields

ODOM_DEPTH, REF_DEPTH, CMD_DEPTH = 5, 5, 50


#: the ``controller.*`` parameters that change in flight (the LQR weights: a redesign follows the set)
WEIGHTS = tuple(s.name for s in CONTROLLER_PARAMS if s.dynamic)


class ControllerNode(rt.Node):
    def __init__(self, node_name: str = "controller", **kw):
        super().__init__(node_name, **kw)
        v = self._init_parameters()
        self._init_topics_and_services()
        self._init_timers(v)

    def _init_parameters(self) -> dict:
        """``quad.*``, ``controller.*`` and ``CONTROLLER_NODE_PARAMS``; the controller the offline simulator
        builds from the same params files (``baselines.make_controller``: PDC–LQR, the hover LQR or the
        cascaded PID) and its logic. The node's values."""
        p = declare_quad_params(self)
        weights = declare_table(self, CONTROLLER_PARAMS)
        weights.update(declare_table(self, INTEGRAL_PARAMS))
        v = declare_table(self, CONTROLLER_NODE_PARAMS, {"body_frame": body_frame(self, "")})
        watch_parameters(self, validate=self._weights_refused, apply=self._retune)
        cfg = controller_config_from_fields(Fields(weights, f"parameters of {self.get_fully_qualified_name()}"))
        kind = v["control_law"]
        ctrl = make_controller(kind, p, load_operating_points(v["ops"]),
                               replace(cfg, rate_hz=float(v["control_rate_hz"])) if kind == "pid" else cfg)
        self.world_frame, self.body_frame = v["world_frame"], body_frame(self, v["body_frame"])
        self.logic = ControllerLogic(ctrl, int(v["reference_timeout_s"] * 1e9))
        self.redesign = GainRedesign()
        self.p = ctrl.p
        self.odom_timeout_ns = int(v["odom_timeout_s"] * 1e9)
        return v

    def _init_topics_and_services(self) -> None:
        """cmd_wrench, odom (the control step) and reference (read at the next odometry)."""
        from tsquad_msgs_py.msg import MultiDOFJointTrajectory, Odometry, WrenchStamped
        max_age = self.get_parameter("max_stamp_age_s").value
        self.warner = Warner(self.get_logger())
        self.odom_gate = InputGate(self.warner, self.world_frame, max_age)
        self.ref_gate = InputGate(self.warner, self.world_frame, max_age)
        self.last_odom_ns = None      # node-clock time of the last accepted odometry
        self.blind = False            # open-loop hover because odometry is missing
        # hover hold (its state) and its hold / resume lines: rate limited, but a hold is never left
        # unlogged (nodekit.StateLog)
        self.hold_log = StateLog(self.warner, "hold", "resume")
        self.hold_episodes = 0
        self.commands = 0
        self.cmd_pub = self.create_publisher(WrenchStamped, "cmd_wrench", rt.QoSProfile(depth=CMD_DEPTH))
        # the state as (stamp, frame, values) read from the sample's bytes (no message built)
        odom_sub = create_read_subscription(self, Odometry, "odom", self.on_odom, rt.QoSProfile(depth=ODOM_DEPTH),
                                            stamped_reader("nav_msgs/msg/Odometry"),
                                            stamped_values("nav_msgs/msg/Odometry"))
        # the reference is used at the next odometry only: read then, its arrival wakes nobody
        self.inputs = TickInputs()
        ref_sub = self.inputs.add(create_read_subscription(self, MultiDOFJointTrajectory, "reference",
                                                           self.on_reference,
                                                           rt.QoSProfile(depth=REF_DEPTH), trajectory_reader(),
                                                           trajectory_values))
        announce_matched(self, [self.cmd_pub, odom_sub, ref_sub])
        self._odom_topic, self._ref_topic = self.resolve_topic_name("odom"), self.resolve_topic_name("reference")

    def _init_timers(self, v: dict) -> None:
        """The odometry watchdog (it also swaps in retuned gains), the /clock subsampling it allows,
        and the compiled law, loaded in a thread after start-up."""
        wd_rate, max_age = v["watchdog_rate_hz"], v["max_stamp_age_s"]
        self.create_timer(1.0 / wd_rate, self.watchdog)
        # the control step runs on odometry and reads the time only for its input check and the
        # watchdog: a clock that ticks at the watchdog's rate does for both. The odometry is then up
        # to one watchdog period (and a lost step) ahead of the node's clock, and the time since the
        # last odometry reads up to that long at a watchdog tick: not when a limit is that tight
        lag = 1.5 / wd_rate
        if v["odom_timeout_s"] >= lag and (max_age <= 0 or max_age >= lag):
            subsample_clock(self)
        ctrl, prio = self.logic.ctrl, v["thread_priority"]
        if isinstance(ctrl, PDCController):
            self.get_logger().info(f"{'PDC-LQR' if v['control_law'] == 'pdc' else 'LQR at hover'} with "
                                   f"{ctrl.ops.size} local models ({ctrl.ops.name}), max Re eig(A-BK) = "
                                   f"{ctrl.closed_loop_max_real_eig:.3f} 1/s")
        else:
            self.get_logger().info(f"cascaded PID (baseline, docs/robustness.md) at {1.0 / ctrl.dt:g} Hz")
        # on /clock (lock-step) the first command waits for the compiled law (the clock waits for it),
        # so which steps fly the numpy law does not depend on how fast this machine loaded numba
        self._await_compiled = isinstance(ctrl, PDCController) and bool(self.get_parameter("use_sim_time").value)
        if isinstance(ctrl, PDCController):   # numba (~0.4 s) loads after start-up; numpy law until then
            import threading
            threading.Thread(target=ctrl.compile_step, name="pdc-compile", daemon=True).start()
            announce_ready(self, ctrl.compile_finished, "the control law", thread_priority=prio)
        else:
            announce_ready(self, lambda: True, "the control law (nothing to load)", thread_priority=prio)

    # --- live retuning: Q and R (the table's in-flight parameters) ------------------------------
    def _weights(self, params) -> ControllerConfig:
        """The ``ControllerConfig`` of the node's ``controller.*`` with ``params`` set; ConfigError."""
        values = {s.name: self.get_parameter(s.name).value for s in CONTROLLER_PARAMS + INTEGRAL_PARAMS}
        values.update({p.name: list(p.value) for p in params if p.name in WEIGHTS})
        return controller_config_from_fields(Fields(values, f"parameters of {self.get_fully_qualified_name()}"))

    def _weights_refused(self, params) -> str | None:
        """The on-set check of new Q/R: why they are refused (malformed, no stabilising gain, not a
        PDC law, a design under way), or None. Nothing is designed here."""
        if not any(p.name in WEIGHTS for p in params):
            return None
        if not isinstance(self.logic.ctrl, PDCController):
            return f"Q and R weigh the LQR designs; this node flies '{self.logic.ctrl.name}'"
        if self.redesign.busy:
            return "a gain design is in progress; try again"
        try:
            cfg = self._weights(params)
        except ConfigError as exc:
            return str(exc)
        return self.redesign.reason(self.logic.ctrl, cfg)

    def _retune(self, params) -> None:
        """After an accepted set of Q/R: design the local LQR gains in the background; ``watchdog``
        swaps them in whole, and the node flies on the old gains until then."""
        new = [p.name for p in params if p.name in WEIGHTS]
        if new:
            self.redesign.start(self.logic.ctrl, self._weights(params))
            self.get_logger().info(f"new weights for {', '.join(new)}: designing the local LQR gains")

    def _swap_gains(self) -> None:
        done = self.redesign.poll()
        if done is None:
            return
        ctrl, error = done
        if ctrl is None:
            self.get_logger().error(f"gain design failed, flying on the old gains: {error}")
            return
        self.logic.ctrl = ctrl          # one assignment: a control step sees old or new gains, never a mix
        self.get_logger().info(f"new LQR gains in use: max Re eig(A-BK) = {ctrl.closed_loop_max_real_eig:.3f} 1/s")

    def _now(self) -> int:
        return self.get_clock().now().nanoseconds

    def on_reference(self, got) -> None:
        """One reference (stamp ns, frame_id, first point's transform, velocity, acceleration;
        ``wire_bytes.trajectory_reader``): kept for the odometry it applies to."""
        stamp, frame, tf, vel, _acc = got
        ref = finite_or_none(convert.trajectory_values_to_reference, tf, vel)
        if self.ref_gate.check_stamped(self._ref_topic, frame, stamp, ref, self._now()) is not None:
            return
        self.logic.refs.put(stamp, ref)

    def on_odom(self, got) -> None:
        """One odometry (stamp ns, frame_id, its 85 values, (child_frame_id,)): the control step."""
        self.inputs.drain()             # the references that arrived before this state
        t, frame, values, _ = got
        x = finite_or_none(convert.odometry_values_to_state, values)
        now = self._now()
        if self.odom_gate.check_stamped(self._odom_topic, frame, t, x, now) is not None:
            return
        if self._await_compiled:
            self._await_compiled = False
            if not self.logic.ctrl.wait_compiled(WARM_WAIT_S):
                self.warner.warn("warm", f"compiled law not loaded after {WARM_WAIT_S:g} s: flying numpy meanwhile")
        self.last_odom_ns = now
        if self.blind:
            self.blind = False
            self.get_logger().info("odometry is back: closed-loop control resumed")
        u, holding = self.logic.command(x, t)
        if self.hold_log.update(holding, self._hold_text, self._resume_text) and holding:
            self.hold_episodes += 1
        self.publish(u, t)

    @property
    def holding(self) -> bool:
        """Holding hover because no fresh reference came (``ControllerLogic``)."""
        return self.hold_log.state

    def _hold_text(self) -> str:
        h = self.logic.hold             # set while holding, the only time this is logged
        return (f"no fresh reference on {self.resolve_topic_name('reference')}: holding "
                f"hover at ({h[X]:.2f}, {h[Y]:.2f}, {h[Z]:.2f}) m, yaw {h[PSI]:.2f} rad")

    @staticmethod
    def _resume_text() -> str:
        return "reference is back: tracking it again"

    def publish(self, u, t_ns: int) -> None:
        self.cmd_pub.publish(convert.command_to_wrench_bytes(u, self.p.l, t_ns, self.body_frame))
        self.commands += 1

    def watchdog(self) -> None:
        self._swap_gains()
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
