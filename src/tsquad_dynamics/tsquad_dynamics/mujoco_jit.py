"""``mujoco_state`` and ``mujoco_plant.passive_forces`` compiled with numba, row by row (needs numba).

The same formulas as the numpy functions (tests check them against each other): ``state_row`` is
``mujoco_state.state_from_qpos`` of one vehicle (quaternion -> ZYX Euler angles, ψ unwrapped against the
previous yaw, body rates -> Euler rates), ``passive_row`` the generalised forces of one vehicle. The
``fleet_*`` functions loop them over a fleet; ``tsquad_controller.mujoco_kernel`` inlines the rows into
its control step. MuJoCo is not imported: the arrays are MuJoCo's qpos/qvel/qfrc_applied viewed (N, 7),
(N, 6), (N, 6).
"""
from __future__ import annotations

import math

import numba

__all__ = [
    "state_row", "passive_row", "fleet_state", "fleet_passive"
]

_jit = numba.njit(cache=True, fastmath=True, nogil=True)
_inline = numba.njit(cache=True, fastmath=True, nogil=True, inline="always")


@_inline
def state_row(q, w, yaw_prev, x):
    """x (12,) of one free joint: q (7,) position + quaternion (w, x, y, z), w (6,) velocity + body rates."""
    qw, qx, qy, qz = q[3], q[4], q[5], q[6]
    phi = math.atan2(2.0 * (qw * qx + qy * qz), 1.0 - 2.0 * (qx * qx + qy * qy))
    s = 2.0 * (qw * qy - qz * qx)
    theta = math.asin(min(max(s, -1.0), 1.0))
    psi = math.atan2(2.0 * (qw * qz + qx * qy), 1.0 - 2.0 * (qy * qy + qz * qz))
    dl = psi - yaw_prev
    psi = yaw_prev + (math.pi - ((math.pi - dl) % (2.0 * math.pi)))
    cf, sf, ct = math.cos(phi), math.sin(phi), math.cos(theta)
    p, qq, r = w[3], w[4], w[5]
    yaw_part = (sf * qq + cf * r) / ct
    x[0] = phi
    x[1] = p + math.sin(theta) * yaw_part
    x[2] = theta
    x[3] = cf * qq - sf * r
    x[4] = psi
    x[5] = yaw_part
    x[6] = q[0]
    x[7] = w[0]
    x[8] = q[1]
    x[9] = w[1]
    x[10] = q[2]
    x[11] = w[2]


@_inline
def passive_row(w, om, kft, kfa, jr, fx, fy, fz, f):
    """Generalised forces (6,) of one vehicle: world force −Kft ⊙ v + (fx, fy, fz), body torque
    −Kfa ⊙ ω|ω| + Jr Ω_r (−q, p, 0) (``mujoco_plant.passive_forces``)."""
    f[0] = -kft[0] * w[0] + fx
    f[1] = -kft[1] * w[1] + fy
    f[2] = -kft[2] * w[2] + fz
    f[3] = -kfa[0] * w[3] * abs(w[3]) - jr * om * w[4]
    f[4] = -kfa[1] * w[4] * abs(w[4]) + jr * om * w[3]
    f[5] = -kfa[2] * w[5] * abs(w[5])


@_jit
def fleet_state(qpos, qvel, yaw, x):
    """States (N, 12) into ``x`` from qpos (N, 7), qvel (N, 6); ``yaw`` (N,) the previous ψ, updated."""
    for v in range(x.shape[0]):
        state_row(qpos[v], qvel[v], yaw[v], x[v])
        yaw[v] = x[v, 4]


@_jit
def fleet_passive(qvel, omega_r, kft, kfa, jr, force, has_force, qfrc):
    """``passive_row`` of every vehicle into qfrc (N, 6); ``force`` (N, 3) N when ``has_force``."""
    for v in range(qvel.shape[0]):
        if has_force:
            passive_row(qvel[v], omega_r[v], kft, kfa, jr, force[v, 0], force[v, 1], force[v, 2], qfrc[v])
        else:
            passive_row(qvel[v], omega_r[v], kft, kfa, jr, 0.0, 0.0, 0.0, qfrc[v])
