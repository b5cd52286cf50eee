"""Wind: mean wind, Dryden turbulence (MIL-F-8785C / MIL-HDBK-1797) and 1-cosine gusts,
and the aerodynamic drag force the wind puts on the vehicle. Pure numpy, no ROS.

Frames and units
----------------
World frame ENU (z up), as the state of eq. 3.5. Wind velocities ``v_w`` in m/s, forces
in N, times in s, lengths in m. The turbulence components (u, v, w) are longitudinal
(along the mean wind's horizontal direction, world x if there is no mean wind),
lateral (horizontal, 90° to the left of it) and vertical (world z).

Drag model
----------
The wind enters eq. 3.2 as a translational drag on the velocity relative to the air::

    F = −K_w ⊙ (v − v_w)          (per world axis, K_w in N·s/m)

Written into the plant as: the model's translational drag coefficients (Kftx, Kfty,
Kftz of eq. 3.2) replaced by K_w, and the world force ``K_w ⊙ v_w`` held over each
integration step (``drag_force``). With ``drag.model: model`` K_w = (Kftx, Kfty, Kftz)
exactly; with ``rotor`` (the default of ``config/disturbances.yaml``) K_w is a separate
parameter of rotor-drag size, because the model's 5.6e-4 N·s/m (Bouabdallah's
coefficients) make even severe wind move a 0.486 kg vehicle by < 0.01 m/s².

Dryden forms (MIL-F-8785C §3.7.2, MIL-HDBK-1797 App. A; one-sided PSD over ω ≥ 0, so
that ∫₀^∞ Φ dω = σ²), with τ = L/V::

    H_u(s) = σ_u √(2 L_u/(π V)) · 1/(1 + τ_u s)
    H_v(s) = σ_v √(L_v/(π V)) · (1 + √3 τ_v s)/(1 + τ_v s)²
    H_w(s) = σ_w √(L_w/(π V)) · (1 + √3 τ_w s)/(1 + τ_w s)²

driven by unit white noise. Autocorrelations: R_u(ξ) = σ_u² e^{−ξ/L_u},
R_v(ξ) = σ_v² (1 − ξ/(2 L_v)) e^{−ξ/L_v} (and w likewise), ξ = V·lag.

Low-altitude intensities and scales (MIL-F-8785C, h < 1000 ft, h in ft)::

    L_w = h,   L_u = L_v = h / (0.177 + 0.000823 h)^1.2
    σ_w = 0.1 W20,   σ_u/σ_w = σ_v/σ_w = 1 / (0.177 + 0.000823 h)^0.4

W20 the wind speed at 20 ft: light 15 kt, moderate 30 kt, severe 45 kt. The forms are
stated for h ≥ 10 ft; lower altitudes are clamped to 10 ft (3.048 m).

Discretisation: each filter is written in state space and sampled exactly as a
continuous-time Gauss–Markov process (van Loan:
A_d = e^{AΔ}, Q_d = ∫₀^Δ e^{As} B q Bᵀ e^{Aᵀs} ds with q = π, the two-sided intensity of
the one-sided unit PSD), so the sampled sequence has exactly the continuous process's
variance and autocorrelation at the sample instants, at any sample period Δ. Between
samples the velocity is held (``rate_hz``, default 100 Hz ≫ V/L).

Frozen turbulence needs an airspeed: V = max(|mean wind|, ``min_airspeed_m_s``); a
hovering vehicle in still mean air is given the field advected at ``min_airspeed_m_s``.

1-cosine gust (MIL-F-8785C §3.7.4)::

    v_g(x) = (v_m / 2) (1 − cos(π x / d_m)),  0 ≤ x ≤ 2 d_m,  x = V (t − t₀)

peak v_m at x = d_m, total length 2 d_m (``length_m``), duration 2 d_m / V.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.linalg import expm

__all__ = [
    "FT", "KNOT", "W20_PRESETS", "MIN_ALTITUDE_M", "low_altitude_dryden", "discretise", "Gust", "WindConfig",
    "DrydenFilters", "wind_frame", "wind_velocity", "n_wind_samples", "wind_normals", "drag_force", "with_drag"
]


FT = 0.3048          #: m per ft
KNOT = 0.514444      #: m/s per knot
#: MIL-F-8785C W20 (wind speed at 20 ft) of the named low-altitude intensities, m/s
W20_PRESETS = {"none": 0.0, "light": 15.0 * KNOT, "moderate": 30.0 * KNOT, "severe": 45.0 * KNOT}
MIN_ALTITUDE_M = 10.0 * FT


def low_altitude_dryden(altitude_m: float, w20_m_s: float) -> tuple[np.ndarray, np.ndarray]:
    """MIL-F-8785C low-altitude Dryden intensities and scale lengths.

    Parameters
    ----------
    altitude_m : height above ground, m (clamped below to 10 ft = 3.048 m).
    w20_m_s : wind speed at 20 ft, m/s (``W20_PRESETS``).

    Returns
    -------
    sigma : (3,) σ_u, σ_v, σ_w in m/s;  L : (3,) L_u, L_v, L_w in m.
    """
    if not (math.isfinite(altitude_m) and altitude_m > 0):
        raise ValueError(f"altitude_m must be > 0, got {altitude_m}")
    if not (math.isfinite(w20_m_s) and w20_m_s >= 0):
        raise ValueError(f"w20_m_s must be >= 0, got {w20_m_s}")
    h = max(altitude_m, MIN_ALTITUDE_M) / FT
    k = 0.177 + 0.000823 * h
    L = np.array([h / k ** 1.2, h / k ** 1.2, h]) * FT
    sw = 0.1 * w20_m_s
    sigma = np.array([sw / k ** 0.4, sw / k ** 0.4, sw])
    return sigma, L


def _dryden_ss(kind: str, sigma: float, L: float, V: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(A, B, C) of one Dryden filter, unit white noise input, velocity output (m/s)."""
    tau = L / V
    if kind == "u":
        g = sigma * math.sqrt(2.0 * L / (math.pi * V))
        return np.array([[-1.0 / tau]]), np.array([[1.0]]), np.array([[g / tau]])
    # (1 + √3 τ s)/(1 + τ s)² = (√3 s/τ + 1/τ²) / (s² + 2 s/τ + 1/τ²), controllable canonical form
    g = sigma * math.sqrt(L / (math.pi * V))
    A = np.array([[0.0, 1.0], [-1.0 / tau ** 2, -2.0 / tau]])
    B = np.array([[0.0], [1.0]])
    C = g * np.array([[1.0 / tau ** 2, math.sqrt(3.0) / tau]])
    return A, B, C


def discretise(A: np.ndarray, B: np.ndarray, dt: float, q: float = math.pi) -> tuple[np.ndarray, np.ndarray]:
    """Exact sampling of ẋ = A x + B w, w white with two-sided intensity ``q`` (van Loan).

    Returns (A_d, L_d): x[k+1] = A_d x[k] + L_d n[k], n ~ N(0, I), L_d L_dᵀ = Q_d.
    """
    n = A.shape[0]
    M = np.zeros((2 * n, 2 * n))
    M[:n, :n] = -A
    M[:n, n:] = q * (B @ B.T)
    M[n:, n:] = A.T
    E = expm(M * dt)
    Ad = E[n:, n:].T
    Qd = Ad @ E[:n, n:]
    Qd = 0.5 * (Qd + Qd.T)
    w, V = np.linalg.eigh(Qd)
    Ld = V * np.sqrt(np.maximum(w, 0.0))   # a square root that tolerates a rank-deficient Q_d
    return Ad, Ld


@dataclass(frozen=True)
class Gust:
    """One discrete 1-cosine gust: peak ``amplitude_m_s`` (3,) world frame, total length
    ``length_m`` (= 2 d_m), starting at ``start_s``; advected at the field's airspeed."""

    start_s: float
    length_m: float
    amplitude_m_s: tuple[float, float, float]

    def velocity(self, t: np.ndarray, airspeed: float) -> np.ndarray:
        """Gust velocity (T, 3), m/s, at times ``t`` (T,) s."""
        t = np.asarray(t, dtype=float)
        x = airspeed * (t - self.start_s)
        inside = (x >= 0.0) & (x <= self.length_m)
        shape = np.where(inside, 0.5 * (1.0 - np.cos(2.0 * np.pi * x / self.length_m)), 0.0)
        return shape[:, None] * np.asarray(self.amplitude_m_s, dtype=float)


@dataclass(frozen=True)
class WindConfig:
    """Wind and drag settings (``config/disturbances.yaml`` ``wind.*``, ``drag.*``).

    enabled : False leaves the plant exactly as without this module.
    mean_m_s : (3,) mean wind, world frame, m/s.
    w20_m_s : MIL-F-8785C wind speed at 20 ft that sets σ (0 = no turbulence).
    altitude_m : height the low-altitude forms are evaluated at, m.
    min_airspeed_m_s : advection speed V when the mean wind is slower, m/s.
    rate_hz : turbulence sample rate (held between samples), Hz.
    gusts : discrete 1-cosine gusts.
    drag_model : ``rotor`` (K_w = ``drag_N_s_m``) or ``model`` (K_w = the model's Kft).
    drag_N_s_m : (3,) K_w per world axis, N·s/m, for ``rotor``.
    correlation : formation flights: ``shared`` (one velocity for every vehicle, the
        limit of separations ≪ L) or ``independent`` (one independent field per vehicle).
    """

    enabled: bool = False
    mean_m_s: tuple[float, float, float] = (0.0, 0.0, 0.0)
    w20_m_s: float = 0.0
    altitude_m: float = 5.0
    min_airspeed_m_s: float = 5.0
    rate_hz: float = 100.0
    gusts: tuple[Gust, ...] = ()
    drag_model: str = "rotor"
    drag_N_s_m: tuple[float, float, float] = (0.25, 0.25, 0.25)
    correlation: str = "shared"
    seed: int = 0

    @property
    def airspeed(self) -> float:
        """V of the frozen-turbulence hypothesis, m/s."""
        return max(float(np.linalg.norm(self.mean_m_s[:2])), self.min_airspeed_m_s)

    def drag_coefficients(self, p) -> np.ndarray:
        """K_w (3,) N·s/m for vehicle parameters ``p`` (QuadParams)."""
        if self.drag_model == "model":
            return np.array([p.Kftx, p.Kfty, p.Kftz])
        return np.asarray(self.drag_N_s_m, dtype=float)


@dataclass
class DrydenFilters:
    """Discrete Dryden filters of one (σ, L, V, Δ) set: per component A_d, L_d, C."""

    sigma: np.ndarray
    L: np.ndarray
    V: float
    dt: float
    mats: list = field(default_factory=list)

    @classmethod
    def make(cls, sigma, L, V: float, dt: float) -> "DrydenFilters":
        if not (V > 0 and dt > 0):
            raise ValueError(f"airspeed and dt must be > 0, got V={V}, dt={dt}")
        mats = []
        for kind, s, scale in zip("uvw", sigma, L):
            # built at σ = 1 and scaled on output, so σ = 0 is allowed
            A, B, C = _dryden_ss(kind, 1.0, float(scale), V)
            Ad, Ld = discretise(A, B, dt)
            mats.append((Ad, Ld, C * float(s)))
        return cls(np.asarray(sigma, float), np.asarray(L, float), V, dt, mats)

    #: standard normals one sample of every filter takes (u: 1 state, v: 2, w: 2)
    N_STATES = 5

    def sample(self, n_samples: int, rng: np.random.Generator, batch: int = 1) -> np.ndarray:
        """Stationary turbulence (batch, n_samples, 3) in (u, v, w), m/s (``from_normals``)."""
        return self.from_normals(rng.standard_normal((batch, self.N_STATES)),
                                 rng.standard_normal((batch, n_samples, self.N_STATES)))

    def from_normals(self, z0: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Turbulence (batch, S, 3) from standard normals: z0 (batch, 5) sets each filter's start
        from its stationary distribution (no start-up transient), z (batch, S, 5) the innovations."""
        batch, n_samples = z.shape[0], z.shape[1]
        out = np.empty((batch, n_samples, 3))
        col = 0
        for c, (Ad, Ld, C) in enumerate(self.mats):
            n = Ad.shape[0]
            # stationary covariance: P = Ad P Adᵀ + Qd
            Qd = Ld @ Ld.T
            P = np.linalg.solve(np.eye(n * n) - np.kron(Ad, Ad), Qd.reshape(-1)).reshape(n, n)
            Pw, Pv = np.linalg.eigh(0.5 * (P + P.T))
            x = z0[:, col:col + n] @ (Pv * np.sqrt(np.maximum(Pw, 0.0))).T
            innov = np.ascontiguousarray(np.moveaxis(z[:, :, col:col + n], 1, 0)) @ Ld.T   # (S, batch, n)
            AdT, Cv = Ad.T, C[0]
            for k in range(n_samples):
                out[:, k, c] = x @ Cv
                x = x @ AdT + innov[k]
            col += n
        return out


def wind_frame(mean_m_s) -> np.ndarray:
    """(3, 3) rotation whose columns are the world directions of (u, v, w)."""
    h = np.asarray(mean_m_s, dtype=float)[:2]
    n = float(np.linalg.norm(h))
    c, s = (h / n) if n > 1e-9 else (1.0, 0.0)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def wind_velocity(cfg: WindConfig, duration_s: float, rng: np.random.Generator | None = None, batch: int = 1,
                  w20_m_s=None, normals: tuple[np.ndarray, np.ndarray] | None = None) -> tuple[np.ndarray, float]:
    """Wind velocity samples (batch, S, 3), world frame, m/s, and their period Δ (s).

    Mean wind + Dryden turbulence (rotated from (u, v, w) into the world by the mean wind's
    heading) + gusts. Sample k holds over [k Δ, (k+1) Δ); S = ceil(duration/Δ) + 1.
    ``w20_m_s`` (batch,) overrides ``cfg.w20_m_s`` per batch member (σ ∝ W20, L does not
    change). The turbulence's standard normals come from ``rng`` or, given, ``normals`` =
    (z0 (batch, 5), z (batch, S, 5)) (``wind_normals``), so a case can be re-made alone.
    """
    dt = 1.0 / cfg.rate_hz
    S = n_wind_samples(cfg, duration_s)
    t = np.arange(S) * dt
    out = np.broadcast_to(np.asarray(cfg.mean_m_s, float), (batch, S, 3)).copy()
    w20 = np.full(batch, cfg.w20_m_s) if w20_m_s is None else np.broadcast_to(np.asarray(w20_m_s, float), (batch,))
    if np.any(w20 > 0):
        sigma1, L = low_altitude_dryden(cfg.altitude_m, 1.0)
        filt = DrydenFilters.make(sigma1, L, cfg.airspeed, dt)
        if normals is None:
            normals = wind_normals(rng, S, batch)
        turb = filt.from_normals(*normals) * w20[:, None, None]      # σ ∝ W20
        out += turb @ wind_frame(cfg.mean_m_s).T
    for g in cfg.gusts:
        out += g.velocity(t, cfg.airspeed)[None]
    return out, dt


def n_wind_samples(cfg: WindConfig, duration_s: float) -> int:
    """S, the number of wind samples ``wind_velocity`` makes for ``duration_s``."""
    return int(math.ceil(duration_s * cfg.rate_hz - 1e-9)) + 1


def wind_normals(rng: np.random.Generator, n_samples: int, batch: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """The standard normals of ``wind_velocity``: (z0 (batch, 5), z (batch, S, 5))."""
    return (rng.standard_normal((batch, DrydenFilters.N_STATES)),
            rng.standard_normal((batch, n_samples, DrydenFilters.N_STATES)))


def drag_force(K_w: np.ndarray, v_wind: np.ndarray) -> np.ndarray:
    """World force K_w ⊙ v_w (…, 3), N: with the plant's translational drag set to K_w this
    makes the total drag −K_w ⊙ (v − v_w)."""
    return np.asarray(K_w, float) * np.asarray(v_wind, float)


def with_drag(p, K_w: np.ndarray):
    """QuadParams ``p`` with its translational drag (Kftx, Kfty, Kftz) replaced by K_w."""
    from dataclasses import replace
    K_w = np.asarray(K_w, float)
    return replace(p, Kftx=float(K_w[0]), Kfty=float(K_w[1]), Kftz=float(K_w[2]))
