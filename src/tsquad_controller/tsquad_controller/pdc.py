"""PDC state feedback with LQR local gains (thesis eq. 4.5, SPEC section 4).

u = u_ff(x) − Σ_i μ_i(ξ) K_i (x − x_ref), with u_ff the tilt-compensated hover
thrust and the yaw error wrapped to (−π, π].
"""
from __future__ import annotations

import os
from dataclasses import dataclass

import numpy as np

from tsquad_dynamics.config import Fields, load_fields
from tsquad_dynamics.model import PHI, PSI, THETA, hover_input
from tsquad_dynamics.params import QuadParams
from tsquad_dynamics.ts_model import TSModel, memberships

from .linearize import ts_model
from .lqr import closed_loop_max_real_eig, lqr_gains
from .operating_points import OperatingPoints


@dataclass(frozen=True)
class ControllerConfig:
    """LQR weights and law settings from ``config/controller.yaml``.

    Q : (12,) state weights, R : (4,) input weights, min_cos : bound of cos φ cos θ in
    u_ff, rate_hz : control rate of controller_node and the offline simulator.
    """

    Q: np.ndarray
    R: np.ndarray
    min_cos: float = 0.2
    rate_hz: float = 1000.0


def controller_config_from_fields(f: Fields) -> ControllerConfig:
    return ControllerConfig(
        Q=f.array("controller.Q_diag", (12,), nonnegative=True),
        R=f.array("controller.R_diag", (4,), positive=True),
        min_cos=f.float("controller.min_cos_tilt", 0.2, lo=1e-3, hi=1.0),
        rate_hz=f.float("controller.rate_hz", 1000.0, positive=True),
    )


def load_controller_config(path: str | os.PathLike = "controller") -> ControllerConfig:
    """Read ``config/controller.yaml``; ``ConfigError`` names file and field on bad values."""
    f = load_fields(path)
    cfg = controller_config_from_fields(f)
    f.finish()
    return cfg


def wrap_angle(a: np.ndarray) -> np.ndarray:
    """Wrap radians to (−π, π]."""
    return np.pi - np.mod(np.pi - np.asarray(a, dtype=float), 2.0 * np.pi)


def tracking_error(x: np.ndarray, x_ref: np.ndarray) -> np.ndarray:
    """x − x_ref with the yaw component wrapped; (N, 12) -> (N, 12)."""
    e = np.asarray(x, dtype=float) - x_ref
    e[..., PSI] = wrap_angle(e[..., PSI])
    return e


class PDCController:
    """PDC–LQR controller for one operating-point set; batched over vehicles.

    Attributes: ``ts`` (the T-S model the gains were designed on), ``K`` (M, 4, 12)
    local LQR gains, ``p`` the quadrotor parameters.
    """

    def __init__(self, p: QuadParams, ops: OperatingPoints, cfg: ControllerConfig):
        self.p = p
        self.ops = ops
        self.cfg = cfg
        self.ts: TSModel = ts_model(ops, p)
        self.K = lqr_gains(self.ts.A, self.ts.B, np.diag(cfg.Q), np.diag(cfg.R))
        #: (12, M*4): e @ K_stack gives every local feedback at once
        self.K_stack = np.ascontiguousarray(self.K.reshape(-1, 12).T)

    @property
    def closed_loop_max_real_eig(self) -> float:
        """max Re eig(A_i − B_i K_i) over the local models, 1/s."""
        return closed_loop_max_real_eig(self.ts.A, self.ts.B, self.K)

    def memberships(self, x: np.ndarray) -> np.ndarray:
        """μ (N, M) at states (N, 12)."""
        return memberships(np.asarray(x)[..., [PHI, THETA, PSI]], self.ops.centres, self.ops.sigmas)

    def control(self, x: np.ndarray, x_ref: np.ndarray) -> np.ndarray:
        """Commanded input u (N, 4) for states and references (N, 12) — eq. 4.5."""
        x = np.asarray(x, dtype=float)
        e = tracking_error(x, x_ref)
        mu = self.memberships(x)
        local = (e @ self.K_stack).reshape(e.shape[:-1] + (self.ops.size, 4))
        return hover_input(x, self.p, self.cfg.min_cos) - np.einsum("...m,...mk->...k", mu, local)
