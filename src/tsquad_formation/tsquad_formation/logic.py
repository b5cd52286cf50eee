"""What ``formation_node`` decides, without ROS: the follower's reference from its inputs (thesis §5).

``follower_reference`` is the offset law of the offline fleet simulator applied to one
follower; ``tsquad_controller.logic.StampedHistory`` keeps each input's last stamped values so the node (and the offline
simulation of the graph, ``tsquad_bringup.graph_metrics``) uses inputs stamped strictly
before each tick.
"""
from __future__ import annotations

import numpy as np

from tsquad_dynamics.model import POS, PSI

from .neighbours import neighbours_of
from .offsets import follower_offset, follower_references


def follower_reference(sc, own: np.ndarray, leader: np.ndarray, neighbours: list[np.ndarray],
                       leader_ref: np.ndarray | None, index: int | None = None,
                       neighbour_indices=None, extra_force=None) -> np.ndarray:
    """r_i (12,) of one follower from states (12,) — the offset law of the offline simulator.

    Only the position (and yaw) of ``own`` and ``neighbours`` are read; ``leader`` is the full
    state (feed-forward). ``index`` / ``neighbour_indices`` (the followers' numbers, for the
    tie-break of coincident followers; both or neither) and the scenario's ``planar`` go to
    ``offsets.follower_offset`` as in ``follower_offsets``. ``extra_force`` (m,): a force added to
    the field's before the step limit (the keep-clear repulsion of ``membership``)."""
    idx = POS + ([PSI] if sc.use_yaw else [])
    p_i, p_0 = own[idx], leader[idx]
    nbs = list(neighbours)
    P3 = np.vstack([np.asarray(own, dtype=float)[POS][None, :]]
                   + [np.asarray(nb, dtype=float)[POS][None, :] for nb in nbs])
    _, rows = neighbours_of(0, P3, sc.sensing_range, return_indices=True)
    nb = np.asarray([nbs[r - 1][idx] for r in rows], dtype=float).reshape(-1, len(idx))
    nbi = None if index is None or neighbour_indices is None else [int(neighbour_indices[r - 1]) for r in rows]
    off = follower_offset(p_i, p_0, nb, sc.radius, sc.spacing, sc.k_att, sc.k_rep, sc.tau, sc.max_step,
                          planar=bool(sc.planar), index=None if nbi is None else int(index), neighbour_indices=nbi,
                          extra_force=extra_force, k_spacing=float(getattr(sc, "k_spacing", 0.0)))
    mode = sc.feedforward if (sc.feedforward == "state" or leader_ref is not None) else "state"
    return follower_references(leader, off[None, :], mode, leader_ref)[0]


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
