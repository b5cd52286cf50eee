"""The figures of a flight with faults (no ROS): formation errors over the members present, per fault.

Definitions (metrics.json ``faults[]``, docs/faults.md):

* a vehicle is **present** at a tick when the launcher has its odometry from the 50 ms up to it; an
  absent vehicle is held at its last known position (not interpolated across the gap);
* the **formation error** at a tick is the largest of the present followers' radial errors
  | |P_i − P_0| − R | and spacing errors: with ``on_dropout: respace`` the adjacent pairs on the ring
  against d = 2R sin(π/m) for the m followers present; with ``keep`` each follower's nearest
  present neighbour against d of the full fleet;
* per fault, the **window** runs from the fault (``at_s``) to the next fault (or the end);
  ``detected_s``: from the fault to the first reaction the fleet logged (an event, see
  ``tsquad_msgs_py.events``; for a formation node, when its controller's reference timed out);
  ``recovered_s``: from the fault to the first tick after which the formation error stays below
  ``RECOVERY_BAND_M`` to the end of the window (0: it never left the band; null: never back);
  ``respaced_s`` and ``radial_recovered_s`` the same for the spacing and the radial errors alone;
  ``restarted_s`` when a respawn started,
  ``back_s`` when the restarted part worked again (its first reference, command or pose),
  ``recovered_after_back_s``;
  ``max_radial_error_m``, ``min_separation_m`` (present vehicles, leader included) over the window;
  ``altitude_loss_m``: the target vehicle's largest drop below its altitude at the fault.
"""
from __future__ import annotations

import math

import numpy as np

from tsquad_formation.formation_metrics import adjacent_pairs

RECOVERY_BAND_M = 0.05
PRESENT_TOL_S = 0.05


def presence(t_s: np.ndarray, stamps_s: np.ndarray, tol_s: float = PRESENT_TOL_S) -> np.ndarray:
    """(T,) bool: a sample stamped within the ``tol_s`` before each t (or at it)."""
    st = np.sort(np.asarray(stamps_s, dtype=float))
    if st.size == 0:
        return np.zeros(len(t_s), dtype=bool)
    j = np.searchsorted(st, np.asarray(t_s) + 1e-9, side="right") - 1      # the latest stamp <= t
    ok = j >= 0
    out = np.zeros(len(t_s), dtype=bool)
    out[ok] = np.asarray(t_s)[ok] - st[j[ok]] <= tol_s + 1e-9
    return out


def hold_absent(pos: np.ndarray, present: np.ndarray) -> np.ndarray:
    """Positions (T, N, 3) with every absent sample replaced by the vehicle's last present one."""
    out = np.array(pos, dtype=float)
    for k in range(pos.shape[1]):
        idx = np.where(present[:, k], np.arange(len(pos)), -1)
        idx = np.maximum.accumulate(idx)
        ok = idx >= 0
        out[ok, k] = pos[idx[ok], k]
    return out


def spacing_for(m: int, radius: float) -> float:
    return 0.0 if m < 2 else 2.0 * radius * math.sin(math.pi / m)


def formation_errors(pos: np.ndarray, present: np.ndarray, radius: float, n: int, on_dropout: str = "respace"):
    """(radial (T,), spacing (T,), members (T,)): the largest radial and spacing error of the present
    followers at each tick (module doc), and how many followers were present."""
    T = pos.shape[0]
    radial, spacing = np.zeros(T), np.zeros(T)
    members = present[:, 1:].sum(axis=1)
    patterns = {}
    for s in range(T):
        patterns.setdefault(tuple(present[s, 1:]), []).append(s)
    for pat, rows in patterns.items():
        F = [i + 1 for i, p in enumerate(pat) if p]
        rows = np.asarray(rows)
        if not F:
            continue
        rel = pos[rows][:, F] - pos[rows][:, :1]
        radial[rows] = np.abs(np.linalg.norm(rel, axis=2) - radius).max(axis=1)
        m = len(F)
        if m < 2:
            continue
        if on_dropout == "respace":
            pairs = adjacent_pairs(rel)
            S = np.arange(len(rows))[:, None]
            d = np.linalg.norm(rel[S, pairs[:, :, 0]] - rel[S, pairs[:, :, 1]], axis=2)
            spacing[rows] = np.abs(d - spacing_for(m, radius)).max(axis=1)
        else:
            diff = rel[:, :, None, :] - rel[:, None, :, :]
            dist = np.linalg.norm(diff, axis=3) + np.eye(m)[None] * 1e9
            spacing[rows] = np.abs(dist.min(axis=2) - spacing_for(n, radius)).max(axis=1)
    return radial, spacing, members


def min_separation(pos: np.ndarray, present: np.ndarray) -> float:
    """Least distance between two present vehicles over the samples (inf with fewer than two)."""
    best = math.inf
    N = pos.shape[1]
    for i in range(N):
        for j in range(i + 1, N):
            both = present[:, i] & present[:, j]
            if both.any():
                best = min(best, float(np.linalg.norm(pos[both, i] - pos[both, j], axis=1).min()))
    return best


def recovered_after(t: np.ndarray, err: np.ndarray, window: np.ndarray, at_s: float,
                    band: float = RECOVERY_BAND_M):
    """Seconds from ``at_s`` to the first tick of the window after which err stays < band (None: never)."""
    idx = np.flatnonzero(window)
    if idx.size == 0:
        return None
    bad = idx[err[idx] >= band]
    if bad.size == 0:
        return 0.0
    if bad[-1] == idx[-1]:
        return None
    return float(t[bad[-1] + 1] - at_s)


#: events that show the fleet reacted to each kind of fault, the one ``detected_s`` reports first:
#: the other followers dropping a vehicle, the plant's failsafe, the lost leader; the clock's
#: lock-step drop (on the first late step) only when none of those came
def reaction_events(kind: str, vehicle: int, node: str | None) -> list[tuple[str, str]]:
    ns = f"/quad{vehicle}"
    lead = [("leader_lost", "leader")] if vehicle == 0 else []
    back = [("leader_back", "leader")] if vehicle == 0 else []
    if kind in ("kill", "stop", "partition"):
        if node in (None, "dynamics"):
            return [("member_lost", ns), ("lockstep_drop", f"{ns}/cmd_wrench")] + lead
        if node == "controller":
            return [("failsafe_hold", ns), ("lockstep_drop", f"{ns}/cmd_wrench")]
        if node == "leader":
            return [("leader_lost", "leader")]
        return []
    if node in (None, "dynamics"):
        return [("member_back", ns), ("lockstep_readmit", f"{ns}/cmd_wrench")] + back
    if node == "controller":
        return [("failsafe_recovered", ns), ("lockstep_readmit", f"{ns}/cmd_wrench")]
    if node == "leader":
        return [("leader_back", "leader")]
    return []


def detected_after(events: list[dict], wanted: list[tuple[str, str]], at_s: float, end_s: float):
    """Seconds to the first reaction of the first kind in ``wanted`` (priority order) that happened."""
    for w in wanted:
        ts = [e["t_s"] for e in events if (e["kind"], e["subject"]) == w and at_s - 1e-6 <= e["t_s"] <= end_s]
        if ts:
            return round(min(ts) - at_s, 3)
    return None


def reactions(events: list[dict], wanted: list[tuple[str, str]], at_s: float, end_s: float) -> dict:
    """{event kind: seconds from the fault to its first occurrence} of the reactions in the window."""
    out: dict = {}
    for e in events:
        if (e["kind"], e["subject"]) in wanted and at_s - 1e-6 <= e["t_s"] <= end_s and e["kind"] not in out:
            out[e["kind"]] = round(e["t_s"] - at_s, 3)
    return out


def fault_figures(fault, at_s: float, end_s: float, t, pos, present, radial, spacing, err, events,
                  ref_stamps_s=None, reference_timeout_s: float = 0.3, respawns=(), radius: float = 0.0) -> dict:
    """The figures of one fault (module doc). ``fault``: ``faults.Fault``; ``pos`` held where absent."""
    w = (t >= at_s - 1e-9) & (t < end_s - 1e-9) if end_s < t[-1] else (t >= at_s - 1e-9)
    out = {"kind": fault.kind, "target": fault.target, "spec": fault.spec, "at_s": round(at_s, 3)}
    det = _detected(fault, at_s, end_s, events, ref_stamps_s, reference_timeout_s)
    out["detected_s"] = det
    # every reaction in the window, the recovery too (for a kill/stop: the events a restart would show)
    seen = reaction_events(fault.kind, fault.vehicle, fault.node)
    if fault.kind != "restart":
        seen = seen + reaction_events("restart", fault.vehicle, fault.node)
    out["reactions"] = reactions(events, seen, at_s, end_s)
    out["recovered_s"] = recovered_after(t, err, w, at_s)
    out["respaced_s"] = recovered_after(t, spacing, w, at_s)     # the spacing alone (members present)
    out["radial_recovered_s"] = recovered_after(t, radial, w, at_s)   # the radial errors alone
    out["max_radial_error_m"] = round(float(radial[w].max()), 4) if w.any() else None
    sep = min_separation(pos[w], present[w]) if w.any() else math.inf
    out["min_separation_m"] = round(sep, 4) if math.isfinite(sep) else None
    out["max_formation_error_m"] = round(float(err[w].max()), 4) if w.any() else None
    k = fault.vehicle
    i0 = int(np.searchsorted(t, at_s))
    zw = w & present[:, k]
    out["altitude_loss_m"] = (round(max(0.0, float(pos[min(i0, len(t) - 1), k, 2] - pos[zw, k, 2].min())), 4)
                              if zw.any() and present[min(i0, len(t) - 1), k] else None)
    rs = [r["t_s"] for r in respawns if r["node"].startswith(fault.namespace + "/") and at_s <= r["t_s"] <= end_s
          and r["why"] == "respawn" and (fault.node is None or r["node"].endswith("/" + fault.node))]
    out["restarted_s"] = round(min(rs) - at_s, 3) if rs else None
    if out["restarted_s"] is not None and out["recovered_s"] is not None:
        out["recovered_after_restart_s"] = round(out["recovered_s"] - out["restarted_s"], 3)
    back = _back(fault, at_s, end_s, out["restarted_s"], out["reactions"], ref_stamps_s)
    out["back_s"] = back
    if back is not None and out["recovered_s"] is not None:
        out["recovered_after_back_s"] = round(max(0.0, out["recovered_s"] - back), 3)
    if k == 0 and fault.kind in ("kill", "stop", "partition") and det is not None:
        out.update(_leader_hold(t, pos, present, w, at_s + det, radius))
    return out


def _detected(fault, at_s: float, end_s: float, events, ref_stamps_s, reference_timeout_s: float):
    """``detected_s``: seconds to the fleet's first reaction (``reaction_events``); for a formation
    node without one, from its reference stamps (s): a killed or stopped one's controller holds once
    the last reference is ``reference_timeout_s`` old, a restarted one is seen at its first new one."""
    det = detected_after(events, reaction_events(fault.kind, fault.vehicle, fault.node), at_s, end_s)
    if det is None and fault.node == "formation" and ref_stamps_s is not None:
        rs = np.asarray(ref_stamps_s, dtype=float)
        if fault.kind in ("kill", "stop"):          # its controller holds hover once the reference is this old
            before = rs[rs <= at_s + 1e-9]
            det = round(float(before.max()) + reference_timeout_s - at_s, 3) if before.size else None
        else:                                       # back: its first reference after the restart
            after = rs[rs >= at_s]
            det = round(float(after.min()) - at_s, 3) if after.size else None
    return det


def _back(fault, at_s: float, end_s: float, restarted_s, reactions_s: dict, ref_stamps_s):
    """``back_s``: seconds to when the restarted part worked again (start-up takes wall time, seconds
    on a busy machine): a formation node's first reference after its (re)start, else the reaction
    that says so (``reactions_s``: {event kind: s})."""
    if fault.node == "formation" and ref_stamps_s is not None:
        start = at_s + (restarted_s or 0.0) if fault.kind != "restart" else at_s
        rs = np.asarray(ref_stamps_s, dtype=float)
        later = rs[(rs > start) & (rs <= end_s)] if (fault.kind == "restart" or restarted_s is not None) else []
        return round(float(np.min(later)) - at_s, 3) if len(later) else None
    key = {"controller": "failsafe_recovered", "leader": "leader_back"}.get(fault.node, "member_back")
    return reactions_s.get(key)


def _leader_hold(t, pos, present, w, td: float, radius: float) -> dict:
    """The leader is gone from ``td`` (s): the followers hold the formation around its last known
    state; how far they drift (``hold_drift_m``) and off the circle of ``radius`` m they get
    (``hold_radial_error_m``) in the window ``w``. pos (S, N, 3) m, present (S, N)."""
    hold = w & (t >= td)
    j = min(int(np.searchsorted(t, td)), len(t) - 1)
    if not hold.any():
        return {}
    fol = [i for i in range(1, pos.shape[1]) if present[hold, i].all()]
    drift = [float(np.linalg.norm(pos[hold, i] - pos[j, i], axis=1).max()) for i in fol]
    p0 = pos[j, 0]
    rad = [float(np.abs(np.linalg.norm(pos[hold, i] - p0, axis=1) - radius).max()) for i in fol]
    out = {"hold_drift_m": round(max(drift), 4) if drift else None}
    if rad:
        out["hold_radial_error_m"] = round(max(rad), 4)
    return out


def measure(faults_at: list, t, pos, present, radius: float, n: int, on_dropout: str, events,
            ref_stamps_s=None, reference_timeout_s: float = 0.3, respawns=()):
    """(per-fault figures, series): ``faults_at`` [(Fault, at_s)] in time order; ``series`` the
    formation error over time (dict of arrays) for CSV and plot."""
    held = hold_absent(pos, present)
    radial, spacing, members = formation_errors(held, present, radius, n, on_dropout)
    err = np.maximum(radial, spacing)
    out = []
    for i, (fault, at_s) in enumerate(faults_at):
        end_s = faults_at[i + 1][1] if i + 1 < len(faults_at) else float(t[-1]) + 1.0
        refs = None if ref_stamps_s is None else ref_stamps_s[fault.vehicle]
        out.append(fault_figures(fault, at_s, end_s, t, held, present, radial, spacing, err, events, refs,
                                 reference_timeout_s, respawns, radius))
    return out, {"t_s": t, "radial_max_m": radial, "spacing_max_m": spacing, "formation_error_m": err,
                 "members": members}


def longest_gaps(stamps_by_vehicle: list) -> list[float]:
    """Per vehicle the longest gap between consecutive odometry stamps, s (one step = no gap)."""
    out = []
    for st in stamps_by_vehicle:
        s = np.sort(np.asarray(st, dtype=float))
        out.append(float(np.diff(s).max()) if s.size > 1 else float("inf"))
    return out
