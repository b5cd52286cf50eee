"""Artificial potentials of the leader–follower formation (thesis eq. 5.6–5.28, docs/readings.md §5).

All functions are batched over leading axes: positions ``P`` are ``(..., m)`` with
m = 3 (x, y, z in m) or m = 4 when the optional yaw component of eq. 5.13 is used.
Forces are the exact negative gradients of the potentials with respect to the
follower's own position P_i (eq. 5.28's doubled difference is a typo: the gradient
of ½k(r − d)² is k(r − d)(P_i − P_j)/r).
"""
from __future__ import annotations

import math

import numpy as np

__all__ = [
    "EPS", "formation_spacing", "attractive_potential", "attractive_force", "repulsive_potential", "repulsive_force",
    "spacing_spring_force"
]


#: distances below this are treated as coincident (m); the force direction is then undefined
EPS = 1e-9


def formation_spacing(n: int, radius: float) -> float:
    """Adjacent spacing d = 2 R sin(π/n) (eq. 5.6): the side of the regular n-gon inscribed in the circle.

    n = 1 gives 0 (a lone follower has no neighbour); n = 2 gives 2R (diametrically opposite).

    Parameters
    ----------
    n : int
        Number of followers, ≥ 1.
    radius : float
        Radius R of the formation circle around the leader, m, > 0.

    Returns
    -------
    float
        d, m.

    Raises
    ------
    ValueError
        For n < 1 or a radius ≤ 0.
    """
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    if radius <= 0:
        raise ValueError(f"radius must be > 0, got {radius}")
    return 0.0 if n == 1 else 2.0 * radius * math.sin(math.pi / n)


def _dist(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    diff = np.asarray(a, dtype=float) - np.asarray(b, dtype=float)
    return diff, np.linalg.norm(diff, axis=-1)


def attractive_potential(p_i: np.ndarray, p_0: np.ndarray, radius: float, k_att: float) -> np.ndarray:
    """Attractive potential U_att = ½ k_att (r_0i − R)² (eq. 5.7), r_0i = |P_i − P_0| (eq. 5.14).

    Parameters
    ----------
    p_i : array_like, shape (..., m)
        Follower positions (x, y, z in m; m = 4 adds ψ in rad, eq. 5.13).
    p_0 : array_like, shape (..., m)
        Leader position(s), same units.
    radius : float
        Desired leader distance R, m.
    k_att : float
        Attraction gain (the thesis gives no unit; with 1, as the scenarios use, F is in m and U in m²).

    Returns
    -------
    ndarray, shape (...)
        U_att.
    """
    _, r = _dist(p_i, p_0)
    return 0.5 * k_att * (r - radius) ** 2


def attractive_force(p_i: np.ndarray, p_0: np.ndarray, radius: float, k_att: float) -> np.ndarray:
    """Attraction to the circle, F_0 = −∇_(P_i) U_att = −k_att (r_0i − R)(P_i − P_0)/r_0i (eq. 5.23).

    At r_0i = 0 (follower on top of the leader) the direction is undefined; the force then points
    along +x with magnitude k_att R, so the follower is pushed out.

    Parameters
    ----------
    p_i : array_like, shape (..., m)
        Follower positions (x, y, z in m; m = 4 adds ψ in rad, eq. 5.13).
    p_0 : array_like, shape (..., m)
        Leader position(s), same units.
    radius : float
        Desired leader distance R, m.
    k_att : float
        Attraction gain (the thesis gives no unit; with 1, as the scenarios use, F is in m and U in m²).

    Returns
    -------
    ndarray, shape (..., m)
        F_0, towards the circle of radius R.
    """
    diff, r = _dist(p_i, p_0)
    r_safe = np.where(r > EPS, r, 1.0)
    f = (-k_att * (r - radius) / r_safe)[..., None] * diff
    if np.any(r <= EPS):
        unit = np.zeros(diff.shape[-1])
        unit[0] = 1.0
        f = np.where((r <= EPS)[..., None], k_att * radius * unit, f)
    return f


def repulsive_potential(p_i: np.ndarray, p_j: np.ndarray, d: float, k_rep: float) -> np.ndarray:
    """Repulsive potential U_rep = ½ k_rep (r_ij − d)² if r_ij < d, else 0 (eq. 5.8).

    Parameters
    ----------
    p_i : array_like, shape (..., m)
        Positions of follower i (x, y, z in m; m = 4 adds ψ in rad).
    p_j : array_like, shape (..., m)
        Positions of follower j, same units.
    d : float
        Adjacent spacing (eq. 5.6), m: no repulsion at or beyond it.
    k_rep : float
        Repulsion gain (the thesis gives no unit; with 1, as the scenarios use, F is in m and U in m²).

    Returns
    -------
    ndarray, shape (...)
        U_rep, ≥ 0.
    """
    _, r = _dist(p_i, p_j)
    return np.where(r < d, 0.5 * k_rep * (r - d) ** 2, 0.0)


def repulsive_force(p_i: np.ndarray, p_j: np.ndarray, d: float, k_rep: float) -> np.ndarray:
    """Repulsion F_ij = −∇_(P_i) U_rep = −k_rep (r_ij − d)(P_i − P_j)/r_ij for r_ij < d, else 0.

    Eq. 5.28 with the gradient fixed (docs/readings.md §5); it points from P_j to P_i (pushes i
    away). Coincident vehicles (r_ij = 0) are separated along ±x, by index-free convention: the
    caller gets +x for P_i and must give −x to P_j (``offsets.follower_forces`` does).

    Parameters
    ----------
    p_i : array_like, shape (..., m)
        Positions of follower i (x, y, z in m; m = 4 adds ψ in rad).
    p_j : array_like, shape (..., m)
        Positions of follower j, same units.
    d : float
        Adjacent spacing (eq. 5.6), m.
    k_rep : float
        Repulsion gain (the thesis gives no unit; with 1, as the scenarios use, F is in m and U in m²).

    Returns
    -------
    ndarray, shape (..., m)
        F_ij on follower i.
    """
    diff, r = _dist(p_i, p_j)
    r_safe = np.where(r > EPS, r, 1.0)
    mag = np.where(r < d, -k_rep * (r - d) / r_safe, 0.0)
    f = mag[..., None] * diff
    if np.any(r <= EPS):
        unit = np.zeros(diff.shape[-1])
        unit[0] = 1.0
        f = np.where((r <= EPS)[..., None], k_rep * d * unit, f)
    return f


def spacing_spring_force(P: np.ndarray, pairs: np.ndarray, d: float, k_spacing: float) -> np.ndarray:
    """The spacing spring (beyond the thesis; docs/formation.md "Spacing spring").

    On every follower, the attraction −k_spacing (r_ij − d)(P_i − P_j)/r_ij of its two nearest
    partners in ``pairs`` that are farther than d. Eq. 5.8 repels only: a pair too far apart is
    closed through a third follower pushing both ends, which fades as its own pairs reach d (a 30
    cm spacing error takes ~13 s to fall under 5 cm on the x case). On the regular n-gon each
    follower's two nearest are its ring neighbours, at exactly d, so the spring is zero there and
    the formation's equilibrium is the thesis's.

    Parameters
    ----------
    P : array_like, shape (n, m)
        Follower positions (x, y, z in m; a 4th column, ψ, is carried but not measured).
    pairs : array_like, shape (M, 2)
        Row indices into ``P`` of the sensed follower pairs.
    d : float
        Adjacent spacing (eq. 5.6), m.
    k_spacing : float
        Spring gain (with 1, the force is in m).

    Returns
    -------
    ndarray, shape (n, m)
        The spring force on each follower.
    """
    P = np.asarray(P, dtype=float)
    out = np.zeros_like(P)
    pairs = np.asarray(pairs, dtype=np.int64).reshape(-1, 2)
    for i in range(P.shape[0]):
        partners = np.concatenate([pairs[pairs[:, 0] == i, 1], pairs[pairs[:, 1] == i, 0]])
        if partners.size == 0:
            continue
        partners = np.unique(partners)
        diff = P[i] - P[partners]
        r = np.linalg.norm(diff[:, :3], axis=1)
        for j in np.argsort(r, kind="stable")[:2]:
            if r[j] > d and r[j] > EPS:
                out[i] += -k_spacing * (r[j] - d) / r[j] * diff[j]
    return out
