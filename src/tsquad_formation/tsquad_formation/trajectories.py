"""Leader reference trajectories (thesis §5.4): waypoints with dwell, and the sinusoid.

Every trajectory is evaluated on scalar or array time ``t`` (s) and returns
``(position, velocity, acceleration)``, each ``(..., 3)`` in m, m/s, m/s².

Waypoints: the leader hovers at its start for ``hover_s``, then for each waypoint moves
there along a minimum-jerk (quintic) path of ``transition_s`` — zero velocity and
acceleration at both ends, so the reference is C² — and dwells ``dwell_s``.

Sinusoid: r(t) = A sin(ω (t − hover_s) + φ) + c per axis after the hover (thesis
§5.4.1 d); the start hover holds r(hover_s).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def min_jerk(s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quintic blend σ(s) = 10s³ − 15s⁴ + 6s⁵ on s ∈ [0, 1] (clipped) and dσ/ds, d²σ/ds²."""
    s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
    s2 = s * s
    sig = s2 * s * (10.0 - 15.0 * s + 6.0 * s2)
    dsig = 30.0 * s2 * (1.0 - s) ** 2
    ddsig = 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s)
    return sig, dsig, ddsig


@dataclass(frozen=True)
class WaypointTrajectory:
    """Start (3,), waypoints (k, 3) m; hover, transition and dwell times, s."""

    start: np.ndarray
    waypoints: np.ndarray
    hover_s: float
    transition_s: float
    dwell_s: float

    @property
    def duration(self) -> float:
        """Time the last dwell ends, s."""
        return self.hover_s + len(self.waypoints) * (self.transition_s + self.dwell_s)

    def arrival_times(self) -> np.ndarray:
        """Time the leader's reference reaches each waypoint (end of its transition), s (k,)."""
        k = np.arange(1, len(self.waypoints) + 1)
        return self.hover_s + k * self.transition_s + (k - 1) * self.dwell_s

    def snapshot_times(self) -> np.ndarray:
        """End of the dwell at each waypoint, s (k,): the group has settled there (Fig. 5.3–5.8)."""
        return self.arrival_times() + self.dwell_s

    def snapshot_labels(self) -> list[str]:
        return ["leader at (" + ", ".join(f"{v:g}" for v in w) + ")" for w in self.waypoints]

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        pts = np.vstack([np.asarray(self.start, dtype=float)[None, :], np.asarray(self.waypoints, dtype=float)])
        period = self.transition_s + self.dwell_s
        tau = t - self.hover_s
        seg = np.clip(np.floor(tau / period).astype(int), 0, len(self.waypoints) - 1)
        local = tau - seg * period
        s = np.where(tau < 0, 0.0, local / self.transition_s)
        s = np.where(tau >= len(self.waypoints) * period, 1.0, s)
        sig, dsig, ddsig = min_jerk(s)
        moving = (s > 0.0) & (s < 1.0)
        a, b = pts[seg], pts[seg + 1]
        delta = b - a
        pos = a + sig[..., None] * delta
        vel = np.where(moving[..., None], (dsig / self.transition_s)[..., None] * delta, 0.0)
        acc = np.where(moving[..., None], (ddsig / self.transition_s ** 2)[..., None] * delta, 0.0)
        return pos, vel, acc


@dataclass(frozen=True)
class SineTrajectory:
    """r(t) = A sin(ω (t − hover_s) + φ) + c per axis; A, ω, φ, c (3,) in m, rad/s, rad, m."""

    amplitude: np.ndarray
    omega: np.ndarray
    phase: np.ndarray
    offset: np.ndarray
    hover_s: float
    sine_s: float

    @property
    def duration(self) -> float:
        return self.hover_s + self.sine_s

    def snapshot_times(self) -> np.ndarray:
        """Eight evenly spaced instants of the sinusoidal part, s."""
        return self.hover_s + self.sine_s * np.arange(1, 9) / 8.0

    def snapshot_labels(self) -> list[str]:
        return [f"t = {t:.1f} s" for t in self.snapshot_times()]

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        a, w, ph, c = (np.asarray(v, dtype=float) for v in (self.amplitude, self.omega, self.phase, self.offset))
        tau = np.maximum(t - self.hover_s, 0.0)[..., None]
        moving = (t > self.hover_s)[..., None]
        arg = w * tau + ph
        pos = a * np.sin(arg) + c
        vel = np.where(moving, a * w * np.cos(arg), 0.0)
        acc = np.where(moving, -a * w * w * np.sin(arg), 0.0)
        return pos, vel, acc


def quintic_to(z0: float, z1: float, v1: float, T: float, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quintic from (z0, 0, 0) at t = 0 to (z1, v1, 0) at t = T (position, velocity, acceleration), held
    beyond T at constant velocity v1 (the quintic Hermite basis; with v1 = 0 it is ``min_jerk``)."""
    t = np.asarray(t, dtype=float)
    s = np.clip(t / T, 0.0, 1.0)
    s2, s3 = s * s, s * s * s
    h0 = 1.0 - s3 * (10.0 - 15.0 * s + 6.0 * s2)
    h4 = s3 * (-4.0 + 7.0 * s - 3.0 * s2)
    d0 = s2 * (-30.0 + 60.0 * s - 30.0 * s2)
    d4 = s2 * (-12.0 + 28.0 * s - 15.0 * s2)
    e0 = s * (-60.0 + 180.0 * s - 120.0 * s2)
    e4 = s * (-24.0 + 84.0 * s - 60.0 * s2)
    pos = z0 * h0 + T * v1 * h4 + z1 * (1.0 - h0)
    vel = (z0 * d0 + T * v1 * d4 - z1 * d0) / T
    acc = (z0 * e0 + T * v1 * e4 - z1 * e0) / T ** 2
    after = t > T
    pos = np.where(after, z1 + v1 * (t - T), pos)
    return pos, np.where(after, v1, vel), np.where(after, 0.0, acc)


@dataclass(frozen=True)
class GroundToGround:
    """A flight from the ground to the ground around a scenario's trajectory ``inner`` (``starts: ground``).

    Take-off: from z = 0 under ``inner``'s start to its altitude h on a minimum-jerk climb of
    ``takeoff_s`` = 1.875 h / climb rate (its peak vertical speed is the climb rate); then ``inner``
    (which starts with its hover, where the formation forms up), time-shifted by ``takeoff_s``; then
    the landing: from ``inner``'s end a quintic descent of ``landing_s`` = 1.875 h_end / descent rate to
    z = 0 reached at the touch-down speed ``touchdown_m_s`` (downwards, so the vehicles meet the ground
    at that speed, not asymptotically), continued below z = 0 at that speed; ``tail_s`` after it.
    """

    inner: object
    takeoff_height: float
    climb_rate: float
    descent_rate: float
    touchdown_m_s: float
    tail_s: float

    @property
    def takeoff_s(self) -> float:
        return 1.875 * self.takeoff_height / self.climb_rate

    @property
    def landing_start_s(self) -> float:
        """Time the descent starts (end of the inner trajectory), s."""
        return self.takeoff_s + self.inner.duration

    @property
    def landing_s(self) -> float:
        z_end = float(self.inner.evaluate(self.inner.duration)[0][2])
        return 1.875 * max(z_end, 1e-3) / self.descent_rate

    @property
    def duration(self) -> float:
        return self.landing_start_s + self.landing_s + self.tail_s

    def snapshot_times(self) -> np.ndarray:
        return self.takeoff_s + self.inner.snapshot_times()

    def snapshot_labels(self) -> list[str]:
        return self.inner.snapshot_labels()

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        t = np.asarray(t, dtype=float)
        pos, vel, acc = (np.array(a, dtype=float) for a in self.inner.evaluate(t - self.takeoff_s))
        up = t < self.takeoff_s
        z, dz, ddz = quintic_to(0.0, self.takeoff_height, 0.0, self.takeoff_s, t)
        end = pos[..., 2]
        zl, dzl, ddzl = quintic_to(self.inner.evaluate(self.inner.duration)[0][2], 0.0, -self.touchdown_m_s,
                                   self.landing_s, t - self.landing_start_s)
        down = t >= self.landing_start_s
        pos[..., 2] = np.where(up, z, np.where(down, zl, end))
        vel[..., 2] = np.where(up, dz, np.where(down, dzl, vel[..., 2]))
        acc[..., 2] = np.where(up, ddz, np.where(down, ddzl, acc[..., 2]))
        return pos, vel, acc
