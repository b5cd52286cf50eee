"""formation_node's parameters, listed once (``param_spec.ParamSpec``; docs/parameters.md is made from
them). The shape of the formation — ``radius_m``, ``k_att``, ``k_rep``, ``k_spacing`` — changes in
flight (the node re-shapes at once and every other formation node of the fleet follows, docs/formation.md);
the others are read at start-up, and what places the node in the fleet is read-only."""
from __future__ import annotations

from tsquad_msgs_py.param_spec import ParamSpec, changed

from . import reference_record
from .delay import COMPENSATIONS
from .membership import DROPOUT_MODES, MembershipConfig
from .neighbour_set import DEFAULT_MARGIN_M
from .scenario import SCENARIO_PARAMS

__all__ = [
    "FORMATION_SCENARIO_PARAMS", "FORMATION_PARAMS"
]

_M = MembershipConfig()

#: the scenario's parameters, the radius changing in flight
FORMATION_SCENARIO_PARAMS = changed(SCENARIO_PARAMS, radius_m={"dynamic": True})

FORMATION_PARAMS = (
    ParamSpec("input_reliability", "reliable", "QoS reliability of the inputs: reliable, or best_effort (across a "
              "lossy link a retransmitted state is stale and holds back the newer ones)",
              choices=("reliable", "best_effort"), read_only=True),
    ParamSpec("index", 1, "this follower's number i (1..n); its namespace is /quad<i>", range=(1, 10000),
              read_only=True),
    ParamSpec("rate_hz", 50.0, "offset-law and reference rate", unit="Hz", range=(0.1, 1000.0)),
    ParamSpec("leader_namespace", "/quad0", "namespace of the leader", read_only=True),
    ParamSpec("namespace_prefix", "/quad", "follower k lives in <prefix><k>", read_only=True),
    ParamSpec("neighbours", [""], "namespaces of the followers this one listens to ([''] as well: every other "
              "follower)", derived="every other follower of the scenario", read_only=True),
    ParamSpec("position_topic", "pose", "followers' position input: pose (PoseStamped, dynamics' pose_rate_hz) or "
              "odom (Odometry, 100 Hz)", choices=("pose", "odom"), read_only=True),
    ParamSpec("world_frame", "map", "expected frame_id of odom and reference", read_only=True),
    ParamSpec("max_stamp_age_s", 0.5, "inputs older than this (node clock) are dropped; 0: no check", unit="s",
              range=(0.0, 3600.0)),
    ParamSpec("odom_timeout_s", 0.2, "inputs older than this are not used", unit="s", range=(1e-3, 3600.0)),
    ParamSpec("age_log", "", "if set, write (neighbour, stamp ns, receive time ns) of every neighbour pose received "
              "here at exit (tsquad launch --hosts netns: pose ages)"),
    ParamSpec("reference_record", "", reference_record.HELP),
    ParamSpec("delay_compensation", "none", "none: the law on the newest inputs as they are; predict: each moved "
              "from its stamp to now (docs/delay.md)", choices=COMPENSATIONS),
    ParamSpec("neighbour_timeout_s", _M.neighbour_timeout_s, "a follower not heard for this long stops counting "
              "as a member of the formation", unit="s", range=(1e-3, 3600.0)),
    ParamSpec("on_dropout", _M.on_dropout, "when a member drops out: respace (d for the members left) or keep "
              "(hold the spacing of the full fleet)", choices=DROPOUT_MODES),
    ParamSpec("keep_clear_m", _M.keep_clear_m, "range of the repulsion from a silent follower's last known "
              "position; 0: off", unit="m", range=(0.0, 1000.0)),
    ParamSpec("keep_clear_s", _M.keep_clear_s, "keep clear of a silent follower's last known position for this "
              "long after it was last heard", unit="s", range=(0.0, 1e6)),
    ParamSpec("leader_timeout_s", _M.leader_timeout_s, "leader lost: keep the formation around its last known "
              "state this long, then hold position", unit="s", range=(1e-3, 3600.0)),
    ParamSpec("k_att", 1.0, "attraction gain of the potential field (eq. 5.23)", range=(1e-6, 1e6), dynamic=True,
              derived="the scenario file's"),
    ParamSpec("k_rep", 1.0, "repulsion gain of the potential field (eq. 5.28)", range=(1e-6, 1e6), dynamic=True,
              derived="the scenario file's"),
    ParamSpec("k_spacing", 0.0, "spacing spring gain (beyond the thesis, docs/formation.md): the two nearest "
              "followers farther than d attract; 0: the law as printed", range=(0.0, 1e6), dynamic=True,
              derived="the scenario file's"),
    ParamSpec("neighbour_selection", True, "listen only to the followers that can reach the repulsion range "
              "(picked from /fleet/poses; position_topic pose), else to every neighbour", read_only=True),
    ParamSpec("neighbour_margin_m", DEFAULT_MARGIN_M, "hysteresis margin m of the neighbour selection: enter "
              "within min(d, D) + m, leave beyond min(d, D) + 2m", unit="m", range=(1e-3, 100.0)),
    ParamSpec("fleet_poses_timeout_s", 1.0, "no /fleet/poses for this long: listen to every neighbour", unit="s",
              range=(1e-3, 3600.0)),
)
