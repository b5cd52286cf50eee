"""controller_node's parameters, listed once (``param_spec.ParamSpec``; docs/parameters.md is made from
them). The node also declares ``quad.*`` (``tsquad_dynamics.params.QUAD_PARAMS``) and ``controller.*``
(``pdc.CONTROLLER_PARAMS``: of those, Q and R change in flight)."""
from __future__ import annotations

from tsquad_msgs_py.param_spec import THREAD_PRIORITY, ParamSpec

from .names import CONTROLLERS

__all__ = [
    "CONTROLLER_NODE_PARAMS"
]

CONTROLLER_NODE_PARAMS = (
    ParamSpec("ops", "original", "operating-point set: original (Table 3.1), uniform (Table 3.5) or a path "
              "(config/ops)", read_only=True),
    ParamSpec("control_law", "pdc", "control law: pdc (eq. 4.5), lqr_hover (one LQR designed at hover) or pid "
              "(cascaded position-attitude-rate PID); docs/robustness.md", choices=CONTROLLERS, read_only=True),
    ParamSpec("control_rate_hz", 100.0, "rate this node controls at (the odometry rate): the PID's integration "
              "period", unit="Hz", range=(1.0, 1e4)),
    ParamSpec("world_frame", "map", "expected frame_id of odom and reference", read_only=True),
    ParamSpec("body_frame", "", "frame_id of cmd_wrench", derived="`<namespace>/base_link`", read_only=True),
    ParamSpec("max_stamp_age_s", 0.5, "inputs older than this (node clock) are dropped; 0: no check", unit="s",
              range=(0.0, 3600.0)),
    ParamSpec("odom_timeout_s", 0.1, "no odometry for this long: open-loop level hover thrust", unit="s",
              range=(1e-3, 3600.0)),
    ParamSpec("reference_timeout_s", 0.3, "no reference for this long: hold hover where it was lost", unit="s",
              range=(1e-3, 3600.0)),
    ParamSpec("watchdog_rate_hz", 20.0, "rate of the odometry watchdog (and of the gain swap after a retune)",
              unit="Hz", range=(0.1, 1e4)),
    THREAD_PRIORITY,
)
