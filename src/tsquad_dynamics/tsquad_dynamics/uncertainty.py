"""Uncertainty of the flown vehicle against the design model: parameter errors, odometry
noise and bias, first-order motor lag, control delay. Pure numpy, no ROS.

Parameter errors
----------------
The flown vehicle's parameters are the design's multiplied by factors (1 + e):
mass m; inertias Ix, Iy, Iz (one factor); arm length l; thrust factor b; drag (yaw
moment) factor d. The controller keeps the design values: its feed-forward uses the
design m g, and its rotor allocation (eq. 3.3 inverted) the design b and d, so a thrust
factor error scales the thrust the rotors really make (``allocate``).

Odometry
--------
The controller sees x_m = x + β + n, with β a constant bias (12,) and n white Gaussian
noise of standard deviation σ (12,) per state (eq. 3.5 order; rad, rad/s, m, m/s),
sampled at ``rate_hz`` and held in between (a sensor slower than the 1 kHz loop).

Motor lag
---------
Each squared rotor speed follows its command through a first-order lag of time
constant τ_m (s): d(ω²)/dt = (ω²_cmd − ω²)/τ_m, sampled exactly for a command held over
the step: ω²[k+1] = a ω²[k] + (1 − a) ω²_cmd[k], a = exp(−Δt/τ_m); the new value is held
over the next integration step. Lagging ω² is the same as lagging u (eq. 3.3 is linear in
ω²); Ω_r is taken from the lagged speeds.

Control delay
-------------
The rotor command applied at step k is the one computed at step k − D (D = round(delay/Δt)
physics steps, a pure transport delay; the first D steps apply the first command).
"""
from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from .params import QuadParams

__all__ = [
    "ERROR_FIELDS", "ParamErrors", "sample_errors", "OdometryNoise", "lag_factor", "delay_steps", "allocate",
    "rotor_inputs"
]


#: the parameter-error names and the QuadParams fields each scales
ERROR_FIELDS = {"mass": ("m",), "inertia": ("Ix", "Iy", "Iz"), "arm_length": ("l",),
                "thrust_factor": ("b",), "drag_factor": ("d",)}


@dataclass(frozen=True)
class ParamErrors:
    """Relative parameter errors e (flown = design · (1 + e)); 0.3 = 30 % more."""

    mass: float = 0.0
    inertia: float = 0.0
    arm_length: float = 0.0
    thrust_factor: float = 0.0
    drag_factor: float = 0.0

    def apply(self, p: QuadParams) -> QuadParams:
        """The flown vehicle's parameters. Raises ValueError naming an error ≤ −100 %."""
        changes = {}
        for name, fields in ERROR_FIELDS.items():
            e = getattr(self, name)
            if not (math.isfinite(e) and e > -1.0):
                raise ValueError(f"parameter error {name} must be > -1 (−100 %), got {e}")
            for f in fields:
                changes[f] = getattr(p, f) * (1.0 + e)
        return replace(p, **changes)


def sample_errors(rng: np.random.Generator, n: int, ranges: dict[str, float]) -> dict[str, np.ndarray]:
    """n independent uniform errors per name in ±ranges[name] -> {name: (n,)}."""
    out = {}
    for name in ERROR_FIELDS:
        r = float(ranges.get(name, 0.0))
        out[name] = rng.uniform(-r, r, n) if r > 0 else np.zeros(n)
    return out


@dataclass(frozen=True)
class OdometryNoise:
    """Odometry noise σ (12,) and bias scale (12,) per state (eq. 3.5 order, SI units).

    The bias of a run is drawn once, β ~ N(0, diag(bias²)); ``rate_hz`` the sample rate.
    """

    sigma: tuple = (0.0,) * 12
    bias: tuple = (0.0,) * 12
    rate_hz: float = 100.0

    @property
    def active(self) -> bool:
        return bool(np.any(np.asarray(self.sigma) > 0) or np.any(np.asarray(self.bias) > 0))

    def sample(self, rng: np.random.Generator, duration_s: float, batch: int = 1,
               scale=None) -> tuple[np.ndarray, np.ndarray, float]:
        """(noise (batch, S, 12), bias (batch, 12), Δ s): held samples and the constant bias.

        ``scale`` (batch,) multiplies both per batch member (default 1)."""
        dt = 1.0 / self.rate_hz
        S = int(math.ceil(duration_s / dt)) + 1
        s = np.ones(batch) if scale is None else np.broadcast_to(np.asarray(scale, float), (batch,))
        noise = rng.standard_normal((batch, S, 12)) * np.asarray(self.sigma, float) * s[:, None, None]
        bias = rng.standard_normal((batch, 12)) * np.asarray(self.bias, float) * s[:, None]
        return noise, bias, dt


def lag_factor(tau_s: float, dt: float) -> float:
    """a = exp(−Δt/τ) of the discrete first-order motor lag (0 for τ = 0: no lag)."""
    if not (math.isfinite(tau_s) and tau_s >= 0):
        raise ValueError(f"motor lag time constant must be >= 0, got {tau_s}")
    return 0.0 if tau_s == 0 else math.exp(-dt / tau_s)


def delay_steps(delay_s: float, dt: float) -> int:
    """D = round(delay/Δt) physics steps of control delay."""
    if not (math.isfinite(delay_s) and delay_s >= 0):
        raise ValueError(f"control delay must be >= 0, got {delay_s}")
    return int(round(delay_s / dt))


def allocate(u: np.ndarray, design: QuadParams, plant: QuadParams) -> np.ndarray:
    """Squared rotor speeds the design allocation commands for ``u`` (…, 4), clipped to
    [0, ω_max²] of the plant: eq. 3.3 inverted with the design b, d."""
    from .model import rotor_speeds_sq
    return np.clip(rotor_speeds_sq(u, design), 0.0, plant.omega_max ** 2)


def rotor_inputs(w2: np.ndarray, plant: QuadParams) -> tuple[np.ndarray, np.ndarray]:
    """The input (…, 4) the plant's rotors make at squared speeds ``w2`` and Ω_r (…,)."""
    from .model import inputs_from_speeds_sq
    w = np.sqrt(np.maximum(w2, 0.0))
    return inputs_from_speeds_sq(w2, plant), w[..., 0] - w[..., 1] + w[..., 2] - w[..., 3]
