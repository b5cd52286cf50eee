"""The offset law and the follower references (thesis eq. 5.3, 5.9; docs/readings.md §5).

Offset of follower i relative to the leader (position only, eq. 5.3 and §5.2):

    o_i = (P_i − P_0) + clip(τ (F_0 + Σ_j F_ij), s_max)

with F_0 the attraction to the circle of radius R (eq. 5.23) and F_ij the repulsion
from every sensed follower closer than d (eq. 5.28, gradient form). ``clip`` limits
the length of the move to ``s_max`` (m) so that a follower far from its place is not
handed a setpoint metres away (the LQR would answer with a violent tilt).

The follower reference (12,) is the leader's state with the offset added to the
position (eq. 5.3): velocity, yaw and yaw rate follow the leader, roll and pitch 0.
``mode="reference"`` uses the leader's published reference instead of its state.
"""
from __future__ import annotations

import numpy as np

from tsquad_dynamics.model import DPSI, POS, PSI, VEL

from .potentials import EPS, attractive_force, repulsive_force, spacing_spring_force

FEEDFORWARD_MODES = ("state", "reference")
#: the offset laws: ``thesis`` (the module doc, as printed) and ``anchored`` (``anchored_slots``)
LAWS = ("thesis", "anchored")


def limit_step(step: np.ndarray, max_step: float) -> np.ndarray:
    """Scale each row of ``step`` (..., m) down to Euclidean length ≤ ``max_step`` (m)."""
    step = np.asarray(step, dtype=float)
    if not np.isfinite(max_step):
        return step
    n = np.linalg.norm(step, axis=-1, keepdims=True)
    scale = np.where(n > max_step, max_step / np.maximum(n, EPS), 1.0)
    return step * scale


def follower_offset(p_i: np.ndarray, p_0: np.ndarray, neighbours: np.ndarray, radius: float,
                    d: float, k_att: float, k_rep: float, tau: float,
                    max_step: float = np.inf, planar: bool = False, index: int | None = None,
                    neighbour_indices=None, extra_force=None, k_spacing: float = 0.0) -> np.ndarray:
    """Offset o_i (m,) of one follower: what the ROS formation node computes per follower.

    p_i, p_0 : (m,) follower and leader position (m = 3, or 4 with yaw, eq. 5.13).
    neighbours : (k, m) positions of the followers it senses (within D; may be empty).
    radius R, d : desired leader distance and adjacent spacing, m. k_att, k_rep, tau : gains.
    planar : horizontal formation (see ``follower_offsets``).
    index, neighbour_indices : the follower's number and those of its neighbours (k,),
    used only to break the tie of coincident vehicles exactly as ``follower_offsets``
    and the fleet kernel do: of two coincident followers the lower index is pushed
    along +x, the higher along −x. Without them the follower counts as lower than all
    of its neighbours (+x; two nodes called without indices would push the same way).

    Same implementation as ``follower_offsets`` (it is called with this follower and its
    neighbours as the fleet), so the two agree to rounding.
    """
    p_i = np.asarray(p_i, dtype=float)
    nb = np.asarray(neighbours, dtype=float).reshape(-1, p_i.shape[-1])
    k = nb.shape[0]
    P = np.vstack([p_i[None, :], nb])
    pairs = np.stack([np.zeros(k, dtype=np.int64), np.arange(1, k + 1, dtype=np.int64)], axis=1)
    if index is None and neighbour_indices is None:
        order = None                    # row 0 (this follower) is the lowest
    else:
        if index is None or neighbour_indices is None:
            raise ValueError("give both index and neighbour_indices (or neither)")
        nbi = np.asarray(neighbour_indices, dtype=np.int64).reshape(-1)
        if nbi.shape[0] != k:
            raise ValueError(f"neighbour_indices has {nbi.shape[0]} entries for {k} neighbours")
        order = np.concatenate([[int(index)], nbi])
    extra = None if extra_force is None else np.vstack([np.reshape(extra_force, (1, -1)),
                                                        np.zeros((k, p_i.shape[-1]))])
    return follower_offsets(P, p_0, pairs, radius, d, k_att, k_rep, tau, max_step, planar=planar,
                            order=order, extra_force=extra, k_spacing=k_spacing)[0]


def follower_forces(P: np.ndarray, p_0: np.ndarray, pairs: np.ndarray, radius: float, d: float,
                    k_att: float, k_rep: float, order=None) -> np.ndarray:
    """Total force F_0 + Σ_j F_ij (n, m) on every follower; ``pairs`` (M, 2) index rows of P.

    Coincident pairs (r_ij = 0, direction undefined) are separated along ±x: the member
    with the lower ``order`` (n,) value — by default the lower row — gets +x, the other
    −x, whichever way round the pair is listed (the fleet kernel's rule).
    """
    P = np.asarray(P, dtype=float)
    force = attractive_force(P, np.asarray(p_0, dtype=float), radius, k_att)
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    if pairs.shape[0]:
        key = np.arange(P.shape[0]) if order is None else np.asarray(order)
        swap = key[pairs[:, 0]] > key[pairs[:, 1]]
        lo = np.where(swap, pairs[:, 1], pairs[:, 0])
        hi = np.where(swap, pairs[:, 0], pairs[:, 1])
        f = repulsive_force(P[lo], P[hi], d, k_rep)
        np.add.at(force, lo, f)
        np.add.at(force, hi, -f)
    return force


def follower_offsets(P: np.ndarray, p_0: np.ndarray, pairs: np.ndarray, radius: float, d: float,
                     k_att: float, k_rep: float, tau: float, max_step: float = np.inf,
                     planar: bool = False, order=None, extra_force=None, k_spacing: float = 0.0) -> np.ndarray:
    """Batched offset law: o (n, m) for followers at P (n, m), leader at p_0 (m,).

    ``planar``: a horizontal formation — the z part of each move τF is replaced by the
    way back to the leader's altitude (the free 3-D law has many equilibria on the sphere
    of radius R for n ≥ 4; in the leader's plane the regular n-gon is the only one).

    ``pairs`` (M, 2): the sensed follower pairs (``neighbours.neighbour_pairs``); pairs
    farther apart than d contribute nothing, so any superset of the pairs closer than
    d gives the same result. ``order`` (n,): the followers' numbers for the tie-break of
    coincident vehicles (``follower_forces``); default the row index. ``extra_force`` (n, m):
    forces added before the step limit (e.g. keeping clear of a silent vehicle's last position).
    ``k_spacing`` > 0 adds the spacing spring (beyond the thesis; ``potentials.spacing_spring_force``).
    """
    P = np.asarray(P, dtype=float)
    force = follower_forces(P, p_0, pairs, radius, d, k_att, k_rep, order=order)
    if k_spacing > 0:
        force = force + spacing_spring_force(P, pairs, d, k_spacing)
    if extra_force is not None:
        force = force + np.asarray(extra_force, dtype=float)
    rel = P - np.asarray(p_0, dtype=float)
    move = tau * force
    if planar:
        move[:, 2] = -rel[:, 2]
    return rel + limit_step(move, max_step)


def anchor_gain(anchor_time_s: float, rate_hz: float) -> float:
    """γ = 1 − exp(−Δt_f / T_a) of the anchored law's update (docs/formation.md eq. A2), Δt_f = 1/rate_hz."""
    return float(-np.expm1(-1.0 / (rate_hz * anchor_time_s)))


def law_gain(sc, rate_hz: float | None = None) -> float:
    """γ of a scenario's anchored law (``anchor_gain`` of its ``anchor_time_s`` at ``rate_hz``, default its
    formation rate); 0 for the law as printed (``sc.law == "thesis"``)."""
    if getattr(sc, "law", "thesis") != "anchored":
        return 0.0
    return anchor_gain(sc.anchor_time_s, rate_hz or sc.formation_rate_hz)


def anchored_slots(slots: np.ndarray, P: np.ndarray, p_0: np.ndarray, pairs: np.ndarray, radius: float, d: float,
                   k_att: float, k_rep: float, tau: float, gain: float, max_step: float = np.inf,
                   planar: bool = False, order=None, extra_force=None, k_spacing: float = 0.0) -> np.ndarray:
    """The anchored law's update (docs/formation.md "Anchored law", eq. A1–A2): new slots (n, m).

    Each follower i evaluates the law as printed (``follower_offset``) at its slot's position
    p̂_i = p_0 + s_i instead of its measured position, against the neighbours' measured positions
    P_j (``pairs`` as in ``follower_offsets``), and moves its slot by the fraction ``gain`` (γ,
    ``anchor_gain``) of that step: s_i ← s_i + γ clip(τ F(p̂_i), s_max). ``slots``, ``P`` (n, m), ``p_0`` (m,).
    """
    slots = np.asarray(slots, dtype=float)
    P = np.asarray(P, dtype=float)
    p_0 = np.asarray(p_0, dtype=float)
    n = P.shape[0]
    nbrs: list[list[int]] = [[] for _ in range(n)]
    for i, j in np.asarray(pairs, dtype=np.int64).reshape(-1, 2):
        nbrs[i].append(int(j))
        nbrs[j].append(int(i))
    key = np.arange(n) if order is None else np.asarray(order)
    out = np.empty_like(slots)
    for i in range(n):
        js = sorted(nbrs[i])
        own = p_0 + slots[i]
        o = follower_offset(own, p_0, P[js], radius, d, k_att, k_rep, tau, max_step, planar=planar,
                            index=int(key[i]), neighbour_indices=key[js],
                            extra_force=None if extra_force is None else extra_force[i], k_spacing=k_spacing)
        out[i] = slots[i] + gain * (o - (own - p_0))
    return out


def follower_references(leader_state: np.ndarray, offsets: np.ndarray, mode: str = "state",
                        leader_ref: np.ndarray | None = None) -> np.ndarray:
    """References r_i = x_0 + x_i^OFF (n, 12) (eq. 5.3) for offsets (n, 3) or (n, 4).

    ``mode="state"``: x_0 is the leader's measured state (eq. 5.3 as written);
    ``mode="reference"``: x_0 is the leader's own reference ``leader_ref`` (12,).
    Position = x_0 position + offset; velocity, yaw, yaw rate = the leader's; roll,
    pitch and their rates 0. With a 4-column offset the yaw gets the 4th column added.
    """
    if mode not in FEEDFORWARD_MODES:
        raise ValueError(f"mode must be one of {FEEDFORWARD_MODES}, got {mode!r}")
    src = np.asarray(leader_state if mode == "state" else leader_ref, dtype=float)
    off = np.asarray(offsets, dtype=float)
    n = off.shape[0]
    r = np.zeros((n, 12))
    r[:, POS] = src[POS] + off[:, :3]
    r[:, VEL] = src[VEL]
    r[:, PSI] = src[PSI] + (off[:, 3] if off.shape[1] > 3 else 0.0)
    r[:, DPSI] = src[DPSI]
    return r
