"""Eq. 3.2 against MuJoCo's rigid body on the same parameters, open loop (docs/physics.md, issue 32 item 2).

Two cases of ``duration_s`` (1 s) with the same rotor speeds on both: (a) ``hover``: from hover with
§3.5's PRBS (``validate.prbs_speeds``); (b) ``tilted``: from φ = θ = 30° with φ̇ = θ̇ = ψ̇ = 2 rad/s
under constant hover rotor speeds. Each is scored per state by ``validate.nrmse``, and where the two
differ the difference is traced to its term by switching terms off on both sides:

- ``full``: both models as flown;
- ``no gyro``: Jr = 0 on both (the gyroscopic rotor term);
- ``no rot. drag``: Kfa = 0 on both (the rotational drag, on Euler rates in eq. 3.2, body rates in MuJoCo);
- ``neither``: both off: what is left is the rigid body's kinematics, which eq. 3.2 writes in Euler
  rates as if they were body rates;
- ``body rates``: the ``full`` runs with eq. 3.2's (φ̇, θ̇, ψ̇) compared with MuJoCo's body rates
  (p, q, r) instead of its Euler rates (what eq. 3.2 integrates is closer to those);
- ``full, RK4``: as ``full`` with MuJoCo integrating by RK4 (eq. 3.2's integrator) instead of its
  default semi-implicit Euler: the integrator's share.
No ROS import; MuJoCo through ``mujoco_plant``.
"""
from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from .integrate import rk4_step
from .model import DPHI, DPSI, DTHETA, STATE_NAMES, f, inputs_from_speeds_sq
from .mujoco_plant import MujocoFleet
from .validate import ValidateConfig, nrmse, prbs_speeds
from .vehicles import Vehicle

__all__ = [
    "VARIANTS", "start_state", "rotor_speeds", "fly_both", "cross_check"
]

VARIANTS = ("full", "no gyro", "no rot. drag", "neither")


def start_state(case: str, altitude: float = 5.0) -> np.ndarray:
    """x0 (12,) of a case: ``hover`` at rest, ``tilted`` at 30° roll and pitch with 2 rad/s Euler rates."""
    x0 = np.zeros(12)
    x0[10] = altitude
    if case == "tilted":
        x0[[0, 2]] = math.radians(30.0)
        x0[[DPHI, DTHETA, DPSI]] = 2.0
    return x0


def rotor_speeds(case: str, v: Vehicle, cfg: ValidateConfig) -> tuple[np.ndarray, np.ndarray]:
    """(t (T,), ω (T, 4)): §3.5's PRBS for ``hover``, constant hover speeds for ``tilted``."""
    t, omega = prbs_speeds(v.p, cfg)
    if case == "tilted":
        omega = np.full_like(omega, v.p.omega_hover)
    return t, omega


def fly_both(v: Vehicle, x0: np.ndarray, t: np.ndarray, omega: np.ndarray, dt: float, integrator: str = "Euler"):
    """(eq. 3.2 states (T, 12), MuJoCo states (T, 12), MuJoCo body rates (T, 3)) under the rotor speeds."""
    p = v.p
    u = inputs_from_speeds_sq(omega ** 2, p)
    om_r = omega[:, 0] - omega[:, 1] + omega[:, 2] - omega[:, 3]
    fleet = MujocoFleet(v, 1, dt, integrator)
    fleet.set_state(x0[None, :])
    xn, xm, rates = np.empty((t.size, 12)), np.empty((t.size, 12)), np.empty((t.size, 3))
    xn[0] = xm[0] = x0
    rates[0] = fleet.data.qvel[3:6]
    for k in range(t.size - 1):
        uk = u[k:k + 1]
        xn[k + 1] = rk4_step(lambda s: f(s, uk, p), xn[k:k + 1], dt)[0]
        fleet.set_rotors((omega[k] ** 2)[None, :], om_r[k:k + 1])
        fleet.step(1)
        xm[k + 1] = fleet.state()[0]
        rates[k + 1] = fleet.data.qvel[3:6]
    return xn, xm, rates


def _variant(v: Vehicle, name: str) -> Vehicle:
    p = v.p
    if name in ("no gyro", "neither"):
        p = replace(p, Jr=0.0)
    if name in ("no rot. drag", "neither"):
        p = replace(p, Kfax=0.0, Kfay=0.0, Kfaz=0.0)
    return replace(v, p=p)


def cross_check(v: Vehicle, cfg: ValidateConfig) -> dict:
    """{case: {variant: {state: NRMSE}}} for ``hover`` and ``tilted`` (module doc), plus ``body rates``."""
    out = {}
    for case in ("hover", "tilted"):
        t, omega = rotor_speeds(case, v, cfg)
        x0 = start_state(case)
        rows = {}
        for name in VARIANTS:
            xn, xm, rates = fly_both(_variant(v, name), x0, t, omega, cfg.dt_s)
            rows[name] = dict(zip(STATE_NAMES, (float(e) for e in nrmse(xm, xn))))
            if name == "full":
                body = xm.copy()
                body[:, [DPHI, DTHETA, DPSI]] = rates
                rows["body rates"] = dict(zip(STATE_NAMES, (float(e) for e in nrmse(body, xn))))
                _, xr, _ = fly_both(v, x0, t, omega, cfg.dt_s, "RK4")
                rows["full, RK4"] = dict(zip(STATE_NAMES, (float(e) for e in nrmse(xr, xn))))
        out[case] = rows
    return out
