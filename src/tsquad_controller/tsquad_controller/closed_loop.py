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
from tsquad_dynamics.model import ground_contact, rotor_speeds_sq, saturate
from tsquad_dynamics.params import QuadParams
from tsquad_dynamics.plant import PLANTS  # noqa: F401 (re-exported)

from . import kernel
from .pdc import PDCController

__all__ = ["ClosedLoop", "make_closed_loop"]


class ClosedLoop:
    """Controller + plant for N vehicles with the input held over each step (ZOH).

    Parameters
    ----------
    controller : the PDC–LQR controller (its ``ts`` model is the ``"ts"`` plant).
    plant : ``"nonlinear"`` (eq. 3.2 with saturation), ``"ts"`` (eq. 3.13 with d_i, the same
        saturation applied to its input) or ``"mujoco"`` (the rigid body on MuJoCo,
        ``tsquad_dynamics.mujoco_plant.MujocoFleet``: the saturated rotor speeds held over the step).
    plant_params : parameters of the simulated vehicle, if they differ from those
        the controller was designed for (parameter uncertainty).
    backend : ``"auto"`` (numba when available and the plant is nonlinear), ``"numba"``
        or ``"numpy"``.
    ground : the ground constraint of the nonlinear and T-S plants (``model.ground_contact``); the
        MuJoCo plant always has its ground. ``vehicle``: the MuJoCo plant's ``Vehicle`` (landing gear).
    """

    def __init__(self, controller: PDCController, plant: str = "nonlinear",
                 plant_params: QuadParams | None = None, backend: str = "auto", ground: bool = False,
                 vehicle=None):
        if plant not in PLANTS:
            raise ValueError(f"plant must be one of {PLANTS}, got {plant!r}")
        self.controller = controller
        self.plant = plant
        self.p = plant_params or controller.p
        requested_numpy = backend == "numpy"
        if not isinstance(controller, PDCController):
            # a baseline without a compiled ClosedLoop path (the PID): numpy, stated plainly
            if backend == "numba":
                raise ValueError(f"backend 'numba' flies PDCController only, not {type(controller).__name__} "
                                 "(use backend='numpy' or tsquad_controller.sweep_kernel)")
            backend = "numpy"
        self.backend = backend = choose_backend(backend, plant)
        self.ground = bool(ground)
        self.vehicle = vehicle
        #: the MuJoCo plant's control path: ``numba`` (``mujoco_kernel``, when installed) or ``numpy``
        self.backend_mujoco = "numpy" if requested_numpy else "auto"
        #: the MuJoCo fleet (built at the first step, for that many vehicles) and the state it returned last
        self.fleet = None
        self._last = None
        #: the compiled kernel's constants (``kernel.pack``), None on the numpy path
        self.consts = None
        #: the law with integral action (``pdc_integral``): its (ic, Kq) of ``kernel.pack_integral``
        self.integral = None
        if backend == "numba":
            c = controller
            self.consts = kernel.pack(self.p, c.p, c.K, c.ops.centres, c.ops.sigmas, c.cfg.min_cos,
                                        c.cfg.heading_frame, self.ground)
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
             disturbance: np.ndarray | None = None, out: np.ndarray | None = None,
             idle: np.ndarray | None = None) -> np.ndarray:
        """Advance states ``x`` (N, 12) by ``dt`` s towards references ``x_ref`` (N, 12).

        ``disturbance``: optional (N, 3) world-frame force, N, held over the step. ``idle``: optional (N,)
        bool, vehicles whose motors idle (no thrust: landed), numpy and MuJoCo paths.
        Returns the new (N, 12) state (written into ``out`` if given).
        """
        if self.plant == "mujoco":
            new = self._step_mujoco(np.asarray(x, dtype=float), x_ref, dt, disturbance, idle)
            if out is not None:
                out[...] = new
                return out
            return new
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
        if idle is not None:
            u[np.asarray(idle, dtype=bool)] = 0.0
        new = rk4_step(lambda s: self.plant_f(s, u, disturbance), np.asarray(x, dtype=float), dt)
        if self.ground:
            ground_contact(new)
        if out is not None:
            out[...] = new
            return out
        return new


    def _control(self, x: np.ndarray, x_ref: np.ndarray) -> np.ndarray:
        """u (N, 4) of the controller: the compiled one-vehicle law for one PDC vehicle, else ``control``."""
        if x.ndim == 2 and x.shape[0] == 1 and isinstance(self.controller, PDCController):
            return self.controller.control_one(x[0], np.reshape(x_ref, (1, 12))[0])[None, :]
        return self.controller.control(x, np.broadcast_to(x_ref, x.shape))

    def mujoco_fleet(self, n: int, dt: float):
        """The MuJoCo fleet (``MujocoFleet``) of ``n`` vehicles at the physics step ``dt`` s, built the first
        time (and again for another ``n``)."""
        from tsquad_dynamics.mujoco_plant import MujocoFleet, vehicle_of

        if self.fleet is None or self.fleet.n != n:
            self.fleet = MujocoFleet(vehicle_of(self.p, self.vehicle), n, dt)
            self._last = None
        if abs(self.fleet.model.opt.timestep - dt) > 1e-15:
            self.fleet.model.opt.timestep = float(dt)
        return self.fleet

    def mujoco_constants(self):
        """``kernel.pack`` of the compiled MuJoCo control step (``mujoco_kernel``), or None where the
        numpy path flies (no numba, a baseline controller, ``pdc_i``, or ``backend="numpy"`` asked)."""
        if getattr(self, "_mj_consts", None) is None:
            from . import mujoco_kernel
            c = self.controller
            # eq. 4.5 only: pdc_i (integral states) flies MuJoCo on its numpy law
            ok = mujoco_kernel.AVAILABLE and isinstance(c, PDCController) and getattr(c, "K_int", None) is None \
                and self.backend_mujoco != "numpy"
            self._mj_consts = kernel.pack(self.p, c.p, c.K, c.ops.centres, c.ops.sigmas, c.cfg.min_cos,
                                          c.cfg.heading_frame) if ok else False
        return self._mj_consts or None

    def _step_mujoco(self, x, x_ref, dt, disturbance, idle) -> np.ndarray:
        """One step on MuJoCo: eq. 4.5, the rotor speeds of ``saturate`` (clipped) held over ``dt``."""
        one = x.ndim == 1
        xb = x[None, :] if one else x
        fleet = self.mujoco_fleet(xb.shape[0], dt)
        if self._last is None or not np.array_equal(xb, self._last):
            fleet.set_state(xb)
        if self.mujoco_constants() is not None:
            self._last = self._step_mujoco_compiled(x_ref, disturbance, idle)
            return self._last[0] if one else self._last.copy()
        u = self._control(xb, x_ref)
        if idle is not None:
            u[np.asarray(idle, dtype=bool)] = 0.0
        u_applied, omega_r = saturate(u, self.p)
        w2 = np.clip(rotor_speeds_sq(u_applied, self.p), 0.0, self.p.omega_max ** 2)
        fleet.set_rotors(w2, omega_r)
        fleet.step(1, disturbance)
        self._last = fleet.state()
        return self._last[0] if one else self._last.copy()

    def _step_mujoco_compiled(self, x_ref, disturbance, idle) -> np.ndarray:
        from . import mujoco_kernel
        fl = self.fleet
        n = fl.n
        if getattr(self, "_mj_work", None) is None or self._mj_work[0].shape[0] != n:
            self._mj_work = (np.empty((n, 12)), np.zeros(n, dtype=np.bool_))
        xnow, idl = self._mj_work
        ref = x_ref if (isinstance(x_ref, np.ndarray) and x_ref.shape == (n, 12) and x_ref.dtype == float
                        and x_ref.flags.c_contiguous) else np.ascontiguousarray(np.broadcast_to(x_ref, (n, 12)),
                                                                                 dtype=float)
        if idle is not None:
            idl = np.ascontiguousarray(idle, dtype=np.bool_)
        force = kernel.ZERO_FORCE if disturbance is None else np.ascontiguousarray(
            np.broadcast_to(disturbance, (n, 3)), dtype=float)
        mujoco_kernel.control_step(fl.qpos, fl.qvel, fl.yaw, xnow, ref, idl, *self.mujoco_constants(), fl.kft,
                                   fl.kfa, fl.jr, force, disturbance is not None, fl.ctrl, fl.omega_r, fl.qfrc)
        fl.mj_step()
        return fl.state()


def make_closed_loop(ops: str = "original", plant: str = "nonlinear", quad: str = "quadrotor",
                     controller: str = "controller", backend: str = "auto",
                     plant_params: QuadParams | None = None, kind: str = "pdc", vehicle: str | None = None,
                     ground: bool = False) -> ClosedLoop:
    """Build the closed loop from config files (names in ``config/`` or paths).

    ``ops``: ``original`` | ``uniform`` | path to an operating-point file.
    ``kind``: the controller, ``pdc`` (eq. 4.5), ``pdc_i`` (with integral action, ``pdc_integral``),
    ``lqr_hover`` or ``pid`` (``tsquad_controller.baselines``; ``ops`` is then unused by the baselines).
    ``vehicle``: a vehicle name or file (``tsquad_dynamics.vehicles``; None: ``quad``, the thesis
    vehicle); its parameters are flown and designed for, with R scaled to it (``vehicle_gains``).
    ``ground``: the ground constraint of the nonlinear and T-S plants.
    """
    from tsquad_dynamics.operating_points import load_operating_points
    from tsquad_dynamics.params import load_quad_params

    from .pdc import load_controller_config

    cfg = load_controller_config(controller)
    veh = None
    if vehicle is None:
        p = load_quad_params(quad)
    else:
        from tsquad_dynamics.vehicles import load_vehicle

        from .vehicle_gains import scaled_config
        veh = load_vehicle(vehicle)
        p = veh.p
        cfg = scaled_config(cfg, p)
    if kind != "pdc":
        from .baselines import make_controller
        ctrl = make_controller(kind, p, load_operating_points(ops), cfg)
    else:
        ctrl = PDCController(p, load_operating_points(ops), cfg)
    return ClosedLoop(ctrl, plant=plant, plant_params=plant_params, backend=backend, ground=ground, vehicle=veh)
