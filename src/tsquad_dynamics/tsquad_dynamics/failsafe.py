"""The plant's failsafe for lost setpoints (no ROS): what a vehicle does when its controller goes silent.

A flight stack does not hold the last command forever (PX4's offboard-loss failsafe: hold, then
land). ``dynamics_node`` stands for the vehicle with its autopilot, so it applies this:

1. **ok** — commands arrive; nothing to do.
2. **hold** — no command for ``command_timeout_s`` (node clock): hold the position and yaw where it
   was lost, level (position PD → tilt and thrust, attitude PD → torques; the law below);
3. **descend** — after ``hold_s`` in hold: the same law with the altitude target moving down at
   ``descent_m_s`` to ``ground_z_m``;
4. **landed** — at the ground: the target stays at ``ground_z_m`` (the plant has no ground-contact
   model; hovering at ground level stands for landed).

The first fresh command ends it (back to **ok**). Law (small-angle inverse of eq. 3.2):
a = k_p (p* − p) − k_d (v − v*), θ_d = (a_x cos ψ + a_y sin ψ)/g, φ_d = (a_x sin ψ − a_y cos ψ)/g
(each clipped to ±``max_tilt_rad``), u1 = m (g + a_z)/(cos φ cos θ), u2 = (I_x/l)(k_a (φ_d − φ) − k_r φ̇),
u3 likewise in θ, u4 = (I_z/l)(k_y (ψ* − ψ) − k_yr ψ̇); the rotor saturation of the plant applies.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .model import DPHI, DPSI, DTHETA, PHI, POS, PSI, THETA, VEL, Z
from .params import QuadParams

__all__ = ["STATES", "FailsafeConfig", "hold_command", "CommandFailsafe"]


STATES = ("ok", "hold", "descend", "landed")


@dataclass(frozen=True)
class FailsafeConfig:
    command_timeout_s: float = 0.3
    hold_s: float = 5.0
    descent_m_s: float = 0.3
    ground_z_m: float = 0.0
    max_tilt_rad: float = 0.35
    #: position loop (1/s², 1/s): ω ≈ 1 rad/s horizontally, ≈ 1.4 rad/s vertically, near critical damping
    k_pos: tuple = (1.0, 1.0, 2.0)
    k_vel: tuple = (1.8, 1.8, 2.8)
    #: attitude loop (1/s², 1/s): ω = 10 rad/s, ζ = 0.8; yaw ω = 4 rad/s
    k_att: float = 100.0
    k_rate: float = 16.0
    k_yaw: float = 16.0
    k_yaw_rate: float = 6.4

    def check(self):
        """The first bad field as (name, problem), or None."""
        for name in ("command_timeout_s", "descent_m_s"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0):
                return name, f"must be > 0, got {v}"
        if not (math.isfinite(self.hold_s) and self.hold_s >= 0):
            return "hold_s", f"must be >= 0, got {self.hold_s}"
        if not math.isfinite(self.ground_z_m):
            return "ground_z_m", f"must be finite, got {self.ground_z_m}"
        return None


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def hold_command(x: np.ndarray, target: np.ndarray, yaw: float, v_ff: np.ndarray, p: QuadParams,
                 cfg: FailsafeConfig) -> np.ndarray:
    """u (4,) that holds position ``target`` (3,) and ``yaw`` from state x (12,), level (module doc)."""
    pos, vel = x[POS], x[VEL]
    a = np.asarray(cfg.k_pos) * (target - pos) - np.asarray(cfg.k_vel) * (vel - v_ff)
    psi = x[PSI]
    c, s = math.cos(psi), math.sin(psi)
    lim = cfg.max_tilt_rad
    theta_d = float(np.clip((a[0] * c + a[1] * s) / p.g, -lim, lim))
    phi_d = float(np.clip((a[0] * s - a[1] * c) / p.g, -lim, lim))
    tilt = max(math.cos(x[PHI]) * math.cos(x[THETA]), 0.5)
    u1 = p.m * max(p.g + float(a[2]), 0.0) / tilt
    u2 = (p.Ix / p.l) * (cfg.k_att * (phi_d - x[PHI]) - cfg.k_rate * x[DPHI])
    u3 = (p.Iy / p.l) * (cfg.k_att * (theta_d - x[THETA]) - cfg.k_rate * x[DTHETA])
    u4 = (p.Iz / p.l) * (cfg.k_yaw * _wrap(yaw - x[PSI]) - cfg.k_yaw_rate * x[DPSI])
    return np.array([u1, u2, u3, u4])


class CommandFailsafe:
    """The failsafe state machine of one vehicle (module doc); times in ns of the node clock.

    ``command(t)`` on every accepted command (returns "recovered" when it ends a failsafe);
    ``step(t, x)`` at every tick returns (u or None, event or None): u (4,) to apply until the next
    tick while in failsafe, None when the controller's command stands; the event ("hold",
    "descend", "landed") when the state changed at this tick."""

    def __init__(self, p: QuadParams, cfg: FailsafeConfig = FailsafeConfig()):
        self.p = p
        self.cfg = cfg
        self.state = "ok"
        self.last_cmd_ns: int | None = None
        self.since_ns = 0
        self.hold_pos = np.zeros(3)
        self.hold_yaw = 0.0
        self.descend_from_ns = 0
        self.episodes = 0

    def command(self, t_ns: int) -> str | None:
        self.last_cmd_ns = t_ns
        if self.state != "ok":
            self.state = "ok"
            return "recovered"
        return None

    def _target(self, t_ns: int):
        cfg = self.cfg
        target = self.hold_pos.copy()
        v_ff = np.zeros(3)
        if self.state in ("descend", "landed"):
            z = self.hold_pos[2] - cfg.descent_m_s * (t_ns - self.descend_from_ns) / 1e9
            if z > cfg.ground_z_m:
                target[2] = z
                v_ff[2] = -cfg.descent_m_s
            else:
                target[2] = cfg.ground_z_m
        return target, v_ff

    def step(self, t_ns: int, x: np.ndarray):
        cfg = self.cfg
        if self.last_cmd_ns is None:
            return None, None                       # never commanded: the plant waits (wait_for_command)
        ev = None
        if self.state == "ok":
            if t_ns - self.last_cmd_ns <= cfg.command_timeout_s * 1e9:
                return None, None
            self.state, self.since_ns, ev = "hold", t_ns, "hold"
            self.hold_pos, self.hold_yaw = np.array(x[POS], dtype=float), float(x[PSI])
            self.episodes += 1
        if self.state == "hold" and t_ns - self.since_ns >= cfg.hold_s * 1e9:
            self.state, self.descend_from_ns, ev = "descend", t_ns, "descend"
        target, v_ff = self._target(t_ns)
        if self.state == "descend" and target[2] <= cfg.ground_z_m and abs(x[Z] - cfg.ground_z_m) < 0.05:
            self.state, ev = "landed", "landed"
        return hold_command(np.asarray(x, dtype=float), target, self.hold_yaw, v_ff, self.p, cfg), ev
