"""PDC state feedback with LQR local gains (thesis eq. 4.5, docs/readings.md §4).

u = u_ff(x) − Σ_i μ_i(ξ) K_i (x − x_ref), with u_ff the tilt-compensated hover
thrust and the yaw error wrapped to (−π, π].
"""
from __future__ import annotations

import os
import threading
from dataclasses import dataclass, field

import numpy as np

from tsquad_dynamics.linearize import ts_model
from tsquad_dynamics.model import DX, DY, PSI, X, Y, hover_input, wrap_angle  # noqa: F401 (re-exported)
from tsquad_dynamics.operating_points import OperatingPoints
from tsquad_dynamics.params import QuadParams
from tsquad_dynamics.ts_model import TSModel, decision_variables, memberships
from tsquad_msgs_py.params_file import ConfigError, Fields, load_fields

from .integral_config import IntegralConfig, integral_config_from_fields
from .lqr import closed_loop_max_real_eig, lqr_gains

#: The project's LQR weights (the thesis gives none; docs/readings.md "Q and R"), in state
#: order (φ, φ̇, θ, θ̇, ψ, ψ̇, x, ẋ, y, ẏ, z, ż) and input order (u1..u4). config/controller.yaml
#: carries the same values; these are the defaults of a node started without that file.
DEFAULT_Q_DIAG = (10.0, 0.5, 10.0, 0.5, 50.0, 1.0, 6.0, 5.0, 6.0, 5.0, 6.0, 5.0)
DEFAULT_R_DIAG = (1.0, 2.0, 2.0, 1000.0)


@dataclass(frozen=True)
class ControllerConfig:
    """LQR weights and law settings from ``config/controller.yaml``.

    Q : (12,) state weights, R : (4,) input weights, min_cos : bound of cos φ cos θ in
    u_ff, rate_hz : control rate of controller_node and the offline simulator.
    heading_frame : if True, each K_i gets the horizontal position and velocity errors
    rotated by ψ_i − ψ (its model's design yaw minus the vehicle's), an extension beyond
    the thesis that keeps the loop stable at any heading; False is eq. 4.5 as printed.
    integral : the settings of the law with integral action, ``pdc_i`` (``integral_config``).
    source : the file it was read from (for error messages).
    """

    Q: np.ndarray = field(default_factory=lambda: np.asarray(DEFAULT_Q_DIAG))
    R: np.ndarray = field(default_factory=lambda: np.asarray(DEFAULT_R_DIAG))
    min_cos: float = 0.2
    rate_hz: float = 1000.0
    heading_frame: bool = False
    source: str = "<controller config>"
    integral: IntegralConfig = field(default_factory=IntegralConfig)


def controller_config_from_fields(f: Fields) -> ControllerConfig:
    return ControllerConfig(
        Q=f.array("controller.Q_diag", (12,), nonnegative=True),
        R=f.array("controller.R_diag", (4,), positive=True),
        min_cos=f.float("controller.min_cos_tilt", 0.2, lo=1e-3, hi=1.0),
        rate_hz=f.float("controller.rate_hz", 1000.0, positive=True),
        heading_frame=f.bool("controller.heading_frame", False),
        source=f.path,
        integral=integral_config_from_fields(f),
    )


def load_controller_config(path: str | os.PathLike = "controller") -> ControllerConfig:
    """Read ``config/controller.yaml``; ``ConfigError`` names file and field on bad values."""
    f = load_fields(path)
    cfg = controller_config_from_fields(f)
    f.finish()
    return cfg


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
        self.K = self._design_gains()
        #: K_i's columns for (x, ẋ, y, ẏ), used by the heading-frame rotation
        self._K_horizontal = np.ascontiguousarray(self.K[:, :, [X, DX, Y, DY]])
        #: (12, M*4): e @ K_stack gives every local feedback at once
        self.K_stack = np.ascontiguousarray(self.K.reshape(-1, 12).T)
        #: the compiled one-vehicle step (``kernel.OneVehiclePDC``): None until built, False if
        #: numba is missing, "loading" while ``compile_step`` runs in another thread
        self._fast = None
        self._fast_lock = threading.Lock()
        self._fast_done = threading.Event()     # set once compile_step has finished (either way)

    def _design_gains(self) -> np.ndarray:
        """K (M, 4, 12): the local LQR gains of eq. 4.11 (``pdc_integral`` designs its own)."""
        try:
            return lqr_gains(self.ts.A, self.ts.B, np.diag(self.cfg.Q), np.diag(self.cfg.R))
        except (ValueError, np.linalg.LinAlgError) as exc:   # control raises subclasses of these
            raise ConfigError(self.cfg.source, "controller.Q_diag",
                              f"no stabilising LQR gain for the {self.ops.name} operating points with "
                              f"these Q, R ({exc})") from None

    def compile_step(self) -> bool:
        """Build the compiled one-vehicle step (imports numba and loads the cached kernel: ~0.4 s
        the first time in a process, µs after). True when it is in use, False without numba.
        ``controller_node`` calls it in a thread after its start-up (so the node is ready
        before numba is imported); ``control_one`` flies the numpy path until it is done."""
        with self._fast_lock:
            if self._fast is None:
                self._fast = "loading"
                mine = True
            else:
                mine = False
        if not mine:
            return bool(self._fast) and self._fast != "loading"
        try:
            from . import kernel
            fast = kernel.OneVehiclePDC(self) if kernel.AVAILABLE else False
            if fast:
                fast(np.zeros(12), np.zeros(12))          # the first call loads the compiled code
        except Exception:       # noqa: BLE001 - the numpy path is always there
            fast = False
        self._fast = fast
        self._fast_done.set()
        return bool(fast)

    def wait_compiled(self, timeout: float) -> bool:
        """Block until a ``compile_step`` under way has finished (at most ``timeout`` s); True if no
        build is pending any more. A lock-step node calls it before its first answer, so which
        ticks fly numpy does not depend on how fast the machine loaded numba (the clock waits)."""
        return self._fast is None or self._fast_done.wait(timeout)

    def compile_finished(self) -> bool:
        """True once a ``compile_step`` has finished, either way (False before one started)."""
        return self._fast_done.is_set()

    def control_one(self, x: np.ndarray, x_ref: np.ndarray) -> np.ndarray:
        """u (4,) for one state and reference (12,) — eq. 4.5, as ``control`` on (1, 12) arrays (equal to
        1e-12): compiled (``kernel.OneVehiclePDC``) once built, else the numpy path. The first call
        builds it unless another thread is building it already (then it flies numpy meanwhile)."""
        fast = self._fast
        if fast is None:
            self.compile_step()
            fast = self._fast
        if fast is False or fast == "loading":
            return self.control(np.asarray(x, dtype=float)[None, :], np.asarray(x_ref, dtype=float)[None, :])[0]
        return fast(x, x_ref)

    @property
    def closed_loop_max_real_eig(self) -> float:
        """max Re eig(A_i − B_i K_i) over the local models, 1/s."""
        return closed_loop_max_real_eig(self.ts.A, self.ts.B, self.K)

    def memberships(self, x: np.ndarray) -> np.ndarray:
        """μ (N, M) at states (N, 12)."""
        return memberships(decision_variables(x), self.ops.centres, self.ops.sigmas)

    def _heading_correction(self, x: np.ndarray, e: np.ndarray) -> np.ndarray:
        """R(ψ_i − ψ) e − e on (x, ẋ, y, ẏ) for every model: (N, M, 4)."""
        delta = self.ops.centres[:, 2] - x[..., PSI, None]          # (N, M)
        c, s = np.cos(delta), np.sin(delta)
        ex, evx, ey, evy = (e[..., k, None] for k in (X, DX, Y, DY))
        return np.stack([c * ex - s * ey - ex, c * evx - s * evy - evx,
                         s * ex + c * ey - ey, s * evx + c * evy - evy], axis=-1)

    def control(self, x: np.ndarray, x_ref: np.ndarray) -> np.ndarray:
        """Commanded input u (N, 4) for states and references (N, 12) — eq. 4.5."""
        x = np.asarray(x, dtype=float)
        e = tracking_error(x, x_ref)
        mu = self.memberships(x)
        local = (e @ self.K_stack).reshape(e.shape[:-1] + (self.ops.size, 4))
        if self.cfg.heading_frame:
            local += np.einsum("...mj,mkj->...mk", self._heading_correction(x, e), self._K_horizontal)
        return hover_input(x, self.p, self.cfg.min_cos) - np.einsum("...m,...mk->...k", mu, local)
