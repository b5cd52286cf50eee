"""formation_node: the reference of one follower from the potential field (thesis §5, docs/readings.md §5).

Every ``1/rate_hz`` s: o_i = ``offsets.follower_offset`` (attraction to the circle of
radius R around the leader, repulsion from the sensed followers closer than d, move
clipped to ``max_setpoint_step_m``, the scenario's formation plane, the tie-break of
coincident followers by index) from the latest position of this follower, the leader
and the neighbours, then r_i = x_0 + o_i (``offsets.follower_references``,
eq. 5.3; x_0 is the leader's published reference or its state, the scenario's
``follower_feedforward``), published on ``reference``.

Inputs are taken strictly before the tick's time (so on a lock-step clock the node
sees exactly the fleet state of the previous control step, like the offline graph
simulation); inputs with NaN/inf, a wrong frame or a stale stamp are dropped with a
rate-limited warning; without its own fresh position the node publishes nothing (and
says so), so the controller falls back to a hover hold. Members and the leader
(``tsquad_formation.membership``, docs/faults.md): a neighbour silent for
``neighbour_timeout_s`` stops counting (``on_dropout``: respace for the members left, or
keep the spacing), its last position is kept clear of (``keep_clear_m``, ``keep_clear_s``);
a lost leader: the formation around its last known state for ``leader_timeout_s``, then
hold. Each change is logged as an event.

Subscriptions: ``<leader_namespace>/odom`` (the leader's full state: the feed-forward),
``<leader_namespace>/reference``, and the ``position_topic`` (default ``pose``: the
PoseStamped that ``dynamics_node`` publishes at ``pose_rate_hz``, 50 Hz, on the tick just
before each formation tick) of this follower and of the neighbours (parameter ``neighbours``;
default every other follower of the scenario) that can reach its repulsion range, picked from the
10 Hz fleet summary ``/fleet/poses`` (``neighbour_set``; ``neighbour_selection: false`` listens to
all; docs/graph.md "Formation inputs"). The law reads only the followers' positions (and yaw),
so the 50 Hz pose carries all it needs at half the messages of the 100 Hz odometry
(``position_topic: odom`` restores the old inputs). The poses and the leader's odometry are read
as values from the sample's bytes (``nodekit.create_read_subscription``; docs/runtime.md).

Delay (docs/delay.md): ``delay_compensation: none`` feeds the law the newest inputs as they
are (the law as printed); ``predict`` first moves each from its stamp to the tick's time
(``delay.predict_leader`` / ``predict_leader_reference`` / ``predict_pose``: the leader's
odometry with its velocity and the acceleration of its two newest, the reference with its
acceleration and the jerk of its two newest, a neighbour's pose with the secant velocity of
its two newest poses — the pose carries no velocity, and the secant costs no message, where
every neighbour's 100 Hz odometry would double the neighbour message rate and multiply its
bytes about ninefold: an Odometry carries two 36-element covariances). The age (receive time − stamp)
of every neighbour pose as received is kept, and printed
at shutdown in one line, ``delay.format_age_line`` (``pose age diagnostics: <topic>: received
N p50_ms … p99_ms … delivered …; …``), which ``delay.parse_age_line`` reads back.
"""
from __future__ import annotations

import math
import sys

import numpy as np

from tsquad_controller.logic import StampedHistory
from tsquad_msgs_py import convert
from tsquad_msgs_py import runtime as rt
from tsquad_msgs_py.codec import stamped_reader, stamped_values
from tsquad_msgs_py.events import event
from tsquad_msgs_py.nodekit import (
    InputGate,
    TickInputs,
    Warner,
    announce_matched,
    create_read_subscription,
    finite_or_none,
    require,
    run_node,
    stamp_ns,
    subsample_clock,
)
from tsquad_msgs_py.param_table import declare_table, watch_parameters
from tsquad_msgs_py.params_file import ConfigError
from tsquad_msgs_py.wire_bytes import trajectory_reader, trajectory_values

from . import delay, reference_record
from .formation_params import FORMATION_PARAMS, FORMATION_SCENARIO_PARAMS
from .logic import SHAPE_PARAMETERS, follower_number, reshaped
from .membership import FollowerDecision, MembershipConfig
from .neighbour_set import NeighbourSet, positions_from_transforms, repulsion_reach
from .scenario import declare_scenario

INPUT_DEPTH = 5          # QoS depth of every input subscription
INPUT_HISTORY = 3        # stamped values kept per input (StampedHistory)


def pose_values_to_state(v) -> np.ndarray:
    """A PoseStamped's pose as read from its bytes (x, y, z, qx, qy, qz, qw; ``codec.stamped_reader``)
    -> a 12-state with position and attitude (rates and velocities 0). ValueError for a zero
    quaternion."""
    phi, theta, psi = convert.quaternion_to_euler(v[3], v[4], v[5], v[6])
    return np.array([phi, 0.0, theta, 0.0, psi, 0.0, v[0], 0.0, v[1], 0.0, v[2], 0.0])


class FormationNode(rt.Node):
    def __init__(self, node_name: str = "formation", **kw):
        super().__init__(node_name, **kw)
        v = self._init_parameters()
        self._init_inputs(v)
        self._init_topics_and_services(v)
        self._init_timers(v)
        self.get_logger().info(f"follower {self.index}/{self.sc.n} of '{self.sc.name}': R = {self.sc.radius:g} m, "
                               f"d = {self.sc.spacing:.3f} m, {len(self.nb)} neighbours "
                               f"({len(self.nb if self._nb_subs is None else self._nb_subs)} in reach now), "
                               f"{v['rate_hz']:g} Hz, feed-forward '{self.sc.feedforward}'")

    def _init_parameters(self) -> dict:
        """The scenario (``radius_m`` changes in flight) and ``FORMATION_PARAMS``, the shape gains with
        the scenario's as defaults; the values."""
        self.sc = self.base_sc = declare_scenario(self, FORMATION_SCENARIO_PARAMS)
        sc = self.sc
        v = declare_table(self, FORMATION_PARAMS, {
            "neighbours": lambda got: [f"{got['namespace_prefix']}{k}" for k in range(1, sc.n + 1)
                                       if k != got["index"]] or [""],
            "k_att": float(sc.k_att), "k_rep": float(sc.k_rep), "k_spacing": float(sc.k_spacing)})
        watch_parameters(self, validate=self._shape_refused, apply=self._reshape)
        self.index, self.prefix = v["index"], v["namespace_prefix"]
        require(self.index <= sc.n, "index", f"must be in 1..{sc.n} (the scenario's followers), got {self.index}",
                self)
        for name in ("k_att", "k_rep", "k_spacing"):
            self.sc = reshaped(self.sc, self.base_sc, name, v[name])
        self.world_frame, self.compensation = v["world_frame"], v["delay_compensation"]
        self.timeout_ns = int(v["odom_timeout_s"] * 1e9)
        self.age_log, self._ages = v["age_log"], []
        self._age_log_written = self._ages_logged = False
        self.ref_record = reference_record.open_reference_record(v["reference_record"])
        return v

    def _init_inputs(self, v: dict) -> None:
        """The input histories, the gate, the neighbours and the membership decision."""
        nbs = v["neighbours"]
        if list(nbs) == [""] or not nbs:
            nbs = [f"{self.prefix}{k}" for k in range(1, self.sc.n + 1) if k != self.index]
        self.warner = Warner(self.get_logger())
        self.gate = InputGate(self.warner, self.world_frame, v["max_stamp_age_s"])
        self._read_pose = stamped_reader("geometry_msgs/msg/PoseStamped")
        self._pose_values = stamped_values("geometry_msgs/msg/PoseStamped")
        self.leader = StampedHistory(INPUT_HISTORY)
        self.leader_ref = StampedHistory(INPUT_HISTORY)
        self.leader_acc = StampedHistory(INPUT_HISTORY)     # the reference's accelerations[0], same stamps
        self.own = StampedHistory(INPUT_HISTORY)
        own = self.get_namespace().rstrip("/")
        self.nb = {ns: StampedHistory(INPUT_HISTORY) for ns in nbs if ns.rstrip("/") != own}
        nums = [follower_number(ns, self.prefix) for ns in self.nb]
        self.nb_indices = None if any(k is None for k in nums) else nums
        self.ages = {}          # neighbour topic -> delay.AgeStats (receive time − stamp, as received)
        # members, keep-clear and the lost leader (membership.FollowerDecision)
        cfg = MembershipConfig(**{k: v[k] for k in ("neighbour_timeout_s", "on_dropout", "keep_clear_m",
                                                    "keep_clear_s", "leader_timeout_s")})
        keys = self.nb_indices if self.nb_indices is not None else list(range(len(self.nb)))
        self.nb_keys = dict(zip(self.nb, keys))
        self.decision = FollowerDecision(self.sc, self.index, keys, cfg, self.timeout_ns,
                                         indexed=self.nb_indices is not None)
        self._nb_subs = None            # the neighbours' pose subscriptions (position_topic pose)
        self.nbset = None               # the neighbour selection (neighbour_selection, from /fleet/poses)

    def _init_topics_and_services(self, v: dict) -> None:
        """The leader's odometry and reference, this follower's and the neighbours' positions, the
        reference published, /parameter_events (the fleet's shape)."""
        from tsquad_msgs_py import msg as M
        from tsquad_msgs_py.msg import MultiDOFJointTrajectory, Odometry
        qos = rt.QoSProfile(depth=INPUT_DEPTH, reliability=rt.ReliabilityPolicy.BEST_EFFORT
                            if v["input_reliability"] == "best_effort" else rt.ReliabilityPolicy.RELIABLE)
        leader_ns = v["leader_namespace"]
        # read at the tick only (lock-step); event-driven on a wall clock, where each arrival's age is logged
        self.inputs = TickInputs(enabled=bool(self.get_parameter("use_sim_time").value))
        sub = self.inputs.add
        odom_read, odom_values = stamped_reader("nav_msgs/msg/Odometry"), stamped_values("nav_msgs/msg/Odometry")
        essential = [sub(create_read_subscription(self, Odometry, f"{leader_ns}/odom", self._leader_odom, qos,
                                                  odom_read, odom_values))]
        sub(create_read_subscription(self, MultiDOFJointTrajectory, f"{leader_ns}/reference", self._lref, qos,
                                     trajectory_reader(), trajectory_values))
        if v["position_topic"] == "pose":
            essential.append(sub(self._pose_subscription("pose", self.own, "pose", qos)))
            self._select_neighbours(qos, v)
        else:
            essential.append(sub(self.create_subscription(Odometry, "odom", lambda m: self._odom(m, self.own), qos)))
            for ns, box in self.nb.items():
                sub(self.create_subscription(Odometry, f"{ns}/odom", lambda m, b=box: self._odom(m, b), qos))
        self.pub = self.create_publisher(MultiDOFJointTrajectory, "reference", rt.QoSProfile(depth=INPUT_DEPTH))
        announce_matched(self, essential + [self.pub])     # its neighbours come and go: not waited for
        # ``ros2 param set <any follower>/formation radius_m 2.0`` re-shapes the whole formation: every
        # other formation node of the fleet hears the change here and sets the same value on itself
        self.create_subscription(M.ParameterEvent, "/parameter_events", self._on_parameter_event,
                                 rt.QoSProfile(depth=100))

    def _init_timers(self, v: dict) -> None:
        self.create_timer(1.0 / v["rate_hz"], self.tick)
        subsample_clock(self)           # inputs are read at the tick: /clock wakes it at its ticks only
        self.waiting = None
        self.published = 0

    # --- live retuning of the shape: radius_m, k_att, k_rep, k_spacing (the table's in-flight ones) ----
    def _shaped(self, params):
        """The scenario with the shape parameters among ``params`` set; ConfigError names a bad value."""
        sc = self.sc
        for p in params:
            if p.name in SHAPE_PARAMETERS:
                sc = reshaped(sc, self.base_sc, p.name, p.value)
        return sc

    def _shape_refused(self, params) -> str | None:
        """The on-set check: why the new shape is refused, or None."""
        try:
            self._shaped(params)
        except ConfigError as exc:
            return str(exc)
        return None

    def _reshape(self, params) -> None:
        """After an accepted set: the law flies the new shape from the next tick."""
        sc = self._shaped(params)
        if sc is not self.sc:
            self.sc = self.decision.sc = sc
            self.get_logger().info(f"formation re-shaped: R = {sc.radius:g} m, d = {sc.spacing:.3f} m, "
                                   f"k_att = {sc.k_att:g}, k_rep = {sc.k_rep:g}, k_spacing = {sc.k_spacing:g}")

    def _on_parameter_event(self, ev) -> None:
        node = ev.node.rstrip("/")
        if node == self.get_fully_qualified_name() or not node.endswith("/" + self.get_name()):
            return
        if follower_number(node.rsplit("/", 1)[0], self.prefix) is None:
            return                                  # not a formation node of this fleet
        for p in ev.changed_parameters:
            if p.name in SHAPE_PARAMETERS and p.value.type == rt.ParameterType.DOUBLE:
                if self.get_parameter(p.name).value != p.value.double_value:
                    self.set_parameters([rt.Parameter(p.name, value=float(p.value.double_value))])

    # --- which neighbours' poses to listen to (neighbour_set; docs/graph.md "Formation inputs") -----
    def _select_neighbours(self, qos, v: dict) -> None:
        from tsquad_msgs_py.msg import TFMessage
        self._summary_timeout_ns = int(v["fleet_poses_timeout_s"] * 1e9)
        self._qos, self._nb_subs = qos, {}
        self._ns_of = dict(zip(self.nb_indices or [], self.nb))
        starts = self.sc.follower_starts
        self.nbset = None if not (v["neighbour_selection"] and self.nb_indices) else NeighbourSet(
            self.nb_indices, repulsion_reach(self.sc.spacing, self.sc.sensing_range), v["neighbour_margin_m"],
            starts[self.index - 1], {k: starts[k - 1] for k in self.nb_indices if 1 <= k <= len(starts)})
        for k, ns in zip(self.nb_indices or [None] * len(self.nb), self.nb):
            if self.nbset is None or k in self.nbset.kept:
                self._listen(ns, True)
        if self.nbset is not None:
            self._summary_ns = None
            self.create_subscription(TFMessage, "/fleet/poses", self._on_fleet_poses, rt.QoSProfile(depth=1))

    def _listen(self, ns: str, on: bool) -> None:
        if on and ns not in self._nb_subs:
            box, t = self.nb[ns], f"{ns}/pose"
            self._nb_subs[ns] = self.inputs.add(self._pose_subscription(t, box, t, self._qos))
        elif not on and ns in self._nb_subs:
            gone = self._nb_subs.pop(ns)
            self.inputs.remove(gone)
            self.destroy_subscription(gone)
            self.nb[ns].items.clear()

    def _apply(self, added, removed) -> None:
        for k in added:
            self._listen(self._ns_of[k], True)
        for k in removed:
            self._listen(self._ns_of[k], False)

    def _on_fleet_poses(self, msg) -> None:
        self.inputs.drain()             # its own newest pose
        pos = positions_from_transforms(msg.transforms, self.prefix)
        own = self.own.items[-1][1][[6, 8, 10]] if self.own.items else pos.get(self.index)
        if own is None:
            return
        self._summary_ns = self._now()
        seen = self.nbset.violations
        self._apply(*self.nbset.update(own, pos, repulsion_reach(self.sc.spacing, self.sc.sensing_range)))
        if self.nbset.violations > seen:
            self.warner.warn("nbset", f"a follower came within the repulsion range while not listened to "
                             f"({self.nbset.violations} so far): raise neighbour_margin_m")

    def _check_summary(self, t: int) -> None:
        if self._summary_ns is None:
            self._summary_ns = t                 # the timeout counts from the first tick
        elif t - self._summary_ns > self._summary_timeout_ns and len(self.nbset.kept) < len(self.nb):
            self._apply(self.nbset.keep_all(), [])
            self.warner.warn("nbsummary", "no fresh /fleet/poses: listening to every neighbour")

    def _now(self) -> int:
        return self.get_clock().now().nanoseconds

    def _leader_odom(self, got) -> None:
        """The leader's odometry as (stamp, frame, values, (child_frame_id,)): 2 per tick at 100 Hz,
        the largest input after the poses; the same gate and history as :meth:`_odom`."""
        stamp, frame, values, (child,) = got
        x = finite_or_none(convert.odometry_values_to_state, values)
        topic = child.split("/")[0] + "/odom" if child else "odom"
        if self.gate.check_stamped(topic, frame, stamp, x, self._now()) is None:
            self.leader.put(stamp, x)

    def _odom(self, msg, box: StampedHistory) -> None:
        x = finite_or_none(convert.odometry_to_state, msg)
        topic = msg.child_frame_id.split("/")[0] + "/odom" if msg.child_frame_id else "odom"
        if box is not self.own and box is not self.leader:    # a neighbour (position_topic: odom)
            self._age_stats("/" + topic.lstrip("/")).record(stamp_ns(msg.header), self._now())
        if self.gate.check(topic, msg.header, x, self._now()) is None:
            box.put(stamp_ns(msg.header), x)

    def _age_stats(self, topic: str) -> delay.AgeStats:
        """The age statistics of a neighbour ``topic`` (made on its first sample only)."""
        stats = self.ages.get(topic)
        if stats is None:
            stats = self.ages[topic] = delay.AgeStats()
        return stats

    def _pose_subscription(self, topic: str, box: StampedHistory, name: str, qos):
        """The PoseStamped input ``topic`` into ``box``, read as (stamp, frame, the 7 values)
        (``nodekit.create_read_subscription``: no message built on the standalone runtime)."""
        from tsquad_msgs_py.msg import PoseStamped
        return create_read_subscription(self, PoseStamped, topic, lambda got: self._pose_read(got, box, name), qos,
                                        self._read_pose, self._pose_values)

    def _pose_read(self, got, box: StampedHistory, topic: str) -> None:
        stamp, frame, values, _ = got
        self._pose(stamp, frame, finite_or_none(pose_values_to_state, values), box, topic)

    def _pose(self, stamp: int, frame: str, x, box: StampedHistory, topic: str) -> None:
        now = self._now()
        if box is not self.own:
            self._age_stats(topic).record(stamp, now)
        if self.age_log and topic != "pose":
            self._ages.append((follower_number(topic.rsplit("/", 1)[0], self.prefix) or -1, stamp, now))
        if self.gate.check_stamped(topic, frame, stamp, x, now) is None:
            box.put(stamp, x)

    def _lref(self, got) -> None:
        """The leader's reference (stamp ns, frame_id, first point's transform, velocity,
        acceleration; ``wire_bytes.trajectory_reader``) and its linear acceleration."""
        stamp, frame, tf, vel, acc = got
        r = finite_or_none(convert.trajectory_values_to_reference, tf, vel)
        if self.gate.check_stamped("leader reference", frame, stamp, r, self._now()) is None:
            self.leader_ref.put(stamp, r)
            if acc is not None and all(math.isfinite(v) for v in acc[:3]):
                self.leader_acc.put(stamp, np.array(acc[:3]))

    def _fresh(self, box: StampedHistory, t: int):
        got = box.before(t)
        if got is None or t - got[0] > self.timeout_ns:
            return None
        return got[1]

    def tick(self) -> None:
        self.inputs.drain()             # what arrived since the last tick (nodekit.TickInputs)
        t = self._now()
        if self.nbset is not None:
            self._check_summary(t)
        own, leader = self._fresh(self.own, t), self._fresh(self.leader, t)
        lref = self._fresh(self.leader_ref, t)
        nbs = {self.nb_keys[ns]: b.before(t) for ns, b in self.nb.items()}
        if self.compensation == "predict":      # each fresh input moved from its stamp to the tick's time
            horizon = self.timeout_ns * 1e-9
            if leader is not None:
                leader = delay.predict_leader(self.leader.items, t, horizon)
            if lref is not None:
                lref = delay.predict_leader_reference(self.leader_ref.items, self.leader_acc.items, t, horizon)
            for ns, b in self.nb.items():
                got = nbs[self.nb_keys[ns]]
                if got is not None and t - got[0] <= self.timeout_ns:
                    nbs[self.nb_keys[ns]] = (got[0], delay.predict_pose(b.items, t, horizon))
        # followers out of reach are not subscribed (neighbour_set): not heard, but not gone either
        tracked = None if self._nb_subs is None else {self.nb_keys[ns] for ns in self._nb_subs}
        ref, events = self.decision.reference(t, own, leader, lref, nbs, tracked=tracked)
        for kind, subject in events:
            self._event(t, kind, subject)
        missing = "own odometry" if own is None else ("leader odometry" if ref is None else None)
        if missing:
            if self.waiting != missing:
                self.waiting = missing
                if self.published:
                    self.get_logger().warning(f"no fresh {missing}: not publishing a reference "
                                              "(the controller holds hover)")
            return
        if self.waiting is not None and self.published:
            self.get_logger().info("inputs are back: publishing references again")
        self.waiting = None
        self.pub.publish(convert.reference_to_trajectory_bytes(ref, t, self.world_frame))
        self.published += 1
        if self.ref_record is not None:
            self.ref_record.write(t, ref, False)

    def _event(self, t: int, kind: str, subject: str) -> None:
        m = self.decision.members
        text = {"member_lost": f"not heard for {m.cfg.neighbour_timeout_s:g} s: no longer a member; formation "
                               f"of {m.size} ({m.cfg.on_dropout}), keeping clear of its last position",
                "member_back": f"heard again: a member; formation of {m.size}",
                "leader_lost": f"leader lost: keeping the formation around its last state for "
                               f"{m.cfg.leader_timeout_s:g} s",
                "leader_gone": "leader still lost: holding position in the formation",
                "leader_back": "leader back: following it again"}.get(kind, "")
        log = self.get_logger().info if kind.endswith("back") else self.get_logger().warning
        log(event(t, kind, subject, text))

    def age_line(self) -> str:
        """The shutdown diagnostic of the neighbour poses' ages (``delay.format_age_line``)."""
        return delay.format_age_line(self.ages)

    def destroy_node(self):
        if self.ref_record is not None:
            self.ref_record.close()
        if self.age_log and not self._age_log_written:     # also when composed
            self._age_log_written = True
            np.savetxt(self.age_log, np.asarray(self._ages, dtype=np.int64).reshape(-1, 3), fmt="%d")
        if self.ages and not self._ages_logged:
            self._ages_logged = True
            self.get_logger().info(self.age_line())
        return super().destroy_node()


def main(args=None) -> int:
    return run_node(FormationNode, args, "formation_node")


if __name__ == "__main__":
    sys.exit(main())

