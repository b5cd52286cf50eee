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
from tsquad_msgs_py.param_spec import ParamSpec, read_field
from tsquad_msgs_py.params import ParameterType
from tsquad_msgs_py.params_file import ConfigError, Fields, load_fields

from .integral_config import IntegralConfig, integral_config_from_fields
from .lqr import closed_loop_max_real_eig, lqr_gains

__all__ = [
    "CONTROLLER_PARAMS", "DEFAULT_Q_DIAG", "DEFAULT_R_DIAG", "ControllerConfig", "controller_config_from_fields",
    "load_controller_config", "tracking_error", "PDCController"
]


#: ``controller.*`` (config/controller.yaml), listed once: the offline reader
#: (``controller_config_from_fields``) and controller_node's declaration both read them. Q and R may
#: change in flight (controller_node designs the new gains after the set). Their defaults are the
#: project's LQR weights (the thesis gives none; docs/readings.md "Q and R"), the values
#: config/controller.yaml carries.
CONTROLLER_PARAMS = (
    ParamSpec("controller.Q_diag", [10.0, 0.5, 10.0, 0.5, 50.0, 1.0, 6.0, 5.0, 6.0, 5.0, 6.0, 5.0],
              "LQR state weights Q, the diagonal in state order (φ, φ̇, θ, θ̇, ψ, ψ̇, x, ẋ, y, ẏ, z, ż); "
              "zero on x, y, z or ψ gives no stabilising gain", range=(0.0, 1e9), length=12, dynamic=True),
    ParamSpec("controller.R_diag", [1.0, 2.0, 2.0, 1000.0], "LQR input weights R, the diagonal (u1, u2, u3 in N, "
              "u4 in N m)", range=(1e-9, 1e9), length=4, dynamic=True),
    ParamSpec("controller.min_cos_tilt", 0.2, "lower bound of cos φ cos θ in the thrust feed-forward",
              range=(1e-3, 1.0)),
    ParamSpec("controller.rate_hz", 1000.0, "control rate of the offline simulator (controller_node controls at "
              "the odometry rate)", unit="Hz", range=(1.0, 1e5)),
    ParamSpec("controller.heading_frame", False, "rotate the horizontal errors into each local model's yaw "
              "(beyond eq. 4.5: stable at any heading); false: eq. 4.5 as printed"),
)
_DEFAULT = {s.name: s.default for s in CONTROLLER_PARAMS}
DEFAULT_Q_DIAG = tuple(_DEFAULT["controller.Q_diag"])
DEFAULT_R_DIAG = tuple(_DEFAULT["controller.R_diag"])


@dataclass(frozen=True)
class ControllerConfig:
    """LQR weights and law settings from ``config/controller.yaml``.

    Parameters
    ----------
    Q : ndarray, shape (12,)
        Diagonal of the state weight, in state order (φ, φ̇, θ, θ̇, ψ, ψ̇, x, ẋ, y, ẏ, z, ż), per
        squared state unit (docs/readings.md §4).
    R : ndarray, shape (4,)
        Diagonal of the input weight (u1 … u4), per N².
    min_cos : float
        Lower bound of cos φ cos θ in the feed-forward u_ff, dimensionless.
    rate_hz : float
        Control rate of controller_node and the offline simulator, Hz.
    heading_frame : bool
        If True each K_i gets the horizontal position and velocity errors rotated by ψ_i − ψ (its
        model's design yaw minus the vehicle's), an extension beyond the thesis that keeps the loop
        stable at any heading; False is eq. 4.5 as printed.
    integral : IntegralConfig
        The settings of the law with integral action, ``pdc_i`` (``integral_config``).
    source : str
        The file it was read from (for error messages).
    """

    Q: np.ndarray = field(default_factory=lambda: np.asarray(DEFAULT_Q_DIAG))
    R: np.ndarray = field(default_factory=lambda: np.asarray(DEFAULT_R_DIAG))
    min_cos: float = _DEFAULT["controller.min_cos_tilt"]
    rate_hz: float = _DEFAULT["controller.rate_hz"]
    heading_frame: bool = _DEFAULT["controller.heading_frame"]
    source: str = "<controller config>"
    integral: IntegralConfig = field(default_factory=IntegralConfig)


def controller_config_from_fields(f: Fields) -> ControllerConfig:
    """The ``controller.*`` fields of a parsed config file as a :class:`ControllerConfig`.

    Parameters
    ----------
    f : Fields
        The parsed file (``params_file.load_fields``); its bad values raise ``ConfigError``.

    Returns
    -------
    ControllerConfig
        ``source`` is the file's path.
    """
    q, r, min_cos, rate, heading = (read_field(f, s, required=s.type == ParameterType.DOUBLE_ARRAY)
                                    for s in CONTROLLER_PARAMS)
    return ControllerConfig(Q=q, R=r, min_cos=min_cos, rate_hz=rate, heading_frame=heading, source=f.path,
                            integral=integral_config_from_fields(f))


def load_controller_config(path: str | os.PathLike = "controller") -> ControllerConfig:
    """Read ``config/controller.yaml`` (or another file of that layout).

    Parameters
    ----------
    path : str or os.PathLike
        A name under ``config/`` or a file path.

    Returns
    -------
    ControllerConfig
        The weights and settings.

    Raises
    ------
    ConfigError
        Naming the file and field, for a bad or unknown value.
    """
    f = load_fields(path)
    cfg = controller_config_from_fields(f)
    f.finish()
    return cfg


def tracking_error(x: np.ndarray, x_ref: np.ndarray) -> np.ndarray:
    """The error x − x_ref with its yaw component wrapped to (−π, π] (eq. 4.5).

    Parameters
    ----------
    x : array_like, shape (N, 12)
        States, rad, rad/s, m, m/s (eq. 3.5).
    x_ref : array_like, shape (N, 12)
        References, same units.

    Returns
    -------
    ndarray, shape (N, 12)
        The error, same units.
    """
    e = np.asarray(x, dtype=float) - x_ref
    e[..., PSI] = wrap_angle(e[..., PSI])
    return e


class PDCController:
    """PDC–LQR controller of one operating-point set (eq. 4.5), batched over vehicles.

    u = u_ff(x) − Σ_i μ_i(ξ) K_i (x − x_ref): the gains are designed on the T-S model of ``ops``
    (``linearize.ts_model``, ``lqr.lqr_gains``); ``ts`` is that model and ``K`` (M, 4, 12) the gains.

    Parameters
    ----------
    p : QuadParams
        Quadrotor parameters (the design model's).
    ops : OperatingPoints
        The operating points and their memberships.
    cfg : ControllerConfig
        Q, R and the law's settings.

    Raises
    ------
    ConfigError
        Naming ``controller.Q_diag`` when no stabilising gain exists for these Q, R.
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
        """Build the compiled one-vehicle step (``kernel.OneVehiclePDC``).

        Imports numba and loads the cached kernel (~0.4 s the first time in a process, µs after).
        ``controller_node`` calls it in a thread after its start-up (so the node is ready before numba
        is imported); ``control_one`` flies the numpy path until it is done.

        Returns
        -------
        bool
            True when the compiled step is in use; False without numba, or while another thread builds it.
        """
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
        """Block until a ``compile_step`` under way has finished.

        A lock-step node calls it before its first answer, so which ticks fly numpy does not depend on
        how fast the machine loaded numba (the clock waits).

        Parameters
        ----------
        timeout : float
            At most this long, s.

        Returns
        -------
        bool
            True if no build is pending any more.
        """
        return self._fast is None or self._fast_done.wait(timeout)

    def compile_finished(self) -> bool:
        """Whether a ``compile_step`` has finished, either way.

        Returns
        -------
        bool
            False before one started.
        """
        return self._fast_done.is_set()

    def control_one(self, x: np.ndarray, x_ref: np.ndarray) -> np.ndarray:
        """The input for one vehicle (eq. 4.5), as :meth:`control` on (1, 12) arrays (equal to 1e-12).

        Compiled (``kernel.OneVehiclePDC``) once built, else the numpy path. The first call builds it
        unless another thread is building it already (then it flies numpy meanwhile).

        Parameters
        ----------
        x : array_like, shape (12,)
            State, rad, rad/s, m, m/s (eq. 3.5).
        x_ref : array_like, shape (12,)
            Reference, same units.

        Returns
        -------
        ndarray, shape (4,)
            Commanded input: thrust in N, roll, pitch and yaw inputs in N.
        """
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
        """Memberships μ at states ``x`` (eq. 3.14-3.17), with the operating points' centres and dispersions.

        Parameters
        ----------
        x : array_like, shape (N, 12)
            States (eq. 3.5).

        Returns
        -------
        ndarray, shape (N, M)
            μ, each row summing to 1.
        """
        return memberships(decision_variables(x), self.ops.centres, self.ops.sigmas)

    def _heading_correction(self, x: np.ndarray, e: np.ndarray) -> np.ndarray:
        """R(ψ_i − ψ) e − e on (x, ẋ, y, ẏ) for every model: (N, M, 4)."""
        delta = self.ops.centres[:, 2] - x[..., PSI, None]          # (N, M)
        c, s = np.cos(delta), np.sin(delta)
        ex, evx, ey, evy = (e[..., k, None] for k in (X, DX, Y, DY))
        return np.stack([c * ex - s * ey - ex, c * evx - s * evy - evx,
                         s * ex + c * ey - ey, s * evx + c * evy - evy], axis=-1)

    def control(self, x: np.ndarray, x_ref: np.ndarray) -> np.ndarray:
        """Commanded inputs u = u_ff(x) − Σ_i μ_i(ξ) K_i (x − x_ref) (eq. 4.5, docs/readings.md §4).

        Parameters
        ----------
        x : array_like, shape (N, 12)
            States, rad, rad/s, m, m/s (eq. 3.5).
        x_ref : array_like, shape (N, 12)
            References, same units (yaw error wrapped, :func:`tracking_error`).

        Returns
        -------
        ndarray, shape (N, 4)
            Commanded inputs: thrust in N, roll, pitch and yaw inputs in N (saturation is the plant's).
        """
        x = np.asarray(x, dtype=float)
        e = tracking_error(x, x_ref)
        mu = self.memberships(x)
        local = (e @ self.K_stack).reshape(e.shape[:-1] + (self.ops.size, 4))
        if self.cfg.heading_frame:
            local += np.einsum("...mj,mkj->...mk", self._heading_correction(x, e), self._K_horizontal)
        return hover_input(x, self.p, self.cfg.min_cos) - np.einsum("...m,...mk->...k", mu, local)
