"""LQR weights for another vehicle: ``config/controller.yaml``'s Q and R, with R scaled to its inputs.

The project's weights are Bryson-style, 1/(largest acceptable value)² (docs/readings.md §4), chosen for
the thesis vehicle (Table 3.4). Q weighs metres, radians and their rates, which mean the same on any
vehicle: it is kept. R weighs the inputs in N (u1, u2, u3) and in the units of u4 = d Σ±ω_i², whose
sizes scale with the vehicle: each entry is multiplied by (s_thesis / s_vehicle)², s the input's scale at
hover — m g for u1, u2, u3 and m g d / b for u4 (eq. 3.3 at ω_i = ω_eq) — so an input a given fraction of
its hover value costs the same on every vehicle. The operating points (Tables 3.1, 3.5: attitudes and
rates) are kept; the T-S models and gains are derived from the vehicle's own parameters
(``PDCController``). The thesis vehicle gets the weights unchanged.
"""
from __future__ import annotations

from dataclasses import replace

import numpy as np

from tsquad_dynamics.params import QuadParams

from .pdc import ControllerConfig


def input_scales(p: QuadParams) -> np.ndarray:
    """(4,) hover scales of (u1, u2, u3, u4): m g, m g, m g (N) and m g d / b."""
    w = p.m * p.g
    return np.array([w, w, w, w * p.d / p.b])


def scaled_config(cfg: ControllerConfig, p: QuadParams, design: QuadParams = QuadParams()) -> ControllerConfig:
    """``cfg`` with R multiplied by (input_scales(design) / input_scales(p))²; Q and the rest unchanged."""
    ratio = input_scales(design) / input_scales(p)
    if np.all(ratio == 1.0):
        return cfg
    return replace(cfg, R=np.asarray(cfg.R, dtype=float) * ratio ** 2)
