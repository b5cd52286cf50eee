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

__all__ = [
    "min_jerk", "WaypointTrajectory", "SineTrajectory", "quintic_to", "GroundToGround"
]


def min_jerk(s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Quintic blend σ(s) = 10s³ − 15s⁴ + 6s⁵ on s ∈ [0, 1] and its first two derivatives.

    Parameters
    ----------
    s : array_like, shape (...)
        Normalised time of the transition, clipped to [0, 1], dimensionless.

    Returns
    -------
    sigma : ndarray, shape (...)
        σ(s), from 0 to 1.
    dsigma : ndarray, shape (...)
        dσ/ds.
    ddsigma : ndarray, shape (...)
        d²σ/ds² (zero with dσ/ds at both ends: the reference is C²).
    """
    s = np.clip(np.asarray(s, dtype=float), 0.0, 1.0)
    s2 = s * s
    sig = s2 * s * (10.0 - 15.0 * s + 6.0 * s2)
    dsig = 30.0 * s2 * (1.0 - s) ** 2
    ddsig = 60.0 * s * (1.0 - s) * (1.0 - 2.0 * s)
    return sig, dsig, ddsig


@dataclass(frozen=True)
class WaypointTrajectory:
    """Waypoints with dwell (thesis §5.4): hover, then per waypoint a minimum-jerk move and a dwell.

    Parameters
    ----------
    start : ndarray, shape (3,)
        Where the leader starts and hovers, m.
    waypoints : ndarray, shape (k, 3)
        The waypoints in order, m.
    hover_s : float
        Hover at the start, s.
    transition_s : float
        Duration of each move (:func:`min_jerk`), s.
    dwell_s : float
        Dwell at each waypoint, s.
    """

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
        """Times the reference reaches each waypoint (the end of its move).

        Returns
        -------
        ndarray, shape (k,)
            s.
        """
        k = np.arange(1, len(self.waypoints) + 1)
        return self.hover_s + k * self.transition_s + (k - 1) * self.dwell_s

    def snapshot_times(self) -> np.ndarray:
        """Times of the end of the dwell at each waypoint, when the group has settled there (Fig. 5.3-5.8).

        Returns
        -------
        ndarray, shape (k,)
            s.
        """
        return self.arrival_times() + self.dwell_s

    def snapshot_labels(self) -> list[str]:
        """Captions of the snapshots, one per waypoint.

        Returns
        -------
        list of str
            ``"leader at (x, y, z)"``.
        """
        return ["leader at (" + ", ".join(f"{v:g}" for v in w) + ")" for w in self.waypoints]

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The leader's reference position, velocity and acceleration at ``t``.

        Parameters
        ----------
        t : float or array_like, shape (...)
            Times, s.

        Returns
        -------
        position : ndarray, shape (..., 3)
            m.
        velocity : ndarray, shape (..., 3)
            m/s.
        acceleration : ndarray, shape (..., 3)
            m/s².
        """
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
    """Sinusoid r(t) = A sin(ω (t − hover_s) + φ) + c per axis after a hover at r(hover_s) (§5.4.1 d).

    Parameters
    ----------
    amplitude : ndarray, shape (3,)
        A, m.
    omega : ndarray, shape (3,)
        ω, rad/s.
    phase : ndarray, shape (3,)
        φ, rad.
    offset : ndarray, shape (3,)
        c, m.
    hover_s : float
        Hover before the sinusoid, s.
    sine_s : float
        Duration of the sinusoid, s.
    """

    amplitude: np.ndarray
    omega: np.ndarray
    phase: np.ndarray
    offset: np.ndarray
    hover_s: float
    sine_s: float

    @property
    def duration(self) -> float:
        """Time the sinusoid ends, s."""
        return self.hover_s + self.sine_s

    def snapshot_times(self) -> np.ndarray:
        """Eight evenly spaced instants of the sinusoidal part.

        Returns
        -------
        ndarray, shape (8,)
            s.
        """
        return self.hover_s + self.sine_s * np.arange(1, 9) / 8.0

    def snapshot_labels(self) -> list[str]:
        """Captions of the snapshots.

        Returns
        -------
        list of str
            ``"t = 12.5 s"`` and so on.
        """
        return [f"t = {t:.1f} s" for t in self.snapshot_times()]

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The leader's reference position, velocity and acceleration at ``t``.

        Parameters
        ----------
        t : float or array_like, shape (...)
            Times, s.

        Returns
        -------
        position : ndarray, shape (..., 3)
            m.
        velocity : ndarray, shape (..., 3)
            m/s.
        acceleration : ndarray, shape (..., 3)
            m/s².
        """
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
    """Quintic from rest at z0 to (z1, v1, 0) at T, continued beyond T at the constant velocity v1.

    The quintic Hermite basis from (z0, 0, 0) at t = 0 to (z1, v1, 0) at t = T (position, velocity,
    acceleration); with v1 = 0 it is ``min_jerk``.

    Parameters
    ----------
    z0, z1 : float
        Start and end positions, m.
    v1 : float
        Velocity at T and after it, m/s.
    T : float
        Duration of the quintic, s (> 0).
    t : float or array_like, shape (K,)
        Times, s.

    Returns
    -------
    pos, vel, acc : ndarray, shape of ``t``
        Position (m), velocity (m/s) and acceleration (m/s²) at ``t``.
    """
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

    Parameters
    ----------
    inner : WaypointTrajectory or SineTrajectory
        The scenario's trajectory, flown between the take-off and the landing.
    takeoff_height : float
        Altitude h the climb reaches, m.
    climb_rate : float
        Peak vertical speed of the climb, m/s.
    descent_rate : float
        Peak vertical speed of the descent, m/s.
    touchdown_m_s : float
        Downward speed at z = 0, m/s.
    tail_s : float
        Time on the ground after the touch-down, s.
    """

    inner: object
    takeoff_height: float
    climb_rate: float
    descent_rate: float
    touchdown_m_s: float
    tail_s: float

    @property
    def takeoff_s(self) -> float:
        """Duration of the climb, s (1.875 h / climb rate: a minimum-jerk climb peaks at 1.875 h / T)."""
        return 1.875 * self.takeoff_height / self.climb_rate

    @property
    def landing_start_s(self) -> float:
        """Time the descent starts (end of the inner trajectory), s."""
        return self.takeoff_s + self.inner.duration

    @property
    def landing_s(self) -> float:
        """Duration of the descent from ``inner``'s end altitude to z = 0, s."""
        z_end = float(self.inner.evaluate(self.inner.duration)[0][2])
        return 1.875 * max(z_end, 1e-3) / self.descent_rate

    @property
    def duration(self) -> float:
        """Time the flight ends (the landing and its tail), s."""
        return self.landing_start_s + self.landing_s + self.tail_s

    def snapshot_times(self) -> np.ndarray:
        """``inner``'s snapshot times shifted by the climb.

        Returns
        -------
        ndarray, shape (k,)
            s.
        """
        return self.takeoff_s + self.inner.snapshot_times()

    def snapshot_labels(self) -> list[str]:
        """``inner``'s snapshot labels.

        Returns
        -------
        list of str
            One label per snapshot time.
        """
        return self.inner.snapshot_labels()

    def evaluate(self, t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The leader's reference at ``t``: the climb, ``inner`` shifted by the climb, the descent.

        Parameters
        ----------
        t : float or array_like, shape (...)
            Times, s.

        Returns
        -------
        position : ndarray, shape (..., 3)
            m.
        velocity : ndarray, shape (..., 3)
            m/s.
        acceleration : ndarray, shape (..., 3)
            m/s².
        """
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
