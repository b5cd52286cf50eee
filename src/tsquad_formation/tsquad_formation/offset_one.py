"""The offset law for one follower in float arithmetic: what ``formation_node`` computes each tick.

``offset_one`` is ``offsets.follower_offset`` (attraction eq. 5.23, repulsion eq. 5.28 with the
gradient read of docs/readings.md §5, the coincident tie-break along ±x, the spacing spring, an
extra force, the planar z rule and the step limit) written for one follower with the operations
in the same order as the batched numpy law, so the two agree bitwise on the follower's row
(``tests/formation/test_offset_one.py``). The batched form builds ~40 small arrays per call
(≈ 200 µs at 9 neighbours); this one ≈ 15 µs. No numba: a plain function is as fast at these
sizes once the arrays it would need are counted, and it has no start-up.

Positions are sequences of m floats (m = 3: x, y, z; m = 4 adds ψ, eq. 5.13).
"""
from __future__ import annotations

import math

from .potentials import EPS

__all__ = ["offset_one"]


def _norm(v) -> float:
    """|v| as ``np.linalg.norm(v, axis=-1)`` computes it for m ≤ 7 (a sequential sum of squares)."""
    s = 0.0
    for c in v:
        s += c * c
    return math.sqrt(s)


def offset_one(p_i, p_0, neighbours, radius: float, d: float, k_att: float, k_rep: float, tau: float,
               max_step: float = math.inf, planar: bool = False, index: int | None = None,
               neighbour_indices=None, extra_force=None, k_spacing: float = 0.0) -> list[float]:
    """o_i (m,) as a list: ``offsets.follower_offset`` with the same arguments (see there).

    ``neighbours``: sequence of k positions (m,); ``neighbour_indices`` their follower numbers
    for the tie-break (both with ``index``, or neither: this follower then counts as the lowest).
    """
    p_i = [float(c) for c in p_i]
    p_0 = [float(c) for c in p_0]
    m = len(p_i)
    nbs = [[float(c) for c in q] for q in neighbours]
    if (index is None) != (neighbour_indices is None):
        raise ValueError("give both index and neighbour_indices (or neither)")
    if neighbour_indices is not None and len(neighbour_indices) != len(nbs):
        raise ValueError(f"neighbour_indices has {len(neighbour_indices)} entries for {len(nbs)} neighbours")
    # attraction to the circle of radius R (eq. 5.23); on top of the leader: k_att R along +x
    rel = [p_i[c] - p_0[c] for c in range(m)]
    r = _norm(rel)
    if r > EPS:
        g = -k_att * (r - radius) / r
        force = [g * rel[c] for c in range(m)]
    else:
        force = [k_att * radius] + [0.0] * (m - 1)
    # repulsion (eq. 5.28): the numpy law adds every pair's term where this follower is the lower
    # of the two first, then those where it is the higher; the same order here
    lower = [True] * len(nbs) if index is None else [int(index) <= int(j) for j in neighbour_indices]
    for first in (True, False):
        for q, p_j in enumerate(nbs):
            if lower[q] is not first:
                continue
            diff = [p_i[c] - p_j[c] for c in range(m)] if first else [p_j[c] - p_i[c] for c in range(m)]
            rr = _norm(diff)
            if rr > EPS:
                mag = -k_rep * (rr - d) / rr if rr < d else 0.0
                f = [mag * diff[c] for c in range(m)]
            else:
                f = [k_rep * d] + [0.0] * (m - 1)
            for c in range(m):
                force[c] = force[c] + f[c] if first else force[c] + (-f[c])
    if k_spacing > 0 and nbs:
        # the two nearest partners (by position), stable order, each if farther than d
        diffs = [[p_i[c] - p_j[c] for c in range(m)] for p_j in nbs]
        dist = [_norm(v[:3]) for v in diffs]
        near = sorted(range(len(nbs)), key=dist.__getitem__)[:2]      # a stable sort, as argsort's
        spring = [0.0] * m
        for q in near:
            if dist[q] > d and dist[q] > EPS:
                g = -k_spacing * (dist[q] - d) / dist[q]
                for c in range(m):
                    spring[c] += g * diffs[q][c]
        force = [force[c] + spring[c] for c in range(m)]
    if extra_force is not None:
        force = [force[c] + float(extra_force[c]) for c in range(m)]
    move = [tau * force[c] for c in range(m)]
    if planar:
        move[2] = -rel[2]
    if math.isfinite(max_step):
        n = _norm(move)
        scale = max_step / max(n, EPS) if n > max_step else 1.0
        move = [move[c] * scale for c in range(m)]
    return [rel[c] + move[c] for c in range(m)]
