"""Closed-loop simulation of one vehicle (or a batch) against a time-varying reference."""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .closed_loop import ClosedLoop

__all__ = ["Trajectory", "simulate"]


@dataclass
class Trajectory:
    """Time series of a run: ``t`` (T,) s, ``x`` (T, N, 12) states, ``x_ref`` (T, N, 12)."""

    t: np.ndarray
    x: np.ndarray
    x_ref: np.ndarray


def simulate(loop: ClosedLoop, reference: Callable[[float], np.ndarray], x0: np.ndarray,
             duration: float, dt: float, record_every: int = 1) -> Trajectory:
    """Fly ``x0`` (N, 12) for ``duration`` s with control and RK4 at ``dt`` (ZOH).

    ``reference(t)`` gives x_ref, (12,) or (N, 12). States are recorded every
    ``record_every`` steps, starting with the initial state at t = 0.
    """
    x = np.array(x0, dtype=float, copy=True)
    if x.ndim == 1:
        x = x[None, :]
    steps = int(round(duration / dt))
    n_rec = steps // record_every + 1
    ts = np.empty(n_rec)
    xs = np.empty((n_rec,) + x.shape)
    rs = np.empty((n_rec,) + x.shape)
    out = np.empty_like(x)
    k_rec = 0
    for k in range(steps + 1):
        t = k * dt
        ref = np.broadcast_to(reference(t), x.shape)
        if k % record_every == 0:
            ts[k_rec], xs[k_rec], rs[k_rec] = t, x, ref
            k_rec += 1
        if k == steps:
            break
        loop.step(x, ref, dt, out=out)
        x, out = out, x
        if not np.all(np.isfinite(x)):
            raise FloatingPointError(f"state diverged at t = {t:.3f} s")
    return Trajectory(ts[:k_rec], xs[:k_rec], rs[:k_rec])
