"""leader_node's parameters, listed once (``param_spec.ParamSpec``; docs/parameters.md is made from
them), after the scenario's (``scenario.SCENARIO_PARAMS``). ``start_time_s`` changes in flight: the
wall-clock launcher sets it once the graph is up."""
from __future__ import annotations

from tsquad_msgs_py.param_spec import ParamSpec

from . import reference_record

__all__ = [
    "LEADER_PARAMS"
]

LEADER_PARAMS = (
    ParamSpec("rate_hz", 50.0, "reference publication rate", unit="Hz", range=(0.1, 1000.0)),
    ParamSpec("world_frame", "map", "frame_id of the reference", read_only=True),
    ParamSpec("start_time_s", -1.0, "wall-clock mode: scenario t = 0 at this ROS time; < 0: at the first tick; "
              "ignored on sim time (t = clock)", unit="s", range=(-1.0, 1e11), dynamic=True),
    ParamSpec("wait_for_start", False, "wall-clock mode: hold t = 0 until start_time_s is set (in flight)"),
    ParamSpec("reference_record", "", reference_record.HELP),
)
