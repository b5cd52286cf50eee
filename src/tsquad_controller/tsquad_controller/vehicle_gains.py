"""LQR weights for another vehicle: ``config/controller.yaml``'s Q and R, with R scaled to its inputs.

The project's weights are Bryson-style, 1/(largest acceptable value)² (docs/readings.md §4), chosen for
the thesis vehicle (Table 3.4). Q weighs metres, radians and their rates, which mean the same on any
vehicle: it is kept. R weighs the inputs, whose sizes scale with the vehicle's weight: every entry is
multiplied by (m_thesis / m)², so an input a given fraction of the hover thrust m g costs the same on
every vehicle. u4 (= d Σ±ω_i²) is scaled like the thrusts: scaling it by its own hover size m g d / b
instead made the Iris's yaw input 19x cheaper than the thrusts' and its 60° yaw step diverged on eq. 3.2
(measured: settling never; with the thrust ratio 4.35 s). The operating points (Tables 3.1, 3.5: attitudes and
rates) are kept; the T-S models and gains are derived from the vehicle's own parameters
(``PDCController``). The thesis vehicle gets the weights unchanged.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from tsquad_dynamics.params import QuadParams

from .pdc import ControllerConfig

__all__ = [
    "input_scales", "scaled_config"
]


def input_scales(p: QuadParams) -> np.ndarray:
    """(4,) scales of (u1, u2, u3, u4): the hover thrust m g (N) for each."""
    return np.full(4, p.m * p.g)


def scaled_config(cfg: ControllerConfig, p: QuadParams, design: QuadParams = QuadParams()) -> ControllerConfig:
    """``cfg`` with R multiplied by (input_scales(design) / input_scales(p))²; Q and the rest unchanged."""
    ratio = input_scales(design) / input_scales(p)
    if np.all(ratio == 1.0):
        return cfg
    return replace(cfg, R=np.asarray(cfg.R, dtype=float) * ratio ** 2)
