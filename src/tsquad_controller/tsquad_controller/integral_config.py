"""Settings of the PDC with integral action (``pdc_i``, docs/integral.md): ``controller.integral.*``.

Kept apart from ``pdc_integral`` so that ``pdc.ControllerConfig`` can carry them without importing
the law (which imports ``pdc``). Units: the integral states are ∫(x − x_ref) dt, ∫(y − y_ref) dt,
∫(z − z_ref) dt in m·s and ∫wrap(ψ − ψ_ref) dt in rad·s (docs/integral.md eq. I1).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from tsquad_msgs_py.param_spec import ParamSpec, read_field

__all__ = [
    "INTEGRATED_NAMES", "DEFAULT_STATE_Q_DIAG", "DEFAULT_R_DIAG", "DEFAULT_Q_INT_DIAG",
    "DEFAULT_ERROR_LIMIT_M", "DEFAULT_ZONE_M", "DEFAULT_INPUT_LIMIT", "DEFAULT_STATE_LIMIT", "IntegralConfig",
    "INTEGRAL_PARAMS", "integral_config_from_fields"
]

#: the errors that are integrated, in integral-state order (docs/integral.md eq. I1)
INTEGRATED_NAMES = ("x", "y", "z", "psi")

#: defaults of a node started without config/controller.yaml (the file carries the same values; the
#: choice, from the robustness sweep's cases, is in docs/integral.md §3)
DEFAULT_STATE_Q_DIAG = (1.0, 0.5, 1.0, 0.5, 50.0, 1.0, 60.0, 20.0, 60.0, 20.0, 60.0, 20.0)
DEFAULT_R_DIAG = (1.0, 10.0, 10.0, 1000.0)
DEFAULT_Q_INT_DIAG = (1.0e4, 1.0e4, 2.0e4, 10.0)
DEFAULT_ERROR_LIMIT_M = 0.5
DEFAULT_ZONE_M = 0.3
DEFAULT_INPUT_LIMIT = (0.2, 0.2, 0.2, 0.2)
DEFAULT_STATE_LIMIT = (0.2, 0.2, 0.15, 1.0)


@dataclass(frozen=True)
class IntegralConfig:
    """``controller.integral.*`` of ``config/controller.yaml`` (docs/integral.md).

    state_Q : (12,) weights of the 12 states and R : (4,) of the inputs in the augmented design
    (eq. I3); Q : (4,) weights of the four integral states; error_limit_m : the position error the
    feedback sees is scaled down to this length, m (eq. I4); zone_m : no integration while the
    position error is longer than this, m; input_limit : (4,) clip of each integrated error, m and
    rad; limit : (4,) clamp of each integral state, m·s and rad·s (eq. I5); heading_frame : the
    horizontal errors and integrals rotated into each local model's yaw (``pdc.ControllerConfig``).
    """

    state_Q: np.ndarray = field(default_factory=lambda: np.asarray(DEFAULT_STATE_Q_DIAG))
    R: np.ndarray = field(default_factory=lambda: np.asarray(DEFAULT_R_DIAG))
    Q: np.ndarray = field(default_factory=lambda: np.asarray(DEFAULT_Q_INT_DIAG))
    error_limit_m: float = DEFAULT_ERROR_LIMIT_M
    zone_m: float = DEFAULT_ZONE_M
    input_limit: np.ndarray = field(default_factory=lambda: np.asarray(DEFAULT_INPUT_LIMIT))
    limit: np.ndarray = field(default_factory=lambda: np.asarray(DEFAULT_STATE_LIMIT))
    heading_frame: bool = True


#: ``controller.integral.*``, listed once: the offline reader (``integral_config_from_fields``) and
#: controller_node's declaration both read them (docs/integral.md; docs/parameters.md is made from them)
_K = "controller.integral."
INTEGRAL_PARAMS = (
    ParamSpec(_K + "state_Q_diag", list(DEFAULT_STATE_Q_DIAG), "pdc_i: LQR weights of the 12 states in the "
              "augmented design (eq. I3), state order", range=(0.0, 1e9), length=12),
    ParamSpec(_K + "R_diag", list(DEFAULT_R_DIAG), "pdc_i: LQR input weights (u1, u2, u3 in N, u4 in N m) in the "
              "augmented design", range=(1e-9, 1e9), length=4),
    ParamSpec(_K + "Q_diag", list(DEFAULT_Q_INT_DIAG), "pdc_i: LQR weights of the integral states of the x, y, z "
              "and ψ errors (eq. I1)", range=(0.0, 1e12), length=4),
    ParamSpec(_K + "error_limit_m", DEFAULT_ERROR_LIMIT_M, "pdc_i: the position error the feedback sees is "
              "scaled down to this length (eq. I4)", unit="m", range=(1e-3, 1e3)),
    ParamSpec(_K + "zone_m", DEFAULT_ZONE_M, "pdc_i: no integration while the position error is longer than "
              "this", unit="m", range=(1e-3, 1e3)),
    ParamSpec(_K + "input_limit", list(DEFAULT_INPUT_LIMIT), "pdc_i: clip of each integrated error (m, m, m, "
              "rad)", range=(1e-6, 1e3), length=4),
    ParamSpec(_K + "limit", list(DEFAULT_STATE_LIMIT), "pdc_i: clamp of each integral state (m·s, m·s, m·s, "
              "rad·s; eq. I5)", range=(1e-6, 1e3), length=4),
    ParamSpec(_K + "heading_frame", True, "pdc_i: rotate the horizontal errors and integrals into each local "
              "model's yaw"),
)


def integral_config_from_fields(f) -> IntegralConfig:
    """``controller.integral.*`` (``INTEGRAL_PARAMS``) from a ``params_file.Fields``; every key optional
    (the defaults above); ConfigError names the file and the field."""
    q, r, qi, lim_e, zone, in_lim, lim, heading = (read_field(f, s) for s in INTEGRAL_PARAMS)
    return IntegralConfig(state_Q=np.asarray(q, dtype=float), R=np.asarray(r, dtype=float),
                          Q=np.asarray(qi, dtype=float), error_limit_m=float(lim_e), zone_m=float(zone),
                          input_limit=np.asarray(in_lim, dtype=float), limit=np.asarray(lim, dtype=float),
                          heading_frame=bool(heading))
