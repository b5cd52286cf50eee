"""markers_node's parameters, listed once (``param_spec.ParamSpec``; docs/parameters.md is made from
them), after the scenario's (``scenario.SCENARIO_PARAMS``). None changes in flight."""
from __future__ import annotations

from tsquad_msgs_py.param_spec import THREAD_PRIORITY, ParamSpec

__all__ = [
    "MARKERS_PARAMS"
]

MARKERS_PARAMS = (
    ParamSpec("rate_hz", 10.0, "MarkerArray rate", unit="Hz", range=(0.1, 1000.0)),
    ParamSpec("trail_length", 200, "points per vehicle trail", range=(2, 1000000)),
    ParamSpec("world_frame", "map", "frame of the markers and expected frame_id of the poses", read_only=True),
    ParamSpec("max_stamp_age_s", 0.5, "poses older than this (node clock) are dropped; 0: no check", unit="s",
              range=(0.0, 3600.0)),
    ParamSpec("namespace_prefix", "/quad", "vehicle k lives in <prefix><k>", read_only=True),
    THREAD_PRIORITY,
    ParamSpec("fleet_poses_rate_hz", 10.0, "rate of the fleet summary /fleet/poses (every vehicle's latest pose, "
              "tf2_msgs/TFMessage) the formation nodes select neighbours from; 0: not published", unit="Hz",
              range=(0.0, 1000.0)),
)
