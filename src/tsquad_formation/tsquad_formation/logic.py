"""What ``formation_node`` decides, without ROS: the follower's reference from its inputs (thesis §5).

``follower_reference`` is the offset law of the offline fleet simulator applied to one
follower (in float arithmetic, ``offset_one``: bitwise the batched law's row); ``FollowerLaw``
holds it per follower with the state the anchored law needs (docs/formation.md "Anchored law");
``tsquad_controller.logic.StampedHistory`` keeps each input's last stamped values so the node
(and the offline simulation of the graph, ``tsquad_bringup.graph.metrics``) uses inputs stamped
strictly before each tick.
"""
from __future__ import annotations

import math

import numpy as np

from tsquad_dynamics.model import DPSI, DX, DY, DZ, PSI, X, Y, Z

from .offset_one import offset_one
from .offsets import FEEDFORWARD_MODES

__all__ = [
    "follower_reference", "follower_number", "SHAPE_PARAMETERS", "reshaped", "reference_from_offset",
    "FollowerLaw"
]


def follower_reference(sc, own: np.ndarray, leader: np.ndarray, neighbours: list[np.ndarray],
                       leader_ref: np.ndarray | None, index: int | None = None,
                       neighbour_indices=None, extra_force=None, own_at=None, offset_out=None) -> np.ndarray:
    """r_i (12,) of one follower from states (12,) — the offset law of the offline simulator.

    Only the position (and yaw) of ``own`` and ``neighbours`` are read; ``leader`` is the full
    state (feed-forward). The neighbours within the sensing range D (position distance ≤ D, as
    ``neighbours.neighbours_of``) enter ``offset_one.offset_one`` — ``offsets.follower_offset``
    for one follower, bitwise — with ``index`` / ``neighbour_indices`` (the followers' numbers, for
    the tie-break of coincident followers; both or neither) and the scenario's ``planar``;
    ``extra_force`` (m,): a force added to the field's before the step limit (the keep-clear
    repulsion of ``membership``). Then eq. 5.3 as ``offsets.follower_references``: the leader's
    state, or its reference (the scenario's ``follower_feedforward``), plus the offset.

    ``own_at`` (m,): evaluate the law at this position instead of ``own``'s (the anchored law's slot,
    ``FollowerLaw``; ``own`` still picks the neighbours in range); ``offset_out``: a list of m that
    receives the offset o_i."""
    if (index is None) != (neighbour_indices is None):
        index = neighbour_indices = None
    own_l = np.asarray(own, dtype=float).tolist()
    idx = _IDX_YAW if sc.use_yaw else _IDX
    D = sc.sensing_range
    px, py, pz = own_l[6], own_l[8], own_l[10]
    nb, nbi = [], []
    for q, state in enumerate(neighbours):
        s = np.asarray(state, dtype=float).tolist()
        dx, dy, dz = s[6] - px, s[8] - py, s[10] - pz
        if math.sqrt(dx * dx + dy * dy + dz * dz) <= D:
            nb.append([s[c] for c in idx])
            if neighbour_indices is not None:
                nbi.append(int(neighbour_indices[q]))
    lead = np.asarray(leader, dtype=float).tolist()
    off = offset_one([own_l[c] for c in idx] if own_at is None else list(own_at), [lead[c] for c in idx], nb,
                     sc.radius, sc.spacing, sc.k_att,
                     sc.k_rep, sc.tau, sc.max_step, planar=bool(sc.planar),
                     index=None if index is None else int(index), neighbour_indices=None if index is None else nbi,
                     extra_force=None if extra_force is None else np.asarray(extra_force, dtype=float).tolist(),
                     k_spacing=float(getattr(sc, "k_spacing", 0.0)))
    if offset_out is not None:
        offset_out[:] = off
    return reference_from_offset(sc, off, lead, leader_ref)


def reference_from_offset(sc, off, leader, leader_ref) -> np.ndarray:
    """Eq. 5.3 as ``offsets.follower_references`` for one follower: r_i (12,) from its offset ``off``
    (m,), the leader's state (12,) or, with ``follower_feedforward: reference``, its reference."""
    lead = np.asarray(leader, dtype=float).tolist()
    mode = sc.feedforward if (sc.feedforward == "state" or leader_ref is not None) else "state"
    if mode not in FEEDFORWARD_MODES:
        raise ValueError(f"mode must be one of {FEEDFORWARD_MODES}, got {mode!r}")
    src = lead if mode == "state" else np.asarray(leader_ref, dtype=float).tolist()
    r = [0.0] * 12
    r[X], r[Y], r[Z] = src[X] + off[0], src[Y] + off[1], src[Z] + off[2]
    r[DX], r[DY], r[DZ] = src[DX], src[DY], src[DZ]
    r[PSI] = src[PSI] + (off[3] if len(off) > 3 else 0.0)
    r[DPSI] = src[DPSI]
    return np.array(r)


#: the state entries the law reads: position, and yaw with the scenario's ``use_yaw`` (eq. 5.13)
_IDX, _IDX_YAW = (X, Y, Z), (X, Y, Z, PSI)


class FollowerLaw:
    """One follower's offset law with its state, what ``membership.FollowerDecision`` calls each tick.

    ``law: thesis`` (the scenario's): ``follower_reference`` as printed, stateless. ``law: anchored``
    (docs/formation.md "Anchored law", eq. A1–A2): the follower keeps a slot s (m,) relative to the
    leader, started at its own position minus the leader's; each tick evaluates the law as printed at
    the slot's position p_0 + s (not at its measured position) and moves the slot by
    γ = 1 − exp(−Δt/T_a) of that step, Δt the time since the previous tick (``t_ns``; without it one
    formation period), T_a the scenario's ``anchor_time_s``; r_i = x_0 + s (eq. 5.3). The offline
    loops (``offsets.anchored_slots``, ``fleet_kernel.anchored_kernel``, ``comm_kernel``) run the same."""

    def __init__(self):
        self.slot: list[float] | None = None
        self.t_ns: int | None = None

    def reset(self) -> None:
        self.slot, self.t_ns = None, None

    def reference(self, sc, own, leader, neighbours, leader_ref, index=None, neighbour_indices=None,
                  extra_force=None, t_ns: int | None = None) -> np.ndarray:
        """r_i (12,): ``follower_reference``'s arguments, and the tick's time ``t_ns`` (ns) for Δt."""
        if getattr(sc, "law", "thesis") != "anchored":
            return follower_reference(sc, own, leader, neighbours, leader_ref, index, neighbour_indices, extra_force)
        idx = _IDX_YAW if sc.use_yaw else _IDX
        own_l, lead_l = np.asarray(own, dtype=float).tolist(), np.asarray(leader, dtype=float).tolist()
        p0 = [lead_l[c] for c in idx]
        if self.slot is None or len(self.slot) != len(idx):
            self.slot = [own_l[c] - p0[q] for q, c in enumerate(idx)]
        dt = 1.0 / sc.formation_rate_hz if (t_ns is None or self.t_ns is None) else max(0.0, (t_ns - self.t_ns) * 1e-9)
        self.t_ns = t_ns
        at = [p0[q] + self.slot[q] for q in range(len(idx))]
        off = [0.0] * len(idx)
        follower_reference(sc, own, leader, neighbours, None, index, neighbour_indices, extra_force, own_at=at,
                           offset_out=off)
        gain = -math.expm1(-dt / sc.anchor_time_s)
        self.slot = [self.slot[q] + gain * (off[q] - (at[q] - p0[q])) for q in range(len(idx))]
        return reference_from_offset(sc, self.slot, leader, leader_ref)


def follower_number(ns: str, prefix: str):
    """k of ``<prefix>k`` (None for a namespace of another form)."""
    tail = ns.rstrip("/")
    p = prefix.rstrip("/")
    if tail.startswith(p) and tail[len(p):].isdigit():
        return int(tail[len(p):])
    return None


#: formation-node parameters that may change in flight (the shape of the formation)
SHAPE_PARAMETERS = ("radius_m", "k_att", "k_rep", "k_spacing")


def reshaped(sc, base, name: str, value):
    """The scenario ``sc`` with one shape parameter changed in flight; ConfigError names a bad value.

    ``radius_m``: R (> 0; 0 = the scenario file's, ``base.radius``), with d = 2R sin(π/n)
    (eq. 5.6) and the sensing range D rescaled as ``scenario.with_overrides`` does;
    ``k_att`` / ``k_rep``: the attraction / repulsion gains (> 0, eq. 5.23, 5.28); ``k_spacing``: the
    spacing spring's gain (≥ 0, 0 = the law as printed; ``potentials.spacing_spring_force``)."""
    from dataclasses import replace

    from tsquad_msgs_py.params_file import ConfigError

    from .scenario import with_overrides
    v = float(value)
    if name == "radius_m":
        R = base.radius if v == 0 else v
        shaped = with_overrides(base, None, R)
        return replace(sc, radius=shaped.radius, spacing=shaped.spacing, sensing_range=shaped.sensing_range)
    if name in ("k_att", "k_rep"):
        if not (v > 0 and np.isfinite(v)):
            raise ConfigError("ROS parameters", name, f"must be > 0, got {value!r}")
        return replace(sc, **{name: v})
    if name == "k_spacing":
        if not (v >= 0 and np.isfinite(v)):
            raise ConfigError("ROS parameters", name, f"must be >= 0, got {value!r}")
        return replace(sc, k_spacing=v)
    raise ConfigError("ROS parameters", name, f"cannot change in flight (shape parameters: {SHAPE_PARAMETERS})")
