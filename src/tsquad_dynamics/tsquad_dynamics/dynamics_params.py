"""dynamics_node's parameters, listed once (``param_spec.ParamSpec``; docs/parameters.md is made from
them). The node also declares ``params.QUAD_PARAMS`` (``quad.*``). None changes in flight: the plant,
its rates and its failsafe are set up at start; what the vehicle is (plant, frames) is read-only."""
from __future__ import annotations

import math

from tsquad_msgs_py.param_spec import THREAD_PRIORITY, ParamSpec

from .failsafe import FailsafeConfig
from .plant import PLANTS

__all__ = [
    "DYNAMICS_PARAMS"
]

_FS = FailsafeConfig()

DYNAMICS_PARAMS = (
    ParamSpec("plant", "nonlinear", "plant model: nonlinear (eq. 3.2 with rotor saturation) or ts (the T-S "
              "model, eq. 3.13)", choices=PLANTS, read_only=True),
    ParamSpec("ops", "original", "operating-point set of the ts plant: original (Table 3.1), uniform (Table 3.5) "
              "or a path (config/ops)", read_only=True),
    ParamSpec("physics_rate_hz", 500.0, "RK4 integration rate; a whole multiple of odom_rate_hz", unit="Hz",
              range=(1.0, 1e5)),
    ParamSpec("odom_rate_hz", 100.0, "odometry publication (tick) rate; the control rate", unit="Hz",
              range=(1.0, 1e4)),
    ParamSpec("pose_rate_hz", 50.0, "pose publication rate, a whole divisor of odom_rate_hz; published on the "
              "tick before each multiple of its period", unit="Hz", range=(0.01, 1e4)),
    ParamSpec("initial_position", [0.0, 0.0, 0.0], "initial position (x, y, z), world frame", unit="m",
              range=(-1e4, 1e4), length=3),
    ParamSpec("initial_yaw", 0.0, "initial yaw ψ", unit="rad", range=(-2 * math.pi, 2 * math.pi)),
    ParamSpec("world_frame", "map", "frame_id of odom and pose (world-fixed ENU, REP-105)", read_only=True),
    ParamSpec("body_frame", "", "child_frame_id of odom and frame_id of cmd_wrench",
              derived="`<namespace>/base_link`", read_only=True),
    ParamSpec("max_stamp_age_s", 0.5, "commands older than this (node clock) are dropped; 0: no check",
              unit="s", range=(0.0, 3600.0)),
    ParamSpec("wait_for_command", True, "freeze the vehicle at its initial state until the first command"),
    ParamSpec("latency_log", "", "if set, write the odom -> command latencies (ms) to this file at exit"),
    THREAD_PRIORITY,
    ParamSpec("disturbances", "", "wind and parameter errors of the flown vehicle: '' (none), light | moderate "
              "| severe (config/disturbances.yaml with that wind) or a params file"),
    ParamSpec("state_record", "", "if set, append the true state of every tick to this file "
              "(tsquad_dynamics.state_record: the host's ground truth of wall-clock runs)"),
    ParamSpec("publish_tf", True, "broadcast world_frame -> body_frame on /tf at the pose rate "
              "(tf2_msgs/TFMessage), for RViz"),
    ParamSpec("command_timeout_s", _FS.command_timeout_s, "no command for this long (after a first one): "
              "failsafe, hold position level, then descend", unit="s", range=(1e-3, 3600.0)),
    ParamSpec("failsafe_hold_s", _FS.hold_s, "failsafe: hold position this long before descending", unit="s",
              range=(0.0, 3600.0)),
    ParamSpec("failsafe_descent_m_s", _FS.descent_m_s, "failsafe: descent rate", unit="m/s", range=(1e-3, 10.0)),
    ParamSpec("ground_z_m", _FS.ground_z_m, "failsafe: the ground altitude it lands at", unit="m",
              range=(-1e4, 1e4)),
)
