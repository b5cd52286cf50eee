"""One closed-loop step of a fleet: PDC–LQR control (eq. 4.5) then RK4 of the plant.

``ClosedLoop.step`` is what the offline simulator, the experiments, the nodes and
the benchmark call. Two implementations give the same numbers:

- ``numpy``: the reference, written with the functions of ``tsquad_dynamics.model``
  and ``tsquad_controller.pdc``; batched over vehicles.
- ``numba``: the same equations fused into one compiled loop over vehicles (no
  temporaries, no Python overhead per step), used when numba is installed. It is
  what makes one vehicle at 50 k steps/s and 1000 vehicles at 3 M vehicle-steps/s
  possible; ``tests/core/test_controller.py`` checks it against the numpy path.
"""
from __future__ import annotations

import numpy as np

from tsquad_dynamics.compiled import choose_backend
from tsquad_dynamics.integrate import rk4_step
from tsquad_dynamics.model import f as nonlinear_f
from tsquad_dynamics.model import saturate
from tsquad_dynamics.params import QuadParams
from tsquad_dynamics.plant import PLANTS  # noqa: F401 (re-exported)

from . import kernel
from .pdc import PDCController


class ClosedLoop:
    """Controller + plant for N vehicles with the input held over each step (ZOH).

    Parameters
    ----------
    controller : the PDC–LQR controller (its ``ts`` model is the ``"ts"`` plant).
    plant : ``"nonlinear"`` (eq. 3.2 with saturation) or ``"ts"`` (eq. 3.13 with d_i,
        the same saturation applied to its input).
    plant_params : parameters of the simulated vehicle, if they differ from those
        the controller was designed for (parameter uncertainty).
    backend : ``"auto"`` (numba when available and the plant is nonlinear), ``"numba"``
        or ``"numpy"``.
    """

    def __init__(self, controller: PDCController, plant: str = "nonlinear",
                 plant_params: QuadParams | None = None, backend: str = "auto"):
        if plant not in PLANTS:
            raise ValueError(f"plant must be one of {PLANTS}, got {plant!r}")
        self.controller = controller
        self.plant = plant
        self.p = plant_params or controller.p
        if not isinstance(controller, PDCController):
            # a baseline without a compiled ClosedLoop path (the PID): numpy, stated plainly
            if backend == "numba":
                raise ValueError(f"backend 'numba' flies PDCController only, not {type(controller).__name__} "
                                 "(use backend='numpy' or tsquad_controller.sweep_kernel)")
            backend = "numpy"
        self.backend = backend = choose_backend(backend, plant)
        #: the compiled kernel's constants (``kernel.pack``), None on the numpy path
        self.consts = None
        #: the law with integral action (``pdc_integral``): its (ic, Kq) of ``kernel.pack_integral``
        self.integral = None
        if backend == "numba":
            c = controller
            self.consts = kernel.pack(self.p, c.p, c.K, c.ops.centres, c.ops.sigmas, c.cfg.min_cos,
                                        c.cfg.heading_frame)
            if getattr(c, "K_int", None) is not None:
                self.integral = kernel.pack_integral(c)

    def fleet_consts(self, n: int) -> tuple:
        """The compiled fleet loops' constants for n vehicles: ``consts`` + (ic, Kq, integral states
        (n, 8)) — the controller's own states with integral action (advanced in place, shared with
        its numpy path), ``kernel.NO_INTEGRAL`` for eq. 4.5."""
        if self.integral is None:
            return self.consts + kernel.NO_INTEGRAL
        return self.consts + self.integral + (self.controller._states(n),)

    def plant_f(self, x: np.ndarray, u: np.ndarray, disturbance: np.ndarray | None = None) -> np.ndarray:
        """ẋ of the simulated plant for commanded input ``u`` (N, 4)."""
        if self.plant == "nonlinear":
            return nonlinear_f(x, u, self.p, disturbance)
        u_applied, _ = saturate(u, self.p)
        xdot = self.controller.ts.f(x, u_applied)
        if disturbance is not None:
            xdot[..., [7, 9, 11]] += disturbance / self.p.m
        return xdot

    def step(self, x: np.ndarray, x_ref: np.ndarray, dt: float,
             disturbance: np.ndarray | None = None, out: np.ndarray | None = None) -> np.ndarray:
        """Advance states ``x`` (N, 12) by ``dt`` s towards references ``x_ref`` (N, 12).

        ``disturbance``: optional (N, 3) world-frame force, N, held over the step.
        Returns the new (N, 12) state (written into ``out`` if given).
        """
        if self.backend == "numba":
            x = np.asarray(x, dtype=float)
            if x.ndim == 1:     # one vehicle as (12,): same contract as the numpy path
                new = self.step(x[None], np.reshape(x_ref, (1, 12)), dt,
                                None if disturbance is None else np.reshape(disturbance, (1, 3)))[0]
                if out is not None:
                    out[...] = new
                    return out
                return new
            if out is None:
                out = np.empty_like(x)
            integral = None if self.integral is None else self.integral + (self.controller._states(x.shape[0]),)
            kernel.step(x, x_ref, dt, disturbance, self.consts, out, integral)
            return out
        u = self.controller.control(x, x_ref)
        new = rk4_step(lambda s: self.plant_f(s, u, disturbance), np.asarray(x, dtype=float), dt)
        if out is not None:
            out[...] = new
            return out
        return new


def make_closed_loop(ops: str = "original", plant: str = "nonlinear", quad: str = "quadrotor",
                     controller: str = "controller", backend: str = "auto",
                     plant_params: QuadParams | None = None, kind: str = "pdc") -> ClosedLoop:
    """Build the closed loop from config files (names in ``config/`` or paths).

    ``ops``: ``original`` | ``uniform`` | path to an operating-point file.
    ``kind``: the controller, ``pdc`` (eq. 4.5), ``pdc_i`` (with integral action, ``pdc_integral``),
    ``lqr_hover`` or ``pid`` (``tsquad_controller.baselines``; ``ops`` is then unused by the baselines).
    """
    from tsquad_dynamics.operating_points import load_operating_points
    from tsquad_dynamics.params import load_quad_params

    from .pdc import load_controller_config

    p = load_quad_params(quad)
    if kind != "pdc":
        from .baselines import make_controller
        ctrl = make_controller(kind, p, load_operating_points(ops), load_controller_config(controller))
        return ClosedLoop(ctrl, plant=plant, plant_params=plant_params, backend=backend)
    ctrl = PDCController(p, load_operating_points(ops), load_controller_config(controller))
    return ClosedLoop(ctrl, plant=plant, plant_params=plant_params, backend=backend)
