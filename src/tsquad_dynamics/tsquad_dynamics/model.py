"""Nonlinear quadrotor model (thesis eq. 3.2-3.3, read as docs/readings.md §2 fixes).

State ``x`` is ``(N, 12)``: (φ, φ̇, θ, θ̇, ψ, ψ̇, x, ẋ, y, ẏ, z, ż) in rad, rad/s, m, m/s
(eq. 3.5, world frame ENU, z up). Input ``u`` is ``(N, 4)``: total thrust u1 (N) and
the generalised inputs u2, u3 (N) and u4 (N·m/m, see eq. 3.3). All functions are
batched over the leading axis and accept a single vehicle as shape ``(12,)``/``(4,)``.
"""
from __future__ import annotations

import math

import numpy as np

from .params import QuadParams

__all__ = [
    "PHI", "DPHI", "THETA", "DTHETA", "PSI", "DPSI", "X", "DX", "Y", "DY", "Z", "DZ", "STATE_NAMES",
    "STATE_UNITS", "POS", "VEL", "ANG", "wrap_angle", "rotor_speeds_sq", "inputs_from_speeds_sq", "saturate",
    "saturate_one", "residual_speed", "derivatives", "f", "f_smooth", "hover_input", "RATES", "ground_contact"
]


#: Index of each state in the 12-vector (eq. 3.5).
PHI, DPHI, THETA, DTHETA, PSI, DPSI, X, DX, Y, DY, Z, DZ = range(12)
STATE_NAMES = ("phi", "dphi", "theta", "dtheta", "psi", "dpsi", "x", "dx", "y", "dy", "z", "dz")
STATE_UNITS = ("rad", "rad/s", "rad", "rad/s", "rad", "rad/s", "m", "m/s", "m", "m/s", "m", "m/s")
POS = [X, Y, Z]
VEL = [DX, DY, DZ]
ANG = [PHI, THETA, PSI]
#: every rate and velocity of the state: what the ground constraint zeroes on contact
RATES = [DPHI, DTHETA, DPSI, DX, DY, DZ]


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Wrap angles to (−π, π] (docs/readings.md §1).

    Parameters
    ----------
    a : array_like, shape (...)
        Angles, rad.

    Returns
    -------
    ndarray, shape (...)
        The same angles in (−π, π], rad.
    """
    w = np.pi - np.mod(np.pi - np.asarray(a, dtype=float), 2.0 * np.pi)
    return np.where(w <= -np.pi, w + 2.0 * np.pi, w)


def rotor_speeds_sq(u: np.ndarray, p: QuadParams) -> np.ndarray:
    """Squared rotor speeds ω_i² that produce ``u``: eq. 3.3 inverted, not clipped.

    Parameters
    ----------
    u : array_like, shape (..., 4)
        Input (u1, u2, u3, u4): total thrust u1 in N and the roll, pitch and yaw inputs u2, u3, u4
        in N, whose torques are l u2, l u3, l u4 in N·m (eq. 3.2-3.3, docs/readings.md §1).
    p : QuadParams
        Quadrotor parameters; uses the thrust factor b and the drag factor d (Table 3.4).

    Returns
    -------
    ndarray, shape (..., 4)
        ω_1² … ω_4², rad²/s²; may be negative or above ω_max² (see :func:`saturate`).
    """
    u = np.asarray(u, dtype=float)
    s = u[..., 0] / p.b
    a = u[..., 1] / p.b           # ω4² − ω2²
    c = u[..., 2] / p.b           # ω3² − ω1²
    y = u[..., 3] / p.d           # ω1² − ω2² + ω3² − ω4²
    odd = 0.5 * (s + y)           # ω1² + ω3²
    even = 0.5 * (s - y)          # ω2² + ω4²
    return np.stack([0.5 * (odd - c), 0.5 * (even - a), 0.5 * (odd + c), 0.5 * (even + a)], axis=-1)


def inputs_from_speeds_sq(w2: np.ndarray, p: QuadParams) -> np.ndarray:
    """Inputs from squared rotor speeds: eq. 3.3.

    Parameters
    ----------
    w2 : array_like, shape (..., 4)
        ω_1² … ω_4², rad²/s².
    p : QuadParams
        Quadrotor parameters; uses b and d (Table 3.4).

    Returns
    -------
    ndarray, shape (..., 4)
        u1 = b Σω_i², u2 = b(ω_4² − ω_2²), u3 = b(ω_3² − ω_1²), u4 = d(ω_1² − ω_2² + ω_3² − ω_4²):
        thrust in N and the roll, pitch and yaw inputs in N.
    """
    w2 = np.asarray(w2, dtype=float)
    w1, w2_, w3, w4 = w2[..., 0], w2[..., 1], w2[..., 2], w2[..., 3]
    return np.stack([p.b * (w1 + w2_ + w3 + w4), p.b * (w4 - w2_), p.b * (w3 - w1),
                     p.d * (w1 - w2_ + w3 - w4)], axis=-1)


def saturate(u: np.ndarray, p: QuadParams) -> tuple[np.ndarray, np.ndarray]:
    """Actuator saturation: each ω_i² clipped to [0, ω_max²] (docs/readings.md §2).

    Parameters
    ----------
    u : array_like, shape (..., 4)
        Commanded input. Input (u1, u2, u3, u4): total thrust u1 in N and the roll, pitch and yaw inputs u2, u3, u4
        in N, whose torques are l u2, l u3, l u4 in N·m (eq. 3.2-3.3, docs/readings.md §1).
    p : QuadParams
        Quadrotor parameters; uses b, d and the rotor speed limit ω_max (rad/s).

    Returns
    -------
    u_applied : ndarray, shape (..., 4)
        The input the plant receives (eq. 3.3 of the clipped speeds), units as ``u``.
    omega_r : ndarray, shape (...)
        Residual rotor speed Ω_r = ω1 − ω2 + ω3 − ω4 of the clipped speeds, rad/s (eq. 3.3).
    """
    w2 = np.clip(rotor_speeds_sq(u, p), 0.0, p.omega_max ** 2)
    w = np.sqrt(w2)
    omega_r = w[..., 0] - w[..., 1] + w[..., 2] - w[..., 3]
    return inputs_from_speeds_sq(w2, p), omega_r


def saturate_one(u, p: QuadParams) -> tuple[tuple[float, float, float, float], float]:
    """:func:`saturate` for one command, in float arithmetic.

    The same operations in the same order as ``saturate`` (eq. 3.3 inverted, ω_i² clipped to
    [0, ω_max²], eq. 3.3), so the two agree bitwise (``tests/core/test_model.py``); a plant node
    saturates each 100 Hz command, where the batched numpy form costs ~15 small array calls.

    Parameters
    ----------
    u : sequence of 4 float
        Commanded (u1, u2, u3, u4): thrust in N, roll, pitch and yaw inputs in N.
    p : QuadParams
        Quadrotor parameters; uses b, d and ω_max (rad/s).

    Returns
    -------
    u_applied : tuple of 4 float
        The input the plant receives, units as ``u``.
    omega_r : float
        Residual rotor speed Ω_r of the clipped speeds, rad/s.
    """
    u1, u2, u3, u4 = (float(v) for v in u)
    b, dd, top = p.b, p.d, p.omega_max ** 2
    s, a, c, y = u1 / b, u2 / b, u3 / b, u4 / dd
    odd, even = 0.5 * (s + y), 0.5 * (s - y)
    w1, w2, w3, w4 = (min(max(v, 0.0), top) for v in (0.5 * (odd - c), 0.5 * (even - a),
                                                       0.5 * (odd + c), 0.5 * (even + a)))
    omega_r = math.sqrt(w1) - math.sqrt(w2) + math.sqrt(w3) - math.sqrt(w4)
    return (b * (w1 + w2 + w3 + w4), b * (w4 - w2), b * (w3 - w1), dd * (w1 - w2 + w3 - w4)), omega_r


def residual_speed(u: np.ndarray, p: QuadParams) -> np.ndarray:
    """Residual rotor speed Ω_r(u) without clipping; the form that is linearised (eq. 3.7).

    Smooth wherever every ω_i² > 0; negative ω_i² count as zero speed.

    Parameters
    ----------
    u : array_like, shape (..., 4)
        Input (u1, u2, u3, u4): total thrust u1 in N and the roll, pitch and yaw inputs u2, u3, u4
        in N, whose torques are l u2, l u3, l u4 in N·m (eq. 3.2-3.3, docs/readings.md §1).
    p : QuadParams
        Quadrotor parameters; uses b and d.

    Returns
    -------
    ndarray, shape (...)
        Ω_r = ω1 − ω2 + ω3 − ω4, rad/s (eq. 3.3).
    """
    w = np.sqrt(np.maximum(rotor_speeds_sq(u, p), 0.0))
    return w[..., 0] - w[..., 1] + w[..., 2] - w[..., 3]


def derivatives(x: np.ndarray, u: np.ndarray, omega_r: np.ndarray, p: QuadParams,
                disturbance: np.ndarray | None = None) -> np.ndarray:
    """ẋ = f(x, u) of eq. 3.2 for an input that is already applied (saturated).

    Parameters
    ----------
    x : array_like, shape (N, 12) or (12,)
        State (φ, φ̇, θ, θ̇, ψ, ψ̇, x, ẋ, y, ẏ, z, ż) in rad, rad/s, m, m/s (eq. 3.5).
    u : ndarray, shape (N, 4) or (4,)
        Applied input: thrust u1 in N, roll, pitch and yaw inputs u2, u3, u4 in N.
    omega_r : ndarray, shape (N,) or ()
        Residual rotor speed Ω_r, rad/s (gyroscopic terms of φ̈ and θ̈).
    p : QuadParams
        Quadrotor parameters (Table 3.4 and docs/readings.md §2).
    disturbance : ndarray, shape (N, 3), optional
        External force in the world frame, N (wind gusts); added to the translational rows as F/m.

    Returns
    -------
    ndarray, shape of ``x``
        Time derivative of the state: rad/s, rad/s², m/s, m/s².
    """
    x = np.asarray(x, dtype=float)
    phi, dphi, theta, dtheta, psi, dpsi = (x[..., i] for i in range(6))
    dx, dy, dz = x[..., DX], x[..., DY], x[..., DZ]
    u1, u2, u3, u4 = (u[..., i] for i in range(4))
    cphi, sphi = np.cos(phi), np.sin(phi)
    cth, sth = np.cos(theta), np.sin(theta)
    cpsi, spsi = np.cos(psi), np.sin(psi)
    out = np.empty_like(x)
    out[..., PHI] = dphi
    out[..., DPHI] = (dtheta * dpsi * (p.Iy - p.Iz) / p.Ix - (p.Jr / p.Ix) * omega_r * dtheta
                      - (p.Kfax / p.Ix) * dphi * np.abs(dphi) + (p.l / p.Ix) * u2)
    out[..., THETA] = dtheta
    out[..., DTHETA] = (dphi * dpsi * (p.Iz - p.Ix) / p.Iy + (p.Jr / p.Iy) * omega_r * dphi
                        - (p.Kfay / p.Iy) * dtheta * np.abs(dtheta) + (p.l / p.Iy) * u3)
    out[..., PSI] = dpsi
    out[..., DPSI] = (dphi * dtheta * (p.Ix - p.Iy) / p.Iz
                      - (p.Kfaz / p.Iz) * dpsi * np.abs(dpsi) + (p.l / p.Iz) * u4)
    thrust = u1 / p.m
    out[..., X] = dx
    out[..., DX] = -(p.Kftx / p.m) * dx + (cphi * sth * cpsi + sphi * spsi) * thrust
    out[..., Y] = dy
    out[..., DY] = -(p.Kfty / p.m) * dy + (cphi * sth * spsi - sphi * cpsi) * thrust
    out[..., Z] = dz
    out[..., DZ] = -(p.Kftz / p.m) * dz - p.g + (cphi * cth) * thrust
    if disturbance is not None:
        out[..., [DX, DY, DZ]] += np.asarray(disturbance, dtype=float) / p.m
    return out


def f(x: np.ndarray, u: np.ndarray, p: QuadParams, disturbance: np.ndarray | None = None) -> np.ndarray:
    """Nonlinear plant ẋ = f(x, sat(u)): eq. 3.2 with rotor saturation (docs/readings.md §2).

    Parameters
    ----------
    x : array_like, shape (N, 12) or (12,)
        State (φ, φ̇, θ, θ̇, ψ, ψ̇, x, ẋ, y, ẏ, z, ż) in rad, rad/s, m, m/s (eq. 3.5).
    u : array_like, shape (N, 4) or (4,)
        Commanded input (thrust in N; roll, pitch, yaw inputs in N), saturated first (:func:`saturate`).
    p : QuadParams
        Quadrotor parameters.
    disturbance : ndarray, shape (N, 3), optional
        External force in the world frame, N.

    Returns
    -------
    ndarray, shape of ``x``
        Time derivative of the state: rad/s, rad/s², m/s, m/s².
    """
    u_applied, omega_r = saturate(u, p)
    return derivatives(x, u_applied, omega_r, p, disturbance)


def f_smooth(x: np.ndarray, u: np.ndarray, p: QuadParams) -> np.ndarray:
    """Eq. 3.2 without saturation (Ω_r = Ω_r(u)): the function that is linearised (eq. 3.7).

    Parameters
    ----------
    x : array_like, shape (N, 12) or (12,)
        State in rad, rad/s, m, m/s (eq. 3.5).
    u : array_like, shape (N, 4) or (4,)
        Input (thrust in N; roll, pitch, yaw inputs in N), applied as given.
    p : QuadParams
        Quadrotor parameters.

    Returns
    -------
    ndarray, shape of ``x``
        Time derivative of the state: rad/s, rad/s², m/s, m/s².
    """
    return derivatives(x, np.asarray(u, dtype=float), residual_speed(u, p), p)


def ground_contact(x: np.ndarray) -> np.ndarray:
    """The ground of the nonlinear and T-S plants, applied after each integration step, in place.

    A vehicle whose step ends below z = 0 (the centre of mass of a vehicle standing on its gear, where
    the MuJoCo model's ground is too, ``mjcf``) is put back at z = 0 with every rate and velocity zeroed
    (``RATES``): it does not sink, slide or spin on the ground; its attitude stays. Above z = 0 nothing
    changes.

    Parameters
    ----------
    x : ndarray, shape (N, 12) or (12,)
        State(s) in eq. 3.5's order (angles rad, positions m, rates rad/s and m/s), changed in place.

    Returns
    -------
    ndarray of bool, shape (N,) or ()
        Which vehicles were in contact (below z = 0) and were put back on the ground.
    """
    below = x[..., Z] < 0.0
    if np.any(below):
        x[..., Z] = np.where(below, 0.0, x[..., Z])
        for i in RATES:
            x[..., i] = np.where(below, 0.0, x[..., i])
    return below


def hover_input(x: np.ndarray, p: QuadParams, min_cos: float = 0.2) -> np.ndarray:
    """Tilt-compensated hover thrust u_ff = (m g /(cos φ cos θ), 0, 0, 0) (docs/readings.md §4).

    Parameters
    ----------
    x : array_like, shape (N, 12) or (12,)
        States; only φ and θ (rad) are read.
    p : QuadParams
        Quadrotor parameters; uses the mass m (kg) and g (m/s²).
    min_cos : float
        Lower bound of cos φ cos θ (dimensionless), so the thrust stays finite at large tilts.

    Returns
    -------
    ndarray, shape (N, 4) or (4,)
        u_ff: thrust m g /max(cos φ cos θ, min_cos) in N, the other three inputs 0.
    """
    x = np.asarray(x, dtype=float)
    c = np.maximum(np.cos(x[..., PHI]) * np.cos(x[..., THETA]), min_cos)
    u = np.zeros(x.shape[:-1] + (4,))
    u[..., 0] = p.m * p.g / c
    return u
