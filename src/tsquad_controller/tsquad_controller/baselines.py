"""Baseline controllers flown on the same plant as the PDC–LQR (issue 11).

- ``lqr_hover``: one LQR designed at hover (φ = θ = ψ = 0), no blending. It *is*
  ``PDCController`` on a one-point operating set (the softmax of one log-weight is 1), so
  every path that flies the PDC (numpy, the compiled kernel, the sweep) flies it too.
- ``pid``: the cascaded structure of flight stacks (PX4, ArduPilot): position P →
  velocity PI → tilt/thrust → attitude P → rate PI, batched over vehicles.

Both have ``control(x, x_ref)`` -> u (N, 4) as ``PDCController`` has, so ``ClosedLoop``'s
numpy path can fly them; ``CONTROLLERS`` names the choices of ``--controller``.
"""
from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from tsquad_dynamics.model import DPHI, DPSI, DTHETA, DX, DY, DZ, PHI, PSI, THETA, X, Y, Z, wrap_angle
from tsquad_dynamics.operating_points import OperatingPoints
from tsquad_dynamics.params import QuadParams

from .names import CONTROLLERS, OFFLINE_CONTROLLERS  # noqa: F401 (the choices of --controller; re-exported)
from .pdc import ControllerConfig, PDCController

__all__ = [
    "hover_operating_points", "lqr_hover_controller", "PIDGains", "pid_constants", "PIDController", "make_controller"
]


def hover_operating_points() -> OperatingPoints:
    """The one-point set at hover (φ, θ, ψ) = 0; its dispersion does not matter (μ ≡ 1)."""
    return OperatingPoints(name="hover", states=np.zeros((1, 12)), centres=np.zeros((1, 3)),
                           sigmas=np.ones((1, 3)))


def lqr_hover_controller(p: QuadParams, cfg: ControllerConfig) -> PDCController:
    """u = u_ff(x) − K_hover (x − x_ref): eq. 4.5 with one model, the same Q, R (config/controller.yaml)."""
    return PDCController(p, hover_operating_points(), cfg)


@dataclass(frozen=True)
class PIDGains:
    """Gains and limits of the cascaded PID (SI units; rows x, y, z or roll, pitch, yaw).

    Tuned to the PDC–LQR's bandwidth (its slowest closed-loop pole at hover is −1.1 1/s;
    docs/robustness.md): position P 1.0 1/s, velocity PI 2.5/3.0 1/s with integral 0.6/1.0
    1/s², attitude P 8 1/s (yaw 3), rate P 30 1/s (yaw 10), a ≥ 3.5× separation per cascade
    level. The velocity integrator is what a flight stack uses to reject a mass or thrust error.
    """

    kp_pos: tuple = (1.0, 1.0, 1.0)
    kp_vel: tuple = (2.5, 2.5, 3.0)
    ki_vel: tuple = (0.6, 0.6, 1.0)
    kp_att: tuple = (8.0, 8.0, 3.0)
    kp_rate: tuple = (30.0, 30.0, 10.0)
    ki_rate: tuple = (0.0, 0.0, 0.0)
    v_max_xy: float = 3.0           #: horizontal velocity set-point limit, m/s
    v_max_z: float = 2.0            #: vertical velocity set-point limit, m/s
    tilt_max_deg: float = 40.0      #: tilt set-point limit, deg
    i_max_acc: float = 10.0         #: clamp of the integral term K_i,vel ∫ e_v dt, m/s² (≈ g)
    i_max_rate: float = 1.0         #: rate integrator clamp, rad


def pid_constants(p: QuadParams, g: PIDGains, min_cos: float = 0.2) -> np.ndarray:
    """The PID's constants as one float64 array (the compiled kernel's layout):
    [m, g, Ix/l, Iy/l, Iz/l, min_cos, kp_pos(3), kp_vel(3), ki_vel(3), kp_att(3), kp_rate(3),
    ki_rate(3), v_max_xy, v_max_z, tan(tilt_max), i_max_acc, i_max_rate]."""
    return np.array([p.m, p.g, p.Ix / p.l, p.Iy / p.l, p.Iz / p.l, min_cos, *g.kp_pos, *g.kp_vel, *g.ki_vel,
                     *g.kp_att, *g.kp_rate, *g.ki_rate, g.v_max_xy, g.v_max_z,
                     math.tan(math.radians(g.tilt_max_deg)), g.i_max_acc, g.i_max_rate], dtype=float)


class PIDController:
    """Cascaded PID, batched over vehicles; stateful (integrators), one call per control period.

    ``control(x, x_ref)``: states and references (N, 12) -> u (N, 4) (u1 N, u2, u3 N, u4 N·m/l
    as eq. 3.3), with the equations, per vehicle (all on the design parameters ``p``):

    - v_sp = v_ref + K_p,pos (p_ref − p), horizontal norm ≤ v_max_xy, |v_z| ≤ v_max_z;
    - a_sp = K_p,vel e_v + K_i,vel ∫ e_v dt  (e_v = v_sp − v, |K_i,vel ∫ e_v| ≤ i_max_acc);
      horizontal |a| ≤ g tan(tilt_max);
    - in the yaw frame (a_f, a_l) = R(−ψ) a_xy: θ_d = atan2(a_f, g + a_z),
      φ_d = atan2(−a_l cos θ_d, g + a_z) (eq. 3.2's translational rows inverted);
      u1 = m (g + a_z) / max(cos φ cos θ, min_cos);
    - rate_sp = K_p,att (att_d − att) (+ ψ̇_ref), yaw error wrapped;
    - α = K_p,rate e_r + K_i,rate ∫ e_r dt; u2 = α_φ Ix/l, u3 = α_θ Iy/l, u4 = α_ψ Iz/l.

    ``dt`` the control period, s (``cfg.rate_hz``); ``reset()`` zeroes the integrators.
    """

    name = "pid"

    def __init__(self, p: QuadParams, cfg: ControllerConfig | None = None, gains: PIDGains | None = None):
        self.p = p
        self.cfg = cfg or ControllerConfig()
        self.gains = gains or PIDGains()
        self.dt = 1.0 / self.cfg.rate_hz
        self.consts = pid_constants(p, self.gains, self.cfg.min_cos)
        self.ops = OperatingPoints(name="pid", states=np.zeros((0, 12)), centres=np.zeros((0, 3)),
                                   sigmas=np.ones((0, 3)))
        self.i_vel = None
        self.i_rate = None

    closed_loop_max_real_eig = float("nan")   #: not a state-feedback design; reported as null

    def reset(self) -> None:
        self.i_vel = None
        self.i_rate = None

    def control(self, x: np.ndarray, x_ref: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=float)
        x_ref = np.broadcast_to(np.asarray(x_ref, dtype=float), x.shape)
        single = x.ndim == 1
        if single:
            x, x_ref = x[None], x_ref[None]
        n = x.shape[0]
        if self.i_vel is None or self.i_vel.shape[0] != n:
            self.i_vel = np.zeros((n, 3))
            self.i_rate = np.zeros((n, 3))
        c = self.consts
        m, g, min_cos = c[0], c[1], c[5]
        kp_pos, kp_vel, ki_vel, kp_att, kp_rate, ki_rate = (c[6 + 3 * i:9 + 3 * i] for i in range(6))
        vxy, vz, tan_tilt, imv, imr = c[24:29]
        pos, vel = x[:, [X, Y, Z]], x[:, [DX, DY, DZ]]
        v_sp = x_ref[:, [DX, DY, DZ]] + kp_pos * (x_ref[:, [X, Y, Z]] - pos)
        h = np.hypot(v_sp[:, 0], v_sp[:, 1])
        v_sp[:, :2] *= np.minimum(1.0, vxy / np.maximum(h, 1e-12))[:, None]
        v_sp[:, 2] = np.clip(v_sp[:, 2], -vz, vz)
        e_v = v_sp - vel
        # the integral term K_i ∫ e_v is clamped to ±i_max_acc (anti-windup)
        lim_v = imv / np.maximum(ki_vel, 1e-12)
        self.i_vel = np.clip(self.i_vel + e_v * self.dt, -lim_v, lim_v)
        a = kp_vel * e_v + ki_vel * self.i_vel
        ah = np.hypot(a[:, 0], a[:, 1])
        a[:, :2] *= np.minimum(1.0, g * tan_tilt / np.maximum(ah, 1e-12))[:, None]
        psi = x[:, PSI]
        cp, sp = np.cos(psi), np.sin(psi)
        af = a[:, 0] * cp + a[:, 1] * sp
        al = -a[:, 0] * sp + a[:, 1] * cp
        gz = np.maximum(g + a[:, 2], 0.1 * g)
        th_d = np.arctan2(af, gz)
        ph_d = np.arctan2(-al * np.cos(th_d), gz)
        u = np.empty((n, 4))
        u[:, 0] = m * gz / np.maximum(np.cos(x[:, PHI]) * np.cos(x[:, THETA]), min_cos)
        att_err = np.stack([ph_d - x[:, PHI], th_d - x[:, THETA], wrap_angle(x_ref[:, PSI] - psi)], axis=1)
        rate_sp = kp_att * att_err
        rate_sp[:, 2] += x_ref[:, DPSI]
        e_r = rate_sp - x[:, [DPHI, DTHETA, DPSI]]
        self.i_rate = np.clip(self.i_rate + e_r * self.dt, -imr, imr)
        alpha = kp_rate * e_r + ki_rate * self.i_rate
        u[:, 1:] = alpha * c[2:5]
        return u[0] if single else u


def make_controller(kind: str, p: QuadParams, ops: OperatingPoints, cfg: ControllerConfig):
    """``pdc`` (eq. 4.5 on ``ops``), ``pdc_i`` (with integral action, ``pdc_integral``), ``lqr_hover``
    or ``pid``; ValueError names a bad kind."""
    if kind == "pdc":
        return PDCController(p, ops, cfg)
    if kind == "pdc_i":
        from .pdc_integral import PDCIController
        return PDCIController(p, ops, cfg)
    if kind == "lqr_hover":
        return lqr_hover_controller(p, cfg)
    if kind == "pid":
        return PIDController(p, cfg)
    raise ValueError(f"controller must be one of {OFFLINE_CONTROLLERS}, got {kind!r}")
