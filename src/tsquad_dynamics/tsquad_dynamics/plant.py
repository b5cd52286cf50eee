"""The plant of one vehicle in the node graph: a command held over an interval (ZOH), RK4.

``HeldInputPlant`` is what ``dynamics_node`` integrates between ticks and what the offline
simulation of the graph (``tsquad_bringup.graph.metrics.simulate_graph``) integrates too, so
graph and offline advance the same equations the same way. No ROS import.
"""
from __future__ import annotations

import numpy as np

from . import compiled, model
from .integrate import rk4_step
from .params import QuadParams

__all__ = ["PLANTS", "MODEL_PLANTS", "HeldInputPlant", "make_plant"]

#: every plant, chosen by name (``make_plant``): eq. 3.2, the T-S model, and the rigid body on MuJoCo
PLANTS = ("nonlinear", "ts", "mujoco")
#: the plants that are the project's own equations (``HeldInputPlant``); ``tsquad compare`` flies these
MODEL_PLANTS = ("nonlinear", "ts")


class HeldInputPlant:
    """One vehicle's plant, advanced with a command held over the interval (ZOH).

    Parameters
    ----------
    p : vehicle parameters (Table 3.4, docs/readings.md §model).
    plant : ``"nonlinear"`` (eq. 3.2 with rotor saturation) or ``"ts"`` (the T-S model
        eq. 3.13 with its affine terms, of the operating-point set ``ops``).
    ops : operating-point set of the ``ts`` plant (``original``, ``uniform`` or a path).
    backend : ``auto`` | ``numba`` | ``numpy`` (``compiled.choose_backend``).
    ground : the ground constraint after every step (``model.ground_contact``: no sinking below z = 0,
        rates zeroed on contact); off by default (the air-start flights never reach z = 0).

    ``set_command(u)`` applies the actuator saturation once (``model.saturate``; u (4,),
    N and N·m/l); ``advance(x, dt, n)`` takes ``n`` RK4 steps of ``dt`` s from x (12,).

    ``HeldInputPlant(p, "mujoco")`` returns ``make_plant(p, "mujoco")`` — a ``mujoco_plant.MujocoPlant``
    with the default landing gear, the same contract — so whatever builds a plant by name (``dynamics_node``,
    the graph's offline twin) flies MuJoCo too; new code calls ``make_plant``.
    """

    def __new__(cls, p: QuadParams, plant: str = "nonlinear", *args, **kwargs):
        if plant == "mujoco":
            return make_plant(p, "mujoco")
        return super().__new__(cls)

    def __init__(self, p: QuadParams, plant: str = "nonlinear", ops: str = "original", backend: str = "auto",
                 ground: bool = False):
        if plant not in MODEL_PLANTS:
            raise ValueError(f"plant must be one of {MODEL_PLANTS}, got {plant!r} (make_plant builds the others)")
        self.p = p
        self.plant = plant
        self.ts = None
        if plant == "ts":
            from .linearize import ts_model
            from .operating_points import load_operating_points
            self.ts = ts_model(load_operating_points(ops), p)
        self.backend = compiled.choose_backend(backend, plant)
        self.ground = bool(ground)
        self.pp = compiled.pack_params(p, self.ground)
        self.u_applied = np.zeros(4)
        self.omega_r = 0.0
        self.set_command(model.hover_input(np.zeros(12), p))
        self._warm = None           # threading.Event while the compiled plant loads in the background

    def warm_in_background(self):
        """Load the compiled plant (numba's cache: ~0.3–1.5 s, most of a node's start-up) on a daemon
        thread; until it is loaded ``advance`` takes the numpy path (the same RK4 of eq. 3.2, equal to
        1e-12: ``test_held_plant_matches_core_rk4``). Returns the Event set once loaded (None: nothing
        to load, the numpy backend)."""
        if self.backend != "numba":
            return None
        import threading
        self._warm = threading.Event()

        def load():
            try:
                out = np.empty(12)
                compiled.held_rk4(np.zeros(12), self.u_applied.copy(), self.omega_r, compiled.NO_FORCE, 1e-3, 1,
                                  self.pp, out)
            except Exception:       # noqa: BLE001 - numba that does not load: the numpy path for good
                self.backend = "numpy"
            finally:
                self._warm.set()

        threading.Thread(target=load, name="plant-jit-load", daemon=True).start()
        return self._warm

    def wait_warm(self, timeout: float) -> bool:
        """Block until the compiled plant has loaded (at most ``timeout`` s); True if nothing is
        loading any more. A lock-step plant calls it before its first step (see ``dynamics_node``)."""
        return self._warm is None or self._warm.wait(timeout)

    @property
    def active_backend(self) -> str:
        """The backend ``advance`` takes now (``numpy`` while the compiled plant is still loading)."""
        if self.backend == "numba" and self._warm is not None and not self._warm.is_set():
            return "numpy"
        return self.backend

    def set_command(self, u) -> None:
        ua, om = model.saturate_one(np.reshape(u, 4).tolist(), self.p)
        self.u_applied = np.array(ua)
        self.omega_r = om

    def set_applied(self, u_applied, omega_r: float) -> None:
        """Set the input the rotors make directly (an actuator model upstream already clipped it)."""
        self.u_applied = np.ascontiguousarray(np.reshape(u_applied, 4), dtype=float)
        self.omega_r = float(omega_r)

    def advance(self, x: np.ndarray, dt: float, n: int, force: np.ndarray | None = None) -> np.ndarray:
        """State (12,) after ``n`` RK4 steps of ``dt`` s with the held command.

        ``force``: optional world-frame force (3,), N, held over the interval too — e.g. the
        wind drag ``tsquad_dynamics.wind.drag_force(K_w, v_wind)`` with this plant built on
        ``wind.with_drag(p, K_w)``, so that the total drag is −K_w ⊙ (v − v_w). None (the
        default) is exactly the windless plant.
        """
        x = np.ascontiguousarray(x, dtype=float)
        if n <= 0:
            return x.copy()
        if force is not None:
            force = np.ascontiguousarray(np.reshape(force, 3), dtype=float)
        if self.active_backend == "numba":
            out = np.empty(12)
            compiled.held_rk4(x, self.u_applied, self.omega_r, compiled.NO_FORCE if force is None else force,
                              float(dt), int(n), self.pp, out)
            return out
        if self.plant == "ts":
            if force is None:
                fun = lambda s: self.ts.f(s[None, :], self.u_applied[None, :])[0]  # noqa: E731
            else:
                def fun(s):
                    xd = self.ts.f(s[None, :], self.u_applied[None, :])[0]
                    xd[[7, 9, 11]] += force / self.p.m
                    return xd
        else:
            fun = lambda s: model.derivatives(s, self.u_applied, self.omega_r, self.p, force)  # noqa: E731
        for _ in range(int(n)):
            x = rk4_step(fun, x, dt)
            if self.ground:
                model.ground_contact(x)
        return x



def make_plant(p: QuadParams, plant: str = "nonlinear", ops: str = "original", backend: str = "auto",
               vehicle=None, dt: float = 1e-3, ground: bool = False):
    """The plant named ``plant`` for one vehicle of parameters ``p``, with ``HeldInputPlant``'s contract.

    ``nonlinear`` / ``ts``: ``HeldInputPlant(p, plant, ops, backend, ground)``; ``mujoco`` (always on its
    ground, MuJoCo's contact):
    ``mujoco_plant.MujocoPlant(p, vehicle, dt)`` (``vehicle``: a ``vehicles.Vehicle`` for the landing gear,
    None for the default gear; ``dt`` the physics step, changed by ``advance`` if it is given another).
    """
    if plant == "mujoco":
        from .mujoco_plant import MujocoPlant
        return MujocoPlant(p, vehicle, dt)
    if plant not in PLANTS:
        raise ValueError(f"plant must be one of {PLANTS}, got {plant!r}")
    return HeldInputPlant(p, plant, ops, backend, ground)
