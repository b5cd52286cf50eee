"""Fixed-step integration of batched ODEs."""
from __future__ import annotations

from typing import Callable

import numpy as np

__all__ = ["rk4_step"]


def rk4_step(fun: Callable[[np.ndarray], np.ndarray], x: np.ndarray, dt: float) -> np.ndarray:
    """One classical Runge-Kutta step of ẋ = fun(x) (the input is held over the step).

    ``x`` (N, n) -> (N, n); ``dt`` in s. Fourth-order accurate, global error O(dt⁴).
    """
    k1 = fun(x)
    k2 = fun(x + (0.5 * dt) * k1)
    k3 = fun(x + (0.5 * dt) * k2)
    k4 = fun(x + dt * k3)
    return x + (dt / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)
