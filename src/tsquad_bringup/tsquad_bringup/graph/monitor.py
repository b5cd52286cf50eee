"""The launcher's own node: listens to the whole fleet, records it, and builds the flight result."""
from __future__ import annotations

import numpy as np

from tsquad_dynamics.model import POS, PSI, VEL
from tsquad_msgs_py import convert
from tsquad_msgs_py import msg as M
from tsquad_msgs_py import runtime as rt
from tsquad_msgs_py.codec import clock_ns, decoder, stamped_reader, stamped_values
from tsquad_msgs_py.idl import message_class
from tsquad_msgs_py.nodekit import TickInputs, create_bytes_subscription, create_read_subscription
from tsquad_msgs_py.wire_bytes import TRAJECTORY, trajectory_reader, trajectory_values

#: reliable and deep: the launcher must not miss a sample of the flight it measures — KEEP_ALL, so a
#: launcher that stalls for seconds on a loaded machine (seen: 3 s, every vehicle's samples lost past
#: the 200 of a KEEP_LAST reader) catches up instead of dropping
RECORD_QOS = rt.QoSProfile(depth=200, history=rt.HistoryPolicy.KEEP_ALL)
#: on rclpy a Python callback costs several times the standalone one and the launcher falls behind
#: ~2000 msg/s on a busy machine: a KEEP_LAST 200 reader then overwrote half the recording.
#: KEEP_ALL keeps every sample in the reader (memory grows while behind; the writers never block)
RECORD_QOS_RCLPY = rt.QoSProfile(depth=200, history=rt.HistoryPolicy.KEEP_ALL)
ODOM, POSE, WRENCH = "nav_msgs/msg/Odometry", "geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/WrenchStamped"
MARKERS, CLOCK = "visualization_msgs/msg/MarkerArray", "rosgraph_msgs/msg/Clock"


class GraphMonitor(rt.Node):
    """The flight as the launcher sees it: every vehicle's state per tick and reference.

    ``records``: one state-record path per vehicle (``tsquad_dynamics.state_record``, written by
    each plant) to measure the flight from instead of its odometry, and ``reference_records`` one
    reference record per vehicle (``tsquad_formation.reference_record``, written by its formation
    or leader node) instead of its references (:meth:`load_records`, after the nodes exited).
    Without a recording the launcher need not take every vehicle's 100 Hz odometry and 50 Hz
    reference: at 32 vehicles that was 4,800 reliable samples/s to one more process, which the
    saturated fleet's writers resent when the starved launcher dropped them (docs/performance.md,
    2026-12-22); the records are the nodes' own values, bit for bit, and none is missed."""

    def __init__(self, n_vehicles: int, recorder=None, node_name: str = "launcher", records: list | None = None,
                 reference_records: list | None = None):
        super().__init__(node_name)
        from .metrics import load_rates
        self.rate_hz = load_rates().odom_hz
        self.step_ns = int(round(1e9 / self.rate_hz))
        self.n = n_vehicles
        self.rec = recorder
        self.odom: list[dict[int, np.ndarray]] = [dict() for _ in range(n_vehicles)]
        #: newest odometry stamp per vehicle (the progress line reads it at every turn of the loop)
        self.last_odom: list[int | None] = [None] * n_vehicles
        self.refs: list[list[tuple[int, np.ndarray]]] = [[] for _ in range(n_vehicles)]
        #: newest cmd_wrench stamp per vehicle (recorded runs: the last answer of the flight)
        self.last_cmd: list[int] = [-1] * n_vehicles
        self.subs = []
        #: the flight's samples are read in batches by the launcher's loop (``drain``), not one
        #: wake-up each (~2,400 samples/s at 16 vehicles); a recording keeps each sample's arrival
        #: time, so it stays event-driven
        self.inputs = TickInputs(enabled=recorder is None)
        qos = RECORD_QOS_RCLPY if rt.get_runtime_name() == "rclpy" else RECORD_QOS
        # without a recording (which writes the messages) each odometry is read from its bytes:
        # the launcher takes every vehicle's 100 Hz state (nodekit.create_read_subscription)
        read, values = stamped_reader(ODOM), stamped_values(ODOM)
        self.records = None if recorder is not None or not records else [str(p) for p in records]
        self.reference_records = (None if recorder is not None or not reference_records
                                  else [str(p) for p in reference_records])
        for k in range(n_vehicles):
            ns = f"/quad{k}"
            if recorder is not None:
                self._recorded(k, qos, read)
                continue
            if self.records is None:
                self.subs.append(self.inputs.add(create_read_subscription(
                    self, M.Odometry, f"{ns}/odom", lambda got, k=k: self._odom_read(k, got), qos, read, values)))
            # else: the states come from the plants' records (load_records)
            if self.reference_records is None:
                self.subs.append(self.inputs.add(self.create_subscription(
                    M.MultiDOFJointTrajectory, f"{ns}/reference", lambda m, k=k: self._ref(k, m), qos)))
        if recorder is not None:
            # every sample checked by the full decoder, as a typed reader would (10 Hz)
            create_bytes_subscription(self, M.MarkerArray, "/markers",
                                      lambda got: self._record_bytes("/markers", MARKERS, got[0]), qos,
                                      decoder(MARKERS, message_class))
            create_bytes_subscription(self, M.Clock, "/clock",
                                      lambda got: self._record_bytes("/clock", CLOCK, got[0]), qos, clock_ns)

    def _recorded(self, k: int, qos, read_odom) -> None:
        """Vehicle k's topics when recording: each sample's bytes as they came off the wire, the
        stamp and the values the flight is measured from read from them, every field checked
        (``nodekit.create_bytes_subscription``)."""
        ns = f"/quad{k}"
        self.subs.append(create_bytes_subscription(self, M.Odometry, f"{ns}/odom",
                                                   lambda got: self._odom_bytes(k, got), qos, read_odom))
        self.subs.append(create_bytes_subscription(self, M.MultiDOFJointTrajectory, f"{ns}/reference",
                                                   lambda got: self._ref_bytes(k, got), qos, trajectory_reader()))
        create_bytes_subscription(self, M.WrenchStamped, f"{ns}/cmd_wrench", lambda got: self._cmd(k, got), qos,
                                  stamped_reader(WRENCH))
        create_bytes_subscription(self, M.PoseStamped, f"{ns}/pose",
                                  lambda got: self._record_bytes(f"{ns}/pose", POSE, got[0], got[1][0]), qos,
                                  stamped_reader(POSE))

    def drain(self) -> int:
        """Take what arrived since the last call (the launcher calls it after each spin)."""
        return self.inputs.drain()

    def _now(self) -> int:
        return self.get_clock().now().nanoseconds

    def _record_bytes(self, topic: str, type_name: str, data, stamp: int | None = None) -> None:
        """Record a sample as it came off the wire (``nodekit.create_bytes_subscription``)."""
        self.rec.write_bytes(topic, type_name, data, self._now(), stamp)

    def _cmd(self, k: int, got) -> None:
        data, (s, _frame, _values, _) = got
        self.last_cmd[k] = max(self.last_cmd[k], s)
        self._record_bytes(f"/quad{k}/cmd_wrench", WRENCH, data, s)

    def _odom_bytes(self, k: int, got) -> None:
        data, read = got
        self._odom_read(k, read)
        self._record_bytes(f"/quad{k}/odom", ODOM, data, read[0])

    def _odom_read(self, k: int, got) -> None:
        s, _frame, values, _ = got
        try:
            self._state(k, s, convert.odometry_values_to_state(values))
        except ValueError:
            pass

    def _state(self, k: int, s: int, x) -> None:
        self.odom[k][s] = x
        if self.last_odom[k] is None or s > self.last_odom[k]:
            self.last_odom[k] = s

    def load_records(self) -> list[str]:
        """Every vehicle's states and references from its nodes' records (after the flight: the
        nodes have exited and closed them); the records that are missing or empty, named."""
        from tsquad_dynamics.state_record import read_state_record
        bad = []

        def rows_of(k, path):
            try:
                rows = read_state_record(path)
            except OSError:
                rows = None
            if rows is None or rows.size == 0:
                bad.append(f"/quad{k} ({path})")
                return None
            return rows
        for k, path in enumerate(self.records or []):
            rows = rows_of(k, path)
            if rows is not None:
                self.odom[k] = {int(s): x for s, x in zip(rows["stamp_ns"].tolist(), np.array(rows["x"]))}
                self.last_odom[k] = max(self.odom[k])
        for k, path in enumerate(self.reference_records or []):
            rows = rows_of(k, path)
            if rows is not None:
                self.refs[k] = list(zip(rows["stamp_ns"].tolist(), np.array(rows["x"])))
        return bad

    def last_state(self, k: int):
        """Vehicle k's newest state the launcher knows (a respawned plant starts there), or None."""
        if self.records is not None:
            from tsquad_dynamics.state_record import read_last_row
            row = read_last_row(self.records[k])        # the newest flushed row
            return None if row is None else np.array(row["x"])
        odom = self.odom[k]
        return odom[max(odom)] if odom else None

    def _ref(self, k: int, msg) -> None:
        self._ref_read(k, trajectory_values(msg))

    def _ref_bytes(self, k: int, got) -> None:
        data, read = got
        self._ref_read(k, read)
        self._record_bytes(f"/quad{k}/reference", TRAJECTORY, data, read[0])

    def _ref_read(self, k: int, read) -> None:
        """A reference as ``wire_bytes.trajectory_reader`` reads it (or ``trajectory_values``)."""
        s, _frame, tf, vel, _acc = read
        try:
            self.refs[k].append((s, convert.trajectory_values_to_reference(tf, vel)))
        except ValueError:
            pass

    # --- launcher queries -----------------------------------------------------------------------
    def wait_publishers(self, timeout: float = 0.0) -> bool:
        """True once every listened-to odom/reference topic has a matched publisher."""
        def count(s):
            fn = getattr(s, "get_publisher_count", None)    # standalone runtime (matched status)
            return fn() if fn is not None else self.count_publishers(s.topic_name)   # rclpy
        return all(count(s) >= 1 for s in self.subs)

    def all_commanders_present(self) -> bool:
        """Every vehicle's cmd_wrench and the /markers topic have a publisher (DDS builtin topics), and
        so have the odom and reference topics the launcher reads from records instead."""
        import time
        now = time.monotonic()
        if now - getattr(self, "_last_check", 0.0) < 0.3:
            return False
        self._last_check = now
        topics = [f"/quad{k}/cmd_wrench" for k in range(self.n)] + ["/markers"]
        for topic, paths in (("odom", self.records), ("reference", self.reference_records)):
            if paths is not None:
                topics += [f"/quad{k}/{topic}" for k in range(self.n)]
        return all(self.count_publishers(t) >= 1 for t in topics)

    def sim_time(self) -> float:
        return self._now() / 1e9

    def has_tick(self, k: int) -> bool:
        t = k * self.step_ns
        return all(t in o for o in self.odom)

    def progress(self) -> tuple:
        """What has arrived so far, in a form that changes with every new state or command."""
        return tuple(self.last_odom), tuple(self.last_cmd)

    def missing_final(self, k: int) -> list[str]:
        """Topics whose final sample of a flight ending at tick ``k`` has not arrived yet: every
        vehicle's odometry of tick k and, when recording, the command that answers it."""
        t = k * self.step_ns
        out = [f"/quad{v}/odom" for v, o in enumerate(self.odom) if t not in o]
        if self.rec is not None:
            out += [f"/quad{v}/cmd_wrench" for v, c in enumerate(self.last_cmd) if c < t]
        return out

    def status(self) -> str:
        if self.n < 2:
            return ""
        if self.records is not None:
            xs = [self.last_state(k) for k in range(self.n)]
        else:
            last = self.last_odom           # not max() over every stamp: that grew with the flight
            xs = [None if s is None else self.odom[k][s] for k, s in enumerate(last)]
        if any(x is None for x in xs):
            return ""
        p0 = xs[0][POS]
        r = [float(np.linalg.norm(xs[k][POS] - p0)) for k in range(1, self.n)]
        return f"leader at ({p0[0]:.2f}, {p0[1]:.2f}, {p0[2]:.2f}) m, follower distance {min(r):.2f}-{max(r):.2f} m"

    def result(self, sc, ops: str, wall_s: float):
        """The flight as a ``fleet_sim.SimResult`` on the tick grid (gaps interpolated)."""
        from tsquad_formation.fleet_sim import SimResult
        # the end of the flight: the last tick every vehicle still flying reached (a vehicle a fault
        # took down for good ends earlier and is held at its last position beyond that)
        ends = [max(o) for o in self.odom if o]
        last = min(e for e in ends if e >= max(ends) - 1_000_000_000) if len(ends) == self.n else 0
        ticks = np.arange(0, last + 1, self.step_ns, dtype=np.int64)
        T, N = ticks.size, self.n
        pos, vel, yaw, ref = np.zeros((T, N, 3)), np.zeros((T, N, 3)), np.zeros((T, N)), np.zeros((T, N, 3))
        self.missing = 0
        for k in range(N):
            stamps = np.array(sorted(self.odom[k]), dtype=np.int64)
            xs = np.array([self.odom[k][s] for s in stamps])
            self.missing += int(np.setdiff1d(ticks, stamps).size)
            for a, idx in enumerate(POS):
                pos[:, k, a] = np.interp(ticks, stamps, xs[:, idx])
                vel[:, k, a] = np.interp(ticks, stamps, xs[:, VEL[a]])
            yaw[:, k] = np.interp(ticks, stamps, np.unwrap(xs[:, PSI]))
            rs = sorted(self.refs[k], key=lambda it: it[0])
            rstamps = np.array([s for s, _ in rs], dtype=np.int64)
            j = np.searchsorted(rstamps, ticks, side="left") - 1      # latest reference stamped before t
            for i in range(T):
                ref[i, k] = rs[j[i]][1][POS] if j[i] >= 0 else pos[0, k]
        return SimResult(sc, str(ops), ticks / 1e9, pos, vel, yaw, ref, wall_s)
