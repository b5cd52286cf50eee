"""Figures of merit shared by the experiments and the formation flights.

Every function takes time series as arrays (time along axis 0) and returns plain
floats, so results go straight into ``metrics.json``.
"""
from __future__ import annotations

import numpy as np

__all__ = ["RIPPLE_CUTOFF_HZ", "settling_time", "overshoot_pct", "max_tilt_deg", "rms", "ripple"]


#: cut-off of the ripple high-pass, Hz (see ``ripple``)
RIPPLE_CUTOFF_HZ = 1.0


def settling_time(t: np.ndarray, y: np.ndarray, target: float, start: float, band: float = 0.02) -> float:
    """Last entry into the band |y − target| ≤ band·|target − start| (s; 0 if always inside).

    ``t`` (T,) s, ``y`` (T,). Returns ``inf`` if the signal ends outside the band.
    """
    tol = band * abs(target - start)
    outside = np.flatnonzero(np.abs(np.asarray(y) - target) > tol)
    if outside.size == 0:
        return 0.0
    last = outside[-1]
    if last == len(t) - 1:
        return float("inf")
    return float(t[last + 1])


def overshoot_pct(y: np.ndarray, target: float, start: float) -> float:
    """Largest excursion beyond the target, in % of the step size (0 if none)."""
    step = target - start
    if step == 0:
        return 0.0
    beyond = (np.asarray(y) - target) * np.sign(step)
    return float(max(0.0, beyond.max()) / abs(step) * 100.0)


def max_tilt_deg(x: np.ndarray) -> float:
    """Largest tilt of the body z axis from vertical, arccos(cos φ cos θ), in degrees; ``x`` (T, 12)."""
    c = np.cos(np.asarray(x)[..., 0]) * np.cos(np.asarray(x)[..., 2])
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))).max())


def rms(a: np.ndarray, axis=None) -> float:
    """Root mean square."""
    return float(np.sqrt(np.mean(np.square(a), axis=axis)))


def ripple(t: np.ndarray, error: np.ndarray, cutoff_hz: float = RIPPLE_CUTOFF_HZ) -> float:
    """Ripple of a tracking error, m: RMS of its part above ``cutoff_hz``.

    ``error`` (T,) or (T, k) (e.g. the x, y, z position error) sampled at the
    times ``t`` (T,), uniform. The slow part of the error (lag, transient) is
    removed with a zero-phase 4th-order Butterworth low-pass (scipy ``filtfilt``)
    and the RMS of the vector norm of what is left is returned. The same cut-off,
    window and reference make runs with different operating-point sets comparable;
    it is what "fewer ripples" (thesis section 4.4.4) is measured with.
    """
    t = np.asarray(t, dtype=float)
    e = np.asarray(error, dtype=float)
    if e.ndim == 1:
        e = e[:, None]
    if len(t) < 16:
        return 0.0
    fs = 1.0 / float(np.mean(np.diff(t)))
    if cutoff_hz >= 0.5 * fs:
        return 0.0
    from scipy import signal  # ~0.6 s to import: not on a node's start-up path (issue 13)
    b, a = signal.butter(4, cutoff_hz / (0.5 * fs))
    slow = signal.filtfilt(b, a, e, axis=0)
    return rms(np.linalg.norm(e - slow, axis=1))
