"""Wall-clock flights measured from ground truth: merging the hosts' records, network and partition figures.

Pure functions (no ROS, no root):

* ``truth_result``: the flight as a ``SimResult`` on the 10 ms grid t = 0 … duration from every
  vehicle's own state record (``tsquad_dynamics.state_record``, stamps on its host's clock,
  t = 0 at the launcher's start time ``t0_ns``), never from what crossed the impaired network;
  the leader's reference is the scenario's r_0(t) (what ``leader_node`` computes from the same
  t0), the followers' references as the ground received them (latest before t; only the ripple
  metric reads them).
* ``pose_ages``: ages (receive time − stamp) of the neighbour poses the formation nodes received
  during the flight; ``delivered_fraction``: how many of the poses the neighbours published
  during the flight reached each formation node that listens to them.
* ``partition_metrics``: per ``--partition``, the partitioned follower's largest radial error
  from the cut until it has rejoined, the least distance between any two vehicles meanwhile,
  and ``rejoin_s``: time after the heal until that follower's radial error and the spacing errors
  of its adjacent pairs are below ``band`` (5 cm) and stay there for ``hold_s`` (1 s, or to the
  end of the flight); ``None`` if it never does; ``rejoin_radial_s`` the same for the radial error
  alone (a pair left too far apart closes slowly: the field only repels, docs/formation.md).
"""
from __future__ import annotations

import numpy as np

from tsquad_dynamics.model import POS, PSI, VEL
from tsquad_formation.fleet_sim import SimResult
from tsquad_formation.formation_metrics import adjacent_pairs, min_pair_distance
from tsquad_formation.scenario import leader_reference

REJOIN_BAND_M = 0.05
REJOIN_HOLD_S = 1.0


def truth_result(sc, ops: str, records: list, refs: list, t0_ns: int, duration_s: float, step_ns: int,
                 wall_s: float) -> SimResult:
    """``records[k]``: vehicle k's state-record rows; ``refs[k]``: [(stamp ns, reference 12-vector)]."""
    n_steps = int(round(duration_s * 1e9 / step_ns))
    t = np.arange(n_steps + 1) * (step_ns / 1e9)
    when = t0_ns + np.arange(n_steps + 1, dtype=np.int64) * step_ns
    N = len(records)
    pos, vel, ref = np.zeros((t.size, N, 3)), np.zeros((t.size, N, 3)), np.zeros((t.size, N, 3))
    yaw = np.zeros((t.size, N))
    for k, rows in enumerate(records):
        if rows.size == 0:
            raise ValueError(f"vehicle {k}: empty state record")
        order = np.argsort(rows["stamp_ns"], kind="stable")
        s = (rows["stamp_ns"][order] - t0_ns).astype(float)
        x = rows["x"][order]
        q = (when - t0_ns).astype(float)
        for a, idx in enumerate(POS):
            pos[:, k, a] = np.interp(q, s, x[:, idx])
            vel[:, k, a] = np.interp(q, s, x[:, VEL[a]])
        yaw[:, k] = np.interp(q, s, np.unwrap(x[:, PSI]))
    for i, tt in enumerate(t):
        ref[i, 0] = leader_reference(sc, float(tt))[POS]
    for k in range(1, N):
        rs = sorted(refs[k] if k < len(refs) else [], key=lambda it: it[0])
        stamps = np.array([s for s, _ in rs], dtype=np.int64)
        j = np.searchsorted(stamps, when, side="left") - 1
        for i in range(t.size):
            ref[i, k] = rs[j[i]][1][POS] if j[i] >= 0 else pos[i, k]
    return SimResult(sc, str(ops), t, pos, vel, yaw, ref, wall_s)


def record_span(rows: np.ndarray, t0_ns: int) -> tuple[float, float]:
    """First and last stamp of a record, s after t0."""
    return (float(rows["stamp_ns"].min() - t0_ns) / 1e9, float(rows["stamp_ns"].max() - t0_ns) / 1e9)


def pose_ages(age_logs: dict, t0_ns: int, duration_s: float) -> dict:
    """``age_logs``: {receiver vehicle: rows (source vehicle, stamp ns, receive ns)} -> ages of the
    samples stamped within the flight: {"p50", "p99", "max", "samples"} in ms (None without samples)."""
    end = t0_ns + int(duration_s * 1e9)
    ages = []
    for rows in age_logs.values():
        rows = np.asarray(rows, dtype=np.int64).reshape(-1, 3)
        w = (rows[:, 1] >= t0_ns) & (rows[:, 1] <= end)
        ages.append((rows[w, 2] - rows[w, 1]) / 1e6)
    a = np.concatenate(ages) if ages else np.zeros(0)
    if a.size == 0:
        return {"p50": None, "p99": None, "max": None, "samples": 0}
    return {"p50": round(float(np.percentile(a, 50)), 3), "p99": round(float(np.percentile(a, 99)), 3),
            "max": round(float(a.max()), 3), "samples": int(a.size)}


def delivered_fraction(age_logs: dict, records: list, neighbours: dict, t0_ns: int, duration_s: float) -> float | None:
    """Distinct neighbour poses received / poses those neighbours published (record ``pose`` flag),
    both stamped within the flight, summed over every (formation node, neighbour) pair."""
    end = t0_ns + int(duration_s * 1e9)
    got = sent = 0
    for recv, srcs in neighbours.items():
        rows = np.asarray(age_logs.get(recv, np.zeros((0, 3))), dtype=np.int64).reshape(-1, 3)
        for j in srcs:
            rec = records[j]
            st = rec["stamp_ns"][(rec["pose"] == 1) & (rec["stamp_ns"] >= t0_ns) & (rec["stamp_ns"] <= end)]
            sent += st.size
            mine = rows[rows[:, 0] == j, 1]
            got += np.intersect1d(mine, st).size
    return round(got / sent, 4) if sent else None


def partition_metrics(result: SimResult, partitions: list, band: float = REJOIN_BAND_M,
                      hold_s: float = REJOIN_HOLD_S) -> list[dict]:
    sc = result.scenario
    t, pos = result.t, result.pos
    rel = pos[:, 1:, :] - pos[:, :1, :]
    radial = np.abs(np.linalg.norm(rel, axis=2) - sc.radius)              # (S, n)
    pairs = adjacent_pairs(rel)                                             # (S, P, 2) follower indices
    S = np.arange(t.size)[:, None]
    spacing = (np.abs(np.linalg.norm(rel[S, pairs[:, :, 0]] - rel[S, pairs[:, :, 1]], axis=2) - sc.spacing)
               if pairs.shape[1] else np.zeros((t.size, 0)))
    dt = float(t[1] - t[0]) if t.size > 1 else 0.01
    out = []
    for p in partitions:
        k = int(p.host[4:])
        if k == 0:                       # the leader cut off: every follower's errors count
            err = np.concatenate([radial, spacing], axis=1).max(axis=1) if spacing.size else radial.max(axis=1)
            rad = radial.max(axis=1)
        else:
            f = k - 1
            mine = (pairs[:, :, 0] == f) | (pairs[:, :, 1] == f)
            sp = np.where(mine, spacing, 0.0).max(axis=1) if spacing.size else np.zeros(t.size)
            rad = radial[:, f]
            err = np.maximum(rad, sp)
        heal = p.end_s
        rejoin = _back_within(t, err > band, heal, hold_s, dt)
        rejoin_radial = _back_within(t, rad > band, heal, hold_s, dt)
        upto = heal + (rejoin if rejoin is not None else np.inf)
        w = (t >= p.start_s) & (t <= upto)
        out.append({"host": p.host, "start_s": p.start_s, "duration_s": p.duration_s,
                    "max_radial_error_m": round(float(rad[w].max()), 4) if w.any() else None,
                    "min_separation_m": round(float(min_pair_distance(pos[w])), 4) if w.any() else None,
                    "rejoin_s": None if rejoin is None else round(rejoin, 3),
                    "rejoin_radial_s": None if rejoin_radial is None else round(rejoin_radial, 3),
                    "rejoin_band_m": band, "rejoin_hold_s": hold_s})
    return out


def _back_within(t: np.ndarray, bad: np.ndarray, heal: float, hold_s: float, dt: float) -> float | None:
    """Seconds after ``heal`` until ``bad`` is false for ``hold_s`` (or to the end); None if never."""
    if heal > t[-1]:
        return None
    hold = max(1, int(round(hold_s / dt)))
    for i in np.flatnonzero(t >= heal - 1e-9):
        if not bad[i:min(t.size, i + hold)].any():
            return float(t[i] - heal)
    return None
