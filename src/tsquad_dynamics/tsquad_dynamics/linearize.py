"""Exact linearisation of the nonlinear model at operating points (docs/readings.md §3, eq. 3.7-3.9).

A_i = ∂f/∂x and B_i = ∂f/∂u of eq. 3.2 (without saturation, Ω_r = Ω_r(u)) at
(x_i, u_i), analytic. The thesis's a1…a19 / b1…b6 (eq. 3.10-3.11) approximate these.
"""
from __future__ import annotations

import numpy as np

from tsquad_dynamics.model import (
    DPHI,
    DPSI,
    DTHETA,
    DX,
    DY,
    DZ,
    PHI,
    PSI,
    THETA,
    X,
    Y,
    Z,
    f_smooth,
    hover_input,
    residual_speed,
    rotor_speeds_sq,
)
from tsquad_dynamics.params import QuadParams
from tsquad_dynamics.ts_model import TSModel

from .operating_points import OperatingPoints

__all__ = ["operating_input", "jacobians", "local_models", "ts_model"]


def operating_input(x0: np.ndarray, p: QuadParams) -> np.ndarray:
    """Operating inputs u_i = (m g /(cos φ_i cos θ_i), 0, 0, 0) (docs/readings.md §3).

    Parameters
    ----------
    x0 : ndarray, shape (M, 12)
        Operating states (eq. 3.5 units: rad, rad/s, m, m/s); only φ_i and θ_i are read.
    p : QuadParams
        Quadrotor parameters; uses m (kg) and g (m/s²).

    Returns
    -------
    ndarray, shape (M, 4)
        u_i: hover thrust of each tilted point in N, the other inputs 0.
    """
    return hover_input(x0, p, min_cos=1e-6)


def jacobians(x0: np.ndarray, u0: np.ndarray, p: QuadParams) -> tuple[np.ndarray, np.ndarray]:
    """Analytic A = ∂f/∂x and B = ∂f/∂u of eq. 3.2 (unsaturated) at one point (eq. 3.7-3.8).

    B includes ∂Ω_r/∂u in the gyroscopic rows of φ̈ and θ̈ (Ω_r depends on u through the rotor
    speeds), terms the printed b1…b6 (eq. 3.11) drop (docs/readings.md §3).

    Parameters
    ----------
    x0 : ndarray, shape (12,)
        Operating state, rad, rad/s, m, m/s (eq. 3.5).
    u0 : ndarray, shape (4,)
        Operating input: thrust in N, roll, pitch and yaw inputs in N.
    p : QuadParams
        Quadrotor parameters.

    Returns
    -------
    A : ndarray, shape (12, 12)
        State Jacobian: each entry in the unit of its row of ẋ per unit of its column of x.
    B : ndarray, shape (12, 4)
        Input Jacobian: each entry in the unit of its row of ẋ per N of input.

    Raises
    ------
    ValueError
        If ``u0`` leaves a rotor at zero speed, where Ω_r is not differentiable.
    """
    phi, dphi, theta, dtheta, psi, dpsi = x0[:6]
    u1 = u0[0]
    om = float(residual_speed(u0, p))
    # ∂Ω_r/∂u: Ω_r = Σ s_i sqrt(w_i), w = M u (eq. 3.3 inverted, linear in u)
    mix = rotor_speeds_sq(np.eye(4), p).T          # column k = w(e_k): mix[i, k] = ∂w_i/∂u_k
    w = rotor_speeds_sq(u0, p)
    if np.any(w <= 0):
        raise ValueError("operating input leaves a rotor at zero speed; Ω_r is not differentiable")
    s = np.array([1.0, -1.0, 1.0, -1.0])
    dom_du = (s / (2.0 * np.sqrt(w))) @ mix
    a1, a2, a3 = (p.Iy - p.Iz) / p.Ix, (p.Iz - p.Ix) / p.Iy, (p.Ix - p.Iy) / p.Iz
    j1, j2 = p.Jr / p.Ix, p.Jr / p.Iy
    cf, sf, ct, st, cp, sp = (np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta),
                              np.cos(psi), np.sin(psi))
    T = u1 / p.m
    A = np.zeros((12, 12))
    for pos, vel in ((PHI, DPHI), (THETA, DTHETA), (PSI, DPSI), (X, DX), (Y, DY), (Z, DZ)):
        A[pos, vel] = 1.0
    A[DPHI, DPHI] = -2.0 * p.Kfax / p.Ix * abs(dphi)
    A[DPHI, DTHETA] = a1 * dpsi - j1 * om
    A[DPHI, DPSI] = a1 * dtheta
    A[DTHETA, DPHI] = a2 * dpsi + j2 * om
    A[DTHETA, DTHETA] = -2.0 * p.Kfay / p.Iy * abs(dtheta)
    A[DTHETA, DPSI] = a2 * dphi
    A[DPSI, DPHI] = a3 * dtheta
    A[DPSI, DTHETA] = a3 * dphi
    A[DPSI, DPSI] = -2.0 * p.Kfaz / p.Iz * abs(dpsi)
    A[DX, PHI] = (-sf * st * cp + cf * sp) * T
    A[DX, THETA] = cf * ct * cp * T
    A[DX, PSI] = (-cf * st * sp + sf * cp) * T
    A[DX, DX] = -p.Kftx / p.m
    A[DY, PHI] = (-sf * st * sp - cf * cp) * T
    A[DY, THETA] = cf * ct * sp * T
    A[DY, PSI] = (cf * st * cp + sf * sp) * T
    A[DY, DY] = -p.Kfty / p.m
    A[DZ, PHI] = -sf * ct * T
    A[DZ, THETA] = -cf * st * T
    A[DZ, DZ] = -p.Kftz / p.m
    B = np.zeros((12, 4))
    B[DPHI, 1] = p.l / p.Ix
    B[DPHI] += -j1 * dtheta * dom_du
    B[DTHETA, 2] = p.l / p.Iy
    B[DTHETA] += j2 * dphi * dom_du
    B[DPSI, 3] = p.l / p.Iz
    B[DX, 0] = (cf * st * cp + sf * sp) / p.m
    B[DY, 0] = (cf * st * sp - sf * cp) / p.m
    B[DZ, 0] = cf * ct / p.m
    return A, B


def local_models(ops: OperatingPoints, p: QuadParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The affine local models (A_i, B_i, d_i) of an operating-point set (eq. 3.7-3.9).

    d_i = f(x_i, u_i) − A_i x_i − B_i u_i (eq. 3.9), so each affine model A_i x + B_i u + d_i
    equals the nonlinear model at its own operating point.

    Parameters
    ----------
    ops : OperatingPoints
        The M operating points (Table 3.1 or 3.5).
    p : QuadParams
        Quadrotor parameters.

    Returns
    -------
    A : ndarray, shape (M, 12, 12)
        State matrices.
    B : ndarray, shape (M, 12, 4)
        Input matrices.
    d : ndarray, shape (M, 12)
        Affine terms, in the units of ẋ.
    """
    u0 = operating_input(ops.states, p)
    A = np.empty((ops.size, 12, 12))
    B = np.empty((ops.size, 12, 4))
    for i in range(ops.size):
        A[i], B[i] = jacobians(ops.states[i], u0[i], p)
    f0 = f_smooth(ops.states, u0, p)
    d = f0 - np.einsum("mij,mj->mi", A, ops.states) - np.einsum("mij,mj->mi", B, u0)
    return A, B, d


def ts_model(ops: OperatingPoints, p: QuadParams) -> TSModel:
    """The T-S fuzzy model of an operating-point set: eq. 3.13 with the affine terms d_i.

    Parameters
    ----------
    ops : OperatingPoints
        The M operating points with their membership centres and dispersions (Tables 3.1-3.3, 3.5-3.6).
    p : QuadParams
        Quadrotor parameters.

    Returns
    -------
    TSModel
        The local models of :func:`local_models` and the memberships of ``ops``.
    """
    A, B, d = local_models(ops, p)
    return TSModel(A=A, B=B, d=d, centres=ops.centres, sigmas=ops.sigmas)
