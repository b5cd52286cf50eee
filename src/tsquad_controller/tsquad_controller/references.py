"""Reference trajectories for a single vehicle (thesis section 4.4): step and sinusoid.

A reference is a function ``t -> x_ref`` (12,) in the state order of eq. 3.5: desired
position, velocity, yaw and yaw rate; desired roll and pitch 0 (docs/readings.md §4).
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tsquad_dynamics.model import DPSI, DX, PSI, X

__all__ = ["StepReference", "SineReference"]


@dataclass(frozen=True)
class StepReference:
    """Constant target position (m) and yaw (rad) from t = 0 (thesis section 4.4.1 a)."""

    position: tuple[float, float, float] = (3.0, 4.0, 5.0)
    yaw: float = np.pi / 3

    def __call__(self, t: float) -> np.ndarray:
        r = np.zeros(12)
        r[[X, X + 2, X + 4]] = self.position
        r[PSI] = self.yaw
        return r


@dataclass(frozen=True)
class SineReference:
    """r(t) = A sin(ω t + φ) + offset on x, y, z (thesis section 4.4.1 b), yaw held.

    amplitude, offset : (3,) m; omega : (3,) rad/s; phase : (3,) rad. Desired velocities
    are the exact derivatives A ω cos(ω t + φ), so the controller is not asked to lag.
    """

    amplitude: tuple[float, float, float] = (1.0, 1.0, 0.5)
    omega: tuple[float, float, float] = (0.5, 0.5, 0.5)
    phase: tuple[float, float, float] = (0.0, np.pi / 2, 0.0)
    offset: tuple[float, float, float] = (0.0, -1.0, 1.0)
    yaw: float = 0.0

    def __call__(self, t: float) -> np.ndarray:
        a, w, ph, off = (np.asarray(v, dtype=float) for v in (self.amplitude, self.omega,
                                                              self.phase, self.offset))
        r = np.zeros(12)
        r[[X, X + 2, X + 4]] = a * np.sin(w * t + ph) + off
        r[[DX, DX + 2, DX + 4]] = a * w * np.cos(w * t + ph)
        r[PSI] = self.yaw
        r[DPSI] = 0.0
        return r
