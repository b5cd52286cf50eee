"""``config/disturbances.yaml``: wind, drag, parameter errors, odometry, actuator — one reader.

``load_disturbances(path)`` returns a ``Disturbances`` (all off as shipped);
``disturbances_for(spec)`` takes a preset name (``light``, ``moderate``, ``severe``: the
file with wind on at that MIL-F-8785C W20) or a path. Errors are ``ConfigError`` naming
the file and field. The ``sweep.*`` keys belong to ``tsquad_controller.sweep``.
"""
from __future__ import annotations

import os
from dataclasses import dataclass, field, replace

import numpy as np

from tsquad_msgs_py.params_file import ConfigError, Fields, load_fields

from .uncertainty import OdometryNoise, ParamErrors
from .wind import W20_PRESETS, Gust, WindConfig

__all__ = [
    "Disturbances", "disturbances_from_fields", "load_disturbances", "disturbances_for", "VehicleWind", "Actuators",
    "OdometrySensor"
]


@dataclass(frozen=True)
class Disturbances:
    """Everything ``config/disturbances.yaml`` sets except the sweep study."""

    wind: WindConfig = field(default_factory=WindConfig)
    errors: ParamErrors = field(default_factory=ParamErrors)
    odometry: OdometryNoise = field(default_factory=OdometryNoise)
    odometry_seed: int = 0
    motor_lag_s: float = 0.0
    delay_s: float = 0.0
    source: str = "<disturbances>"

    @property
    def active(self) -> bool:
        """False when the plant is exactly the undisturbed one."""
        return bool(self.wind.enabled or self.odometry.active or self.motor_lag_s > 0 or self.delay_s > 0
                    or any(getattr(self.errors, n) != 0 for n in ("mass", "inertia", "arm_length",
                                                                  "thrust_factor", "drag_factor")))


def disturbances_from_fields(f: Fields) -> Disturbances:
    starts = f.array("wind.gust_start_s", (None,), [])
    lengths = f.array("wind.gust_length_m", (None,), [], positive=True)
    amps = f.array("wind.gust_amplitude_m_s", (None,), [])
    if not (len(starts) == len(lengths) and len(amps) == 3 * len(starts)):
        raise f.error("wind.gust_amplitude_m_s", f"need one start and length and 3 amplitudes per gust, got "
                      f"{len(starts)} starts, {len(lengths)} lengths, {len(amps)} amplitudes")
    gusts = tuple(Gust(float(s), float(L), tuple(float(a) for a in amps[3 * i:3 * i + 3]))
                  for i, (s, L) in enumerate(zip(starts, lengths)))
    wind = WindConfig(
        enabled=f.bool("wind.enabled", False),
        mean_m_s=tuple(float(v) for v in f.array("wind.mean_m_s", (3,), [0.0, 0.0, 0.0])),
        w20_m_s=f.float("wind.w20_m_s", 0.0, nonnegative=True),
        altitude_m=f.float("wind.altitude_m", 5.0, positive=True),
        min_airspeed_m_s=f.float("wind.min_airspeed_m_s", 5.0, positive=True),
        rate_hz=f.float("wind.rate_hz", 100.0, positive=True),
        seed=f.int("wind.seed", 0, lo=0),
        correlation=f.str("wind.correlation", "shared", choices=("shared", "independent")),
        gusts=gusts,
        drag_model=f.str("drag.model", "rotor", choices=("rotor", "model")),
        drag_N_s_m=tuple(float(v) for v in f.array("drag.coefficients_N_s_m", (3,), [0.25, 0.25, 0.25],
                                                   nonnegative=True)),
    )
    errs = {}
    for name in ("mass", "inertia", "arm_length", "thrust_factor", "drag_factor"):
        errs[name] = f.float(f"errors.{name}", 0.0, lo=-0.95, hi=10.0)
    odo = OdometryNoise(sigma=tuple(f.array("odometry.sigma", (12,), [0.0] * 12, nonnegative=True)),
                        bias=tuple(f.array("odometry.bias", (12,), [0.0] * 12, nonnegative=True)),
                        rate_hz=f.float("odometry.rate_hz", 100.0, positive=True))
    return Disturbances(wind=wind, errors=ParamErrors(**errs), odometry=odo,
                        odometry_seed=f.int("odometry.seed", 0, lo=0),
                        motor_lag_s=f.float("actuator.motor_lag_s", 0.0, nonnegative=True),
                        delay_s=f.float("actuator.delay_s", 0.0, nonnegative=True), source=f.path)


def load_disturbances(path: str | os.PathLike = "disturbances") -> Disturbances:
    """Read ``config/disturbances.yaml`` (or ``path``); ``ConfigError`` on a bad value."""
    f = load_fields(path)
    d = disturbances_from_fields(f)
    f.finish(allowed_extra=[k for k in f.params if k.startswith("sweep.")])
    return d


def disturbances_for(spec: str | os.PathLike) -> Disturbances:
    """A preset (``light`` | ``moderate`` | ``severe``: ``config/disturbances.yaml`` with the
    wind on at that W20) or a params-file path (taken as written)."""
    name = str(spec)
    if name in W20_PRESETS:
        d = load_disturbances()
        return replace(d, wind=replace(d.wind, enabled=name != "none", w20_m_s=W20_PRESETS[name]))
    if not os.path.exists(name):
        raise ConfigError(name, None, f"neither a wind preset ({', '.join(W20_PRESETS)}) nor a file")
    return load_disturbances(name)


class VehicleWind:
    """One vehicle's wind in the node graph: the world force −K_w ⊙ (v − v_w) minus the drag the
    plant already has, as ``HeldInputPlant.advance(..., force=)`` takes it.

    ``flown_params(p)`` is the flown vehicle (parameter errors applied, translational drag replaced
    by K_w when the wind is on); ``force(t_s)`` (3,) N is K_w ⊙ v_w(t), the wind sample holding
    over [kΔ, (k+1)Δ), precomputed for ``duration_s`` and held at its last value after. Each vehicle
    draws its own turbulence (seed + ``vehicle``) when ``correlation`` is ``independent``; with
    ``shared`` every vehicle flies the same time series (one field, no spatial decorrelation).
    """

    def __init__(self, d: Disturbances, vehicle: int = 0, duration_s: float = 600.0):
        from .wind import drag_force, wind_velocity
        self.d = d
        self.vehicle = int(vehicle)
        self.on = bool(d.wind.enabled)
        self.K_w = None
        self._v = None
        if self.on:
            seed = d.wind.seed + (int(vehicle) if d.wind.correlation == "independent" else 0)
            v, self.dt = wind_velocity(d.wind, float(duration_s), np.random.default_rng(seed))
            self._v = v[0]
            self._drag_force = drag_force

    def flown_params(self, p):
        from .wind import with_drag
        flown = self.d.errors.apply(p)
        if self.on:
            self.K_w = self.d.wind.drag_coefficients(flown)
            flown = with_drag(flown, self.K_w)
        return flown

    def force(self, t_s: float):
        """(3,) world force, N, at time ``t_s`` (None when the wind is off)."""
        if not self.on:
            return None
        k = min(max(int(t_s / self.dt), 0), len(self._v) - 1)
        return self._drag_force(self.K_w, self._v[k])


class Actuators:
    """Control delay and first-order motor lag between a command and the rotors, per physics step —
    the sweep kernel's actuator model (docs/robustness.md), for the node graph.

    Each step the command ``u`` (4,) is allocated to squared rotor speeds on the *design* b, d and
    clipped to [0, ω_max²] (``uncertainty.allocate``), delayed by D = round(delay/Δt) steps, lagged
    as w² ← a w² + (1 − a) w²_delayed with a = exp(−Δt/τ), and turned into the *flown* plant's input
    and Ω_r (``uncertainty.rotor_inputs``). ``step(u)`` -> (u_applied (4,), Ω_r).
    """

    def __init__(self, design, flown, motor_lag_s: float, delay_s: float, dt: float):
        from collections import deque

        from .uncertainty import delay_steps, lag_factor
        self.design, self.flown = design, flown
        self.a = lag_factor(motor_lag_s, dt)
        self.D = delay_steps(delay_s, dt)
        self._line = deque(maxlen=self.D + 1)
        self._w2 = None

    @property
    def active(self) -> bool:
        return self.a > 0 or self.D > 0

    def step(self, u):
        from .uncertainty import allocate, rotor_inputs
        c = allocate(np.asarray(u, dtype=float), self.design, self.flown)
        if not self._line:
            self._line.extend([c] * (self.D + 1))        # the first command, as if held before
        self._line.append(c)
        delayed = self._line[0]
        self._w2 = delayed.copy() if self._w2 is None else self.a * self._w2 + (1.0 - self.a) * delayed
        ua, om = rotor_inputs(self._w2, self.flown)
        return np.asarray(ua, dtype=float), float(om)


class OdometrySensor:
    """What the vehicle's odometry reports: the state plus a bias drawn once and white noise held at
    ``odometry.rate_hz`` (``uncertainty.OdometryNoise``), seeded per vehicle (seed + vehicle)."""

    def __init__(self, d: Disturbances, vehicle: int = 0, duration_s: float = 600.0):
        self.noise, self.bias, self.dt = d.odometry.sample(np.random.default_rng(d.odometry_seed + int(vehicle)),
                                                           float(duration_s))
        self.noise, self.bias = self.noise[0], self.bias[0]

    def measure(self, x, t_s: float):
        k = min(max(int(t_s / self.dt), 0), len(self.noise) - 1)
        return np.asarray(x, dtype=float) + self.bias + self.noise[k]
