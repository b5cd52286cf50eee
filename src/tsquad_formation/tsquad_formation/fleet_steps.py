"""One step of the offline fleet's numpy loops, shared by ``fleet_sim`` (air starts), ``ground_loop``
(take-off and landing) and ``mujoco_loop``: the formation law at step k and the recording of a sample."""
from __future__ import annotations

import numpy as np

from tsquad_dynamics.model import POS, PSI, VEL

from .neighbours import neighbour_pairs
from .offsets import anchored_slots, follower_offsets, follower_references, law_gain
from .scenario import Scenario

__all__ = ["law_step", "record_step"]


def law_step(sc: Scenario, x: np.ndarray, k: int, spu: int, m: int, off: np.ndarray, ref: np.ndarray,
             lref_k: np.ndarray) -> np.ndarray:
    """The numpy formation law at step ``k``: the offsets every ``spu`` steps (on (x, y, z), or with ψ
    when ``m`` = 4: ``follower_offsets`` for the law as printed, ``anchored_slots`` for the anchored law,
    whose slots start where the followers are), then ``ref`` (N, 12) in place: row 0 the leader's
    ``lref_k``, rows 1.. eq. 5.3. Returns the offsets (n, m) in force."""
    if k % spu == 0:
        P = x[:, POS + ([PSI] if m == 4 else [])]
        pairs = neighbour_pairs(P[1:, :3], sc.sensing_range)
        gain = law_gain(sc)
        if gain > 0:
            off = anchored_slots(P[1:] - P[0] if k == 0 else off, P[1:], P[0], pairs, sc.radius, sc.spacing,
                                 sc.k_att, sc.k_rep, sc.tau, gain, sc.max_step, planar=sc.planar,
                                 k_spacing=sc.k_spacing)
        else:
            off = follower_offsets(P[1:], P[0], pairs, sc.radius, sc.spacing, sc.k_att, sc.k_rep, sc.tau,
                                   sc.max_step, planar=sc.planar, k_spacing=sc.k_spacing)
    ref[0] = lref_k
    ref[1:] = follower_references(x[0], off, sc.feedforward, lref_k)
    return off


def record_step(recs, s: int, x: np.ndarray, ref: np.ndarray) -> None:
    """Recording slot ``s`` of ``recs`` = (pos, vel, yaw, ref): the fleet's positions, velocities, yaws and
    position references."""
    rec_pos, rec_vel, rec_yaw, rec_ref = recs
    rec_pos[s] = x[:, POS]
    rec_vel[s] = x[:, VEL]
    rec_yaw[s] = x[:, PSI]
    rec_ref[s] = ref[:, POS]
