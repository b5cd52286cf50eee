"""Who is in the formation, as one follower sees it, and what it does when members or the leader vanish.

No ROS: ``formation_node`` feeds it the stamped inputs and publishes what it returns, and the
offline simulation of the graph (``tsquad_bringup.graph.metrics``) runs the same class. Times are
the node clock's (sim time on the lock-step clock), in ns.

**Members.** A neighbour is a member while its position was heard within ``neighbour_timeout_s``
(one never heard counts from the follower's first tick, so a fleet coming up is not re-spaced).
The formation law has no assigned slots: a follower's place is its position in the cyclic order
on the ring, which the repulsion preserves. What every follower must agree on is the number of
members, and each derives it the same way from the same stamped poses with the same timeout (on
the lock-step clock: the same numbers), so they re-space alike. With ``on_dropout: respace`` the
spacing is d = 2R sin(π/m) for m members (this follower included); ``keep`` holds d of the full
fleet (the gap stays open). A member that is heard again counts again at once.

**Keep clear.** A vehicle that cannot be heard may still be there: for ``keep_clear_s`` after it
was last heard, its last known position repels this follower like a neighbour, out to
``keep_clear_m`` (the repulsion of eq. 5.28 with that range and ``k_rep``).

**Leader.** The leader is present while its odometry is fresh and, once its reference has been
heard (``follower_feedforward: reference``), that reference is fresh too. When it is not: for
``leader_timeout_s`` the follower keeps the formation around the leader's last known state (its
last odometry, at rest — no extrapolation: a leader that vanished may have stopped), then holds
its own place (the last reference it published, at rest) until the leader returns. Both phases
keep publishing, so the controller never falls back to where the vehicle happens to be.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from tsquad_dynamics.model import DPHI, DPSI, DTHETA, POS, VEL

from .potentials import formation_spacing, repulsive_force

__all__ = [
    "DROPOUT_MODES", "MembershipConfig", "Membership", "respaced", "keep_clear_force", "at_rest", "LeaderWatch",
    "FollowerDecision"
]


DROPOUT_MODES = ("respace", "keep")


@dataclass(frozen=True)
class MembershipConfig:
    neighbour_timeout_s: float = 1.0
    on_dropout: str = "respace"
    keep_clear_m: float = 1.5
    keep_clear_s: float = 20.0
    leader_timeout_s: float = 2.0

    def check(self):
        """The first bad field as (name, problem), or None."""
        for name in ("neighbour_timeout_s", "leader_timeout_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                return name, f"must be > 0, got {v}"
        for name in ("keep_clear_m", "keep_clear_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                return name, f"must be >= 0, got {v}"
        if self.on_dropout not in DROPOUT_MODES:
            return "on_dropout", f"must be one of {DROPOUT_MODES}, got {self.on_dropout!r}"
        return None


class Membership:
    """The alive set of one follower (module doc). ``update(t)`` returns the changes as events
    [("member_lost" | "member_back", j)]."""

    def __init__(self, index: int, n: int, neighbours, cfg: MembershipConfig):
        self.index, self.n, self.cfg = int(index), int(n), cfg
        self.neighbours = [int(j) for j in neighbours]
        self.last_heard: dict[int, int | None] = {j: None for j in self.neighbours}
        self.last_pos: dict[int, np.ndarray] = {}
        self.members = set(self.neighbours)
        self.t_start: int | None = None

    def heard(self, j: int, stamp_ns: int, position) -> None:
        if j in self.last_heard and (self.last_heard[j] is None or stamp_ns > self.last_heard[j]):
            self.last_heard[j] = int(stamp_ns)
            self.last_pos[j] = np.asarray(position, dtype=float)[:3].copy()

    def vouch(self, j: int, t_ns: int) -> None:
        """Count ``j`` as heard at t without a position: a follower this one does not listen to (out of
        its repulsion reach, ``neighbour_set``) is not gone for that."""
        if j in self.last_heard and (self.last_heard[j] is None or t_ns > self.last_heard[j]):
            self.last_heard[j] = int(t_ns)
            self.last_pos.pop(j, None)

    def _since(self, j: int, t_ns: int) -> int:
        s = self.last_heard[j]
        return t_ns - (self.t_start if s is None else s)

    def update(self, t_ns: int) -> list:
        if self.t_start is None:
            self.t_start = t_ns
        timeout = self.cfg.neighbour_timeout_s * 1e9
        events = []
        for j in self.neighbours:
            alive = self._since(j, t_ns) <= timeout
            if alive and j not in self.members:
                self.members.add(j)
                events.append(("member_back", j))
            elif not alive and j in self.members:
                self.members.discard(j)
                events.append(("member_lost", j))
        return events

    @property
    def alive(self) -> tuple:
        return tuple(sorted(self.members | {self.index}))

    @property
    def size(self) -> int:
        """Followers the formation is spaced for (this one included)."""
        return len(self.alive) if self.cfg.on_dropout == "respace" else self.n

    def obstacles(self, t_ns: int, fresh_ns: int) -> list[np.ndarray]:
        """Last known positions of the neighbours silent for more than ``fresh_ns`` (so not in the
        law) and for at most ``keep_clear_s``."""
        keep = self.cfg.keep_clear_s * 1e9
        out = []
        for j in self.neighbours:
            s = self.last_heard[j]
            if s is not None and j in self.last_pos and fresh_ns < t_ns - s <= keep and self.cfg.keep_clear_m > 0:
                out.append(self.last_pos[j])
        return out


def respaced(sc, m: int):
    """The scenario spaced for m followers: d = 2R sin(π/m), D scaled as d (``with_overrides``)."""
    if m == sc.n or m < 1:
        return sc
    d = formation_spacing(m, sc.radius)
    ratio = sc.sensing_range / sc.spacing if sc.spacing > 0 else 1.2
    return replace(sc, spacing=d, sensing_range=max(ratio * d, sc.sensing_range))


def keep_clear_force(p_i: np.ndarray, obstacles, keep_clear_m: float, k_rep: float, dims: int) -> np.ndarray:
    """Σ repulsion (eq. 5.28, range ``keep_clear_m``) of the obstacles on position p_i; (dims,)."""
    f = np.zeros(dims)
    for o in obstacles:
        f[:3] += repulsive_force(np.asarray(p_i, dtype=float)[:3], o, keep_clear_m, k_rep)
    return f


def at_rest(state: np.ndarray) -> np.ndarray:
    """The state with every velocity and rate zeroed (a leader or follower held where it is)."""
    s = np.array(state, dtype=float)
    s[VEL] = 0.0
    s[[DPHI, DTHETA, DPSI]] = 0.0
    return s


class LeaderWatch:
    """Present / lost / gone of the leader (module doc). ``update(t, odom, ref)`` with the leader's
    fresh odometry and reference (None when stale) returns (phase, event or None)."""

    def __init__(self, cfg: MembershipConfig):
        self.cfg = cfg
        self.phase = "present"
        self.last_state: np.ndarray | None = None
        self.ref_seen = False
        self.lost_at: int | None = None

    def update(self, t_ns: int, odom, ref):
        if ref is not None:
            self.ref_seen = True
        present = odom is not None and (ref is not None or not self.ref_seen)
        if present:
            self.last_state = np.asarray(odom, dtype=float)
            ev = "leader_back" if self.phase != "present" else None
            self.phase, self.lost_at = "present", None
            return self.phase, ev
        if self.last_state is None:
            return "unknown", None              # never heard: nothing to keep the formation around
        if self.phase == "present":
            self.phase, self.lost_at = "lost", t_ns
            return self.phase, "leader_lost"
        if self.phase == "lost" and t_ns - self.lost_at > self.cfg.leader_timeout_s * 1e9:
            self.phase = "gone"
            return self.phase, "leader_gone"
        return self.phase, None


class FollowerDecision:
    """One follower's reference from its stamped inputs, members and leader (module doc).

    ``reference(t, own, leader, lref, neighbours)``: ``own``, ``leader``, ``lref`` the fresh
    inputs (None if stale); ``neighbours`` {j: (stamp, state)} the latest of each neighbour stamped
    before t (or missing); ``tracked`` the neighbours it listens to (None: all) — the others are kept
    as members. Returns (r (12,) or None, events [(kind, subject)])."""

    def __init__(self, sc, index: int, neighbours, cfg: MembershipConfig, fresh_ns: int, indexed: bool = True):
        from .logic import FollowerLaw
        #: the offset law with its per-follower state (``logic.FollowerLaw``: the anchored law's slot)
        self._law = FollowerLaw()
        self.sc, self.index, self.cfg, self.fresh_ns = sc, int(index), cfg, int(fresh_ns)
        #: neighbours keyed by their follower numbers (False: by list position; no index tie-break)
        self.indexed = bool(indexed)
        self.members = Membership(index, sc.n, neighbours, cfg)
        self.leader = LeaderWatch(cfg)
        self.last_ref: np.ndarray | None = None

    def reference(self, t_ns: int, own, leader, lref, neighbours: dict, tracked=None):
        for j, got in neighbours.items():
            if tracked is not None and j not in tracked:
                self.members.vouch(j, t_ns)          # not listened to (out of reach): not judged
            elif got is not None:
                self.members.heard(j, got[0], got[1][POS])
        events = [(k, f"/quad{j}") for k, j in self.members.update(t_ns)]
        phase, ev = self.leader.update(t_ns, leader, lref)
        if ev is not None:
            events.append((ev, "leader"))
        if own is None or phase == "unknown":
            return None, events
        if phase == "gone" and self.last_ref is not None:
            return at_rest(self.last_ref), events
        sc = respaced(self.sc, self.members.size)
        nbs, nbi = [], []
        for j in sorted(neighbours):
            got = neighbours[j]
            if got is not None and t_ns - got[0] <= self.fresh_ns:
                nbs.append(got[1])
                nbi.append(j)
        obstacles = self.members.obstacles(t_ns, self.fresh_ns)
        extra = None
        if obstacles:
            dims = 4 if sc.use_yaw else 3
            extra = keep_clear_force(own[POS], obstacles, self.cfg.keep_clear_m, sc.k_rep, dims)
        idx, nbi = (self.index, nbi) if self.indexed else (None, None)
        if phase == "present":
            ref = self._law.reference(sc, own, leader, nbs, lref, index=idx, neighbour_indices=nbi,
                                      extra_force=extra, t_ns=t_ns)
        else:                                   # lost: around the leader's last known state, at rest
            ref = self._law.reference(sc, own, at_rest(self.leader.last_state), nbs, None, index=idx,
                                      neighbour_indices=nbi, extra_force=extra, t_ns=t_ns)
        self.last_ref = ref
        return ref, events
