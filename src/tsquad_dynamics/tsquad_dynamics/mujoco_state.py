"""The project's 12-state (eq. 3.5) and MuJoCo's free-joint coordinates, both ways. Batched numpy, no MuJoCo.

MuJoCo's free joint: qpos (N, 7) = position (m, world) and the unit quaternion (w, x, y, z) body -> world;
qvel (N, 6) = linear velocity (m/s, world) and the angular velocity ω = (p, q, r) (rad/s, body frame).
The project: ZYX Euler angles (φ, θ, ψ) with R = Rz(ψ) Ry(θ) Rx(φ) (eq. 3.1) and their rates, which
relate to the body rates by the Euler kinematics (docs/physics.md):

    p = φ̇ − sθ ψ̇,    q = cφ θ̇ + sφ cθ ψ̇,    r = −sφ θ̇ + cφ cθ ψ̇
    φ̇ = p + tθ (sφ q + cφ r),    θ̇ = cφ q − sφ r,    ψ̇ = (sφ q + cφ r) / cθ

Eq. 3.2 writes the rotational dynamics directly in (φ̇, θ̇, ψ̇), i.e. it takes these to be the body rates;
the two agree to first order at level attitude. ψ from a quaternion is in (−π, π]; ``state_from_qpos``
unwraps it against the previous yaw, so the state's ψ is continuous (the project's states are not
wrapped).
"""
from __future__ import annotations

import numpy as np

from .model import DPHI, DPSI, DTHETA, PHI, POS, PSI, THETA, VEL

__all__ = [
    "quat_from_euler", "euler_from_quat", "body_rates", "euler_rates", "qpos_qvel_from_state",
    "state_from_qpos"
]


def quat_from_euler(phi, theta, psi) -> np.ndarray:
    """Unit quaternions (..., 4) (w, x, y, z) of ZYX Euler angles (rad)."""
    cf, sf = np.cos(0.5 * np.asarray(phi)), np.sin(0.5 * np.asarray(phi))
    ct, st = np.cos(0.5 * np.asarray(theta)), np.sin(0.5 * np.asarray(theta))
    cp, sp = np.cos(0.5 * np.asarray(psi)), np.sin(0.5 * np.asarray(psi))
    return np.stack([cf * ct * cp + sf * st * sp, sf * ct * cp - cf * st * sp,
                     cf * st * cp + sf * ct * sp, cf * ct * sp - sf * st * cp], axis=-1)


def euler_from_quat(q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """ZYX Euler angles (φ, θ, ψ) (rad, each (...,)) of quaternions (..., 4) (w, x, y, z)."""
    w, x, y, z = (q[..., i] for i in range(4))
    phi = np.arctan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    theta = np.arcsin(np.clip(2.0 * (w * y - z * x), -1.0, 1.0))
    psi = np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return phi, theta, psi


def body_rates(phi, theta, dphi, dtheta, dpsi) -> np.ndarray:
    """Body rates (p, q, r) (..., 3), rad/s, of Euler angles and rates (Euler kinematics)."""
    cf, sf, ct, st = np.cos(phi), np.sin(phi), np.cos(theta), np.sin(theta)
    return np.stack([dphi - st * dpsi, cf * dtheta + sf * ct * dpsi, -sf * dtheta + cf * ct * dpsi], axis=-1)


def euler_rates(phi, theta, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Euler rates (φ̇, θ̇, ψ̇) of body rates ``w`` (..., 3) at attitude (φ, θ); singular at θ = ±π/2."""
    cf, sf, ct = np.cos(phi), np.sin(phi), np.cos(theta)
    p, q, r = w[..., 0], w[..., 1], w[..., 2]
    yaw_part = (sf * q + cf * r) / ct
    return p + np.sin(theta) * yaw_part, cf * q - sf * r, yaw_part


def qpos_qvel_from_state(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(qpos (N, 7), qvel (N, 6)) of states ``x`` (N, 12)."""
    x = np.atleast_2d(np.asarray(x, dtype=float))
    qpos = np.empty((x.shape[0], 7))
    qvel = np.empty((x.shape[0], 6))
    qpos[:, :3] = x[:, POS]
    qpos[:, 3:] = quat_from_euler(x[:, PHI], x[:, THETA], x[:, PSI])
    qvel[:, :3] = x[:, VEL]
    qvel[:, 3:] = body_rates(x[:, PHI], x[:, THETA], x[:, DPHI], x[:, DTHETA], x[:, DPSI])
    return qpos, qvel


def state_from_qpos(qpos: np.ndarray, qvel: np.ndarray, yaw_prev: np.ndarray | None = None,
                    out: np.ndarray | None = None) -> np.ndarray:
    """States (N, 12) of free-joint coordinates; ψ unwrapped to within π of ``yaw_prev`` (N,) if given."""
    qpos = np.reshape(qpos, (-1, 7))
    qvel = np.reshape(qvel, (-1, 6))
    phi, theta, psi = euler_from_quat(qpos[:, 3:])
    if yaw_prev is not None:
        psi = yaw_prev + (np.pi - np.mod(np.pi - (psi - yaw_prev), 2.0 * np.pi))
    x = np.empty((qpos.shape[0], 12)) if out is None else out
    x[:, PHI], x[:, THETA], x[:, PSI] = phi, theta, psi
    x[:, DPHI], x[:, DTHETA], x[:, DPSI] = euler_rates(phi, theta, qvel[:, 3:])
    x[:, POS] = qpos[:, :3]
    x[:, VEL] = qvel[:, :3]
    return x
