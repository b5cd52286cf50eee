"""PRBS validation of the T-S model against the nonlinear model (thesis section 3.5, docs/readings.md §3).

The same PRBS rotor speeds ω_i = ω_eq (1 ± a) (eq. 3.18) drive both models from
hover, open loop, and the state trajectories are compared state by state.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import signal

from tsquad_dynamics.integrate import rk4_step
from tsquad_dynamics.model import STATE_NAMES, f, inputs_from_speeds_sq
from tsquad_dynamics.params import QuadParams
from tsquad_dynamics.ts_model import TSModel

__all__ = ["ValidateConfig", "prbs_speeds", "ValidationRun", "nrmse", "run_validation"]


@dataclass(frozen=True)
class ValidateConfig:
    """PRBS validation settings (``validate.*`` of ``config/experiments.yaml``): horizon and
    integration step [s], PRBS bit length [s], relative rotor-speed amplitude a, seed."""
    duration_s: float
    dt_s: float
    prbs_bit_s: float
    prbs_amplitude: float
    seed: int


def prbs_speeds(p: QuadParams, cfg: ValidateConfig) -> tuple[np.ndarray, np.ndarray]:
    """PRBS rotor speeds: ``t`` (T,) s and ``omega`` (T, 4) rad/s, ω_eq (1 ± a) (eq. 3.18).

    Each rotor gets a maximum-length sequence (``scipy.signal.max_len_seq``, 10 bits)
    from its own seeded initial register state, held for ``prbs_bit_s`` per bit.
    """
    rng = np.random.default_rng(cfg.seed)
    steps = int(round(cfg.duration_s / cfg.dt_s))
    t = np.arange(steps + 1) * cfg.dt_s
    bit = np.floor(t / cfg.prbs_bit_s + 1e-9).astype(int)   # equal-length bits; period 1023 bits
    omega = np.empty((t.size, 4))
    for i in range(4):
        state = rng.integers(0, 2, size=10)
        state[0] = 1   # a register of all zeros would stay zero
        seq, _ = signal.max_len_seq(10, state=state)
        omega[:, i] = p.omega_hover * (1.0 + cfg.prbs_amplitude * (2.0 * seq[bit % seq.size] - 1.0))
    return t, omega


@dataclass
class ValidationRun:
    t: np.ndarray
    omega: np.ndarray
    x_nonlinear: np.ndarray
    x_ts: np.ndarray
    nrmse: dict
    nrmse_max: float


def nrmse(a: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """RMS(a − ref) / range per column, in [0, 1]; (T, k) -> (k,).

    The range is the span both trajectories cover together over the horizon
    (max − min of the union). So 0 means identical, values near 1 mean the T-S
    model's error is as large as the motion itself, and a state that one model
    keeps still while the other drifts cannot divide by ~0. Zero span gives 0.
    """
    err = np.sqrt(np.mean((a - ref) ** 2, axis=0))
    span = np.maximum(a.max(axis=0), ref.max(axis=0)) - np.minimum(a.min(axis=0), ref.min(axis=0))
    return np.where(span > 0, err / np.where(span > 0, span, 1.0), 0.0)


def run_validation(p: QuadParams, ts: TSModel, cfg: ValidateConfig) -> ValidationRun:
    """Simulate both models with the same PRBS input from hover (x = 0)."""
    t, omega = prbs_speeds(p, cfg)
    u = inputs_from_speeds_sq(omega ** 2, p)
    x_nl = np.zeros((t.size, 12))
    x_ts = np.zeros((t.size, 12))
    for k in range(t.size - 1):
        uk = u[k:k + 1]
        x_nl[k + 1] = rk4_step(lambda s: f(s, uk, p), x_nl[k:k + 1], cfg.dt_s)[0]
        x_ts[k + 1] = rk4_step(lambda s: ts.f(s, uk), x_ts[k:k + 1], cfg.dt_s)[0]
    e = nrmse(x_ts, x_nl)
    per_state = {name: float(v) for name, v in zip(STATE_NAMES, e)}
    return ValidationRun(t, omega, x_nl, x_ts, per_state, float(np.max(e)))
