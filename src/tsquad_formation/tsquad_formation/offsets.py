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

__all__ = [
    "FEEDFORWARD_MODES", "limit_step", "follower_offset", "follower_forces", "follower_offsets",
    "follower_references", "LAWS", "anchor_gain", "law_gain", "anchored_slots"
]


FEEDFORWARD_MODES = ("state", "reference")
#: the offset laws: ``thesis`` (the module doc, as printed) and ``anchored`` (``anchored_slots``)
LAWS = ("thesis", "anchored")


def limit_step(step: np.ndarray, max_step: float) -> np.ndarray:
    """Scale each row of ``step`` down to a Euclidean length of at most ``max_step``.

    Parameters
    ----------
    step : array_like, shape (..., m)
        Moves, m.
    max_step : float
        Longest move, m; ``inf`` leaves every row as it is.

    Returns
    -------
    ndarray, shape (..., m)
        The moves, each no longer than ``max_step`` and in its own direction.
    """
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
    """Offset o_i of one follower (eq. 5.3, 5.9): what the ROS formation node computes per follower.

    Same implementation as :func:`follower_offsets` (called with this follower and its neighbours
    as the fleet), so the two agree to rounding.

    Parameters
    ----------
    p_i : array_like, shape (m,)
        Follower position (x, y, z in m; m = 4 adds ψ in rad, eq. 5.13).
    p_0 : array_like, shape (m,)
        Leader position, same units.
    neighbours : array_like, shape (k, m)
        Positions of the followers it senses (within D; k may be 0).
    radius : float
        Desired leader distance R, m.
    d : float
        Adjacent spacing (eq. 5.6), m.
    k_att : float
        Attraction gain (eq. 5.7; with 1, forces are in m).
    k_rep : float
        Repulsion gain (eq. 5.8).
    tau : float
        Step gain τ of the offset law (dimensionless: τ F is a move in m).
    max_step : float
        Longest move per update, m (docs/readings.md §5: 0.5 m).
    planar : bool
        A horizontal formation (see :func:`follower_offsets`).
    index : int, optional
        The follower's number, for the tie-break of coincident vehicles: of two coincident followers
        the lower number is pushed along +x, the higher along −x (as :func:`follower_offsets` and the
        fleet kernel do). Without it the follower counts as lower than all of its neighbours.
    neighbour_indices : array_like of int, shape (k,), optional
        The neighbours' numbers; given together with ``index``.
    extra_force : array_like, shape (m,), optional
        A force added before the step limit (e.g. keeping clear of a silent vehicle), in force units.
    k_spacing : float
        Gain of the spacing spring (beyond the thesis; 0 disables it).

    Returns
    -------
    ndarray, shape (m,)
        o_i = (P_i − P_0) + clip(τ F, max_step), m.

    Raises
    ------
    ValueError
        If only one of ``index`` and ``neighbour_indices`` is given, or their lengths differ.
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
    """Total force F_0 + Σ_j F_ij on every follower (eq. 5.23 and 5.28 in gradient form).

    Coincident pairs (r_ij = 0, direction undefined) are separated along ±x: the member with the
    lower ``order`` value (by default the lower row) gets +x, the other −x, whichever way round the
    pair is listed (the fleet kernel's rule).

    Parameters
    ----------
    P : array_like, shape (n, m)
        Follower positions (x, y, z in m; m = 4 adds ψ in rad).
    p_0 : array_like, shape (m,)
        Leader position, same units.
    pairs : array_like, shape (M, 2)
        Row indices into ``P`` of the sensed pairs; pairs farther apart than d add nothing.
    radius : float
        Desired leader distance R, m.
    d : float
        Adjacent spacing (eq. 5.6), m.
    k_att : float
        Attraction gain (eq. 5.7; with 1, forces are in m).
    k_rep : float
        Repulsion gain (eq. 5.8).
    order : array_like of int, shape (n,), optional
        The followers' numbers for the tie-break; default the row index.

    Returns
    -------
    ndarray, shape (n, m)
        The force on each follower.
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
    """Batched offset law o_i = (P_i − P_0) + clip(τ (F_0 + Σ_j F_ij), max_step) (eq. 5.3, 5.9).

    ``planar``: a horizontal formation, the z part of each move τF replaced by the way back to the
    leader's altitude (the free 3-D law has many equilibria on the sphere of radius R for n ≥ 4; in
    the leader's plane the regular n-gon is the only one).

    Parameters
    ----------
    P : array_like, shape (n, m)
        Follower positions (x, y, z in m; m = 4 adds ψ in rad, eq. 5.13).
    p_0 : array_like, shape (m,)
        Leader position, same units.
    pairs : array_like, shape (M, 2)
        The sensed follower pairs (``neighbours.neighbour_pairs``); any superset of the pairs closer
        than d gives the same result.
    radius : float
        Desired leader distance R, m.
    d : float
        Adjacent spacing (eq. 5.6), m.
    k_att : float
        Attraction gain (eq. 5.7; with 1, forces are in m).
    k_rep : float
        Repulsion gain (eq. 5.8).
    tau : float
        Step gain τ (dimensionless: τ F is a move in m).
    max_step : float
        Longest move per update, m.
    planar : bool
        Keep the formation in the leader's horizontal plane.
    order : array_like of int, shape (n,), optional
        The followers' numbers for the tie-break of coincident vehicles (:func:`follower_forces`).
    extra_force : array_like, shape (n, m), optional
        Forces added before the step limit (e.g. keeping clear of a silent vehicle's last position).
    k_spacing : float
        Gain of the spacing spring (``potentials.spacing_spring_force``); 0 disables it.

    Returns
    -------
    ndarray, shape (n, m)
        The offsets o_i, m (and rad in a 4th column).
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
    """γ = 1 − exp(−Δt_f / T_a) of the anchored law's update (docs/formation.md eq. A2), Δt_f = 1/rate_hz.

    Parameters
    ----------
    anchor_time_s : float
        The anchored law's time constant T_a, s (> 0).
    rate_hz : float
        The offset law's update rate, Hz (> 0).

    Returns
    -------
    float
        γ in (0, 1), dimensionless: the fraction of the printed law's step a slot moves per update.
    """
    return float(-np.expm1(-1.0 / (rate_hz * anchor_time_s)))


def law_gain(sc, rate_hz: float | None = None) -> float:
    """γ of a scenario's anchored law; 0 for the law as printed.

    Parameters
    ----------
    sc : Scenario
        Its ``law`` (``thesis`` or ``anchored``), ``anchor_time_s`` (s) and ``formation_rate_hz`` (Hz).
    rate_hz : float, optional
        The update rate, Hz (None: the scenario's formation rate).

    Returns
    -------
    float
        ``anchor_gain(sc.anchor_time_s, rate_hz)`` for ``law: anchored``, else 0.
    """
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
    ``anchor_gain``) of that step: s_i ← s_i + γ clip(τ F(p̂_i), s_max).

    Parameters
    ----------
    slots : array_like, shape (n, m)
        The followers' slots s_i relative to the leader (m; ψ in rad when m = 4).
    P : array_like, shape (n, m)
        Follower positions (x, y, z in m; m = 4 adds ψ in rad, eq. 5.13).
    p_0 : array_like, shape (m,)
        Leader position, same units.
    pairs : array_like, shape (M, 2)
        The sensed follower pairs (``neighbours.neighbour_pairs``).
    radius : float
        Desired leader distance R, m.
    d : float
        Adjacent spacing (eq. 5.6), m.
    k_att : float
        Attraction gain (eq. 5.7).
    k_rep : float
        Repulsion gain (eq. 5.8).
    tau : float
        Step gain τ (dimensionless: τ F is a move in m).
    gain : float
        γ (``anchor_gain``), dimensionless, in (0, 1].
    max_step : float
        Longest move of the printed law per update, m.
    planar : bool
        Keep the formation in the leader's horizontal plane.
    order : array_like of int, shape (n,), optional
        The followers' numbers for the tie-break of coincident vehicles (:func:`follower_forces`).
    extra_force : array_like, shape (n, m), optional
        Forces added before the step limit.
    k_spacing : float
        Gain of the spacing spring (``potentials.spacing_spring_force``); 0 disables it.

    Returns
    -------
    ndarray, shape (n, m)
        The new slots, same units as ``slots``.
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
    """Follower references r_i = x_0 + o_i (eq. 5.3).

    Position = x_0's position + offset; velocity, yaw and yaw rate = the leader's; roll, pitch and
    their rates 0. With a 4-column offset the yaw gets the 4th column added.

    Parameters
    ----------
    leader_state : array_like, shape (12,)
        The leader's measured state (eq. 3.5), rad, rad/s, m, m/s.
    offsets : array_like, shape (n, 3) or (n, 4)
        Offsets o_i, m (4th column ψ, rad).
    mode : {"state", "reference"}
        x_0 is the leader's state (eq. 5.3 as written) or its reference ``leader_ref``
        (docs/readings.md §5, the default of the formation node).
    leader_ref : array_like, shape (12,), optional
        The leader's reference, for ``mode="reference"``.

    Returns
    -------
    ndarray, shape (n, 12)
        References, units of eq. 3.5.

    Raises
    ------
    ValueError
        For an unknown ``mode``.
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
