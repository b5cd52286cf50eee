"""Settings of the PDC with integral action (``pdc_i``, docs/integral.md): ``controller.integral.*``.

Kept apart from ``pdc_integral`` so that ``pdc.ControllerConfig`` can carry them without importing
the law (which imports ``pdc``). Units: the integral states are ∫(x − x_ref) dt, ∫(y − y_ref) dt,
∫(z − z_ref) dt in m·s and ∫wrap(ψ − ψ_ref) dt in rad·s (docs/integral.md eq. I1).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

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


def integral_config_from_fields(f) -> IntegralConfig:
    """``controller.integral.*`` from a ``params_file.Fields``; every key optional (defaults above)."""
    k = "controller.integral."
    return IntegralConfig(
        state_Q=f.array(k + "state_Q_diag", (12,), DEFAULT_STATE_Q_DIAG, nonnegative=True),
        R=f.array(k + "R_diag", (4,), DEFAULT_R_DIAG, positive=True),
        Q=f.array(k + "Q_diag", (4,), DEFAULT_Q_INT_DIAG, nonnegative=True),
        error_limit_m=f.float(k + "error_limit_m", DEFAULT_ERROR_LIMIT_M, positive=True),
        zone_m=f.float(k + "zone_m", DEFAULT_ZONE_M, positive=True),
        input_limit=f.array(k + "input_limit", (4,), DEFAULT_INPUT_LIMIT, positive=True),
        limit=f.array(k + "limit", (4,), DEFAULT_STATE_LIMIT, positive=True),
        heading_frame=f.bool(k + "heading_frame", True),
    )
