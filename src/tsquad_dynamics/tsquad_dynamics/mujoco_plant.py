"""The MuJoCo plant: N vehicles as rigid bodies in MuJoCo (``mjcf``), the input held over each physics step.

``MujocoFleet`` holds one MuJoCo model of N vehicles and advances it: per physics step it writes the
squared rotor speeds (the clipped allocation of eq. 3.3, ``model.saturate``'s) as the controls, applies
what the rigid body lacks as generalised forces (``passive_forces``: translational drag −Kft ⊙ v in the
world frame, rotational drag −Kfa ⊙ ω|ω| on the body rates, the rotors' gyroscopic torque
Jr Ω_r (−q, p, 0) and an external world force such as the wind's) and calls ``mj_step``. Ground
contact is MuJoCo's (the landing gear's feet on the plane). ``MujocoPlant`` is one vehicle with the
contract of ``plant.HeldInputPlant`` (``set_command``, ``set_applied``, ``advance``), so whatever flies
that plant flies this one.

MuJoCo is imported when a model is built (``build_model``), not before: a vehicle file with a bad
mass, inertia or rotor limit is refused by ``vehicles.load_vehicle`` first; a model MuJoCo refuses
raises ``ConfigError`` naming the generated MJCF (written to a file for the purpose) and MuJoCo's
message. No ROS import.
"""
from __future__ import annotations

import hashlib
import os
import tempfile
from pathlib import Path

import numpy as np

from tsquad_msgs_py.params_file import ConfigError

from . import model
from .mjcf import mjcf_text
from .mujoco_state import qpos_qvel_from_state, state_from_qpos
from .params import QuadParams
from .vehicles import Vehicle

__all__ = [
    "INTEGRATORS", "rejected_mjcf_path", "build_model", "passive_forces", "MujocoFleet", "vehicle_of",
    "MujocoPlant"
]

INTEGRATORS = ("RK4", "Euler", "implicitfast")
_NO_FORCE = np.zeros((1, 3))


def rejected_mjcf_path(text: str) -> Path:
    """Where a model MuJoCo refused is written: ``$TSQUAD_CACHE_DIR/mjcf`` (or the temp dir), by hash."""
    base = os.environ.get("TSQUAD_CACHE_DIR", "").strip()
    folder = Path(base) / "mjcf" if base and base.lower() != "off" else Path(tempfile.gettempdir()) / "tsquad-mjcf"
    return folder / (hashlib.sha256(text.encode()).hexdigest()[:16] + ".xml")


def build_model(v: Vehicle, n: int = 1, dt: float = 1e-3, integrator: str = "Euler"):
    """(MjModel, MjData) of ``n`` vehicles ``v`` at physics step ``dt`` s.

    Raises ``ConfigError`` when MuJoCo is not installed or refuses the generated MJCF (the message
    names the MJCF's file and quotes MuJoCo).
    """
    if integrator not in INTEGRATORS:
        raise ValueError(f"integrator must be one of {INTEGRATORS}, got {integrator!r}")
    text = mjcf_text(v, n, dt, integrator=integrator)
    try:
        import mujoco
    except ImportError as exc:
        raise ConfigError(v.path, None, f"the mujoco plant needs the mujoco package (pip install mujoco): {exc}") \
            from None
    try:
        m = mujoco.MjModel.from_xml_string(text)
    except ValueError as exc:
        path = rejected_mjcf_path(text)
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(text)
        except OSError:
            pass
        raise ConfigError(path, None, f"MuJoCo refused the model generated from {v.path}: "
                          f"{str(exc).strip()}") from None
    return m, mujoco.MjData(m)


def passive_forces(qvel: np.ndarray, omega_r: np.ndarray, kft: np.ndarray, kfa: np.ndarray, jr: float,
                   force: np.ndarray | None, out: np.ndarray) -> None:
    """Generalised forces (N, 6) into ``out`` from qvel (N, 6) and the residual rotor speeds Ω_r (N,).

    Rows: world force −Kft ⊙ v (+ ``force`` (N, 3), N) and body torque −Kfa ⊙ ω|ω| + Jr Ω_r (−q, p, 0)
    (the reaction of the rotors' angular momentum Jr Ω_r ẑ_b to the body's rotation; eq. 3.2's
    −Jr Ω_r θ̇ and +Jr Ω_r φ̇ in body rates).
    """
    w = qvel[:, 3:]
    out[:, :3] = -kft * qvel[:, :3]
    if force is not None:
        out[:, :3] += force
    out[:, 3:] = -kfa * w * np.abs(w)
    out[:, 3] -= jr * omega_r * w[:, 1]
    out[:, 4] += jr * omega_r * w[:, 0]


class MujocoFleet:
    """N vehicles in one MuJoCo model; the state convention of eq. 3.5 in and out.

    Parameters
    ----------
    v : the vehicle (every body is a copy); n : number of vehicles; dt : physics step, s;
    integrator : MuJoCo's: ``Euler`` (its default, semi-implicit), ``RK4`` or ``implicitfast``.
    """

    def __init__(self, v: Vehicle, n: int = 1, dt: float = 1e-3, integrator: str = "Euler"):
        import mujoco
        self._mj = mujoco
        self.v, self.n, self.dt = v, int(n), float(dt)
        self.model, self.data = build_model(v, self.n, self.dt, integrator)
        p = v.p
        self.kft = np.array([p.Kftx, p.Kfty, p.Kftz])
        self.kfa = np.array([p.Kfax, p.Kfay, p.Kfaz])
        self.jr = float(p.Jr)
        self.omega_r = np.zeros(self.n)
        #: MuJoCo's arrays per vehicle (views): qpos (N, 7), qvel (N, 6), qfrc_applied (N, 6), ctrl (N, 4)
        self.qpos = self.data.qpos.reshape(self.n, 7)
        self.qvel = self.data.qvel.reshape(self.n, 6)
        self.qfrc = self.data.qfrc_applied.reshape(self.n, 6)
        self.ctrl = self.data.ctrl.reshape(self.n, 4)
        #: the last ψ (N,) each state was unwrapped to
        self.yaw = np.zeros(self.n)
        self._jit = None
        from . import compiled
        if compiled.AVAILABLE:
            from . import mujoco_jit
            self._jit = mujoco_jit
        self.set_state(np.zeros((self.n, 12)))

    def set_state(self, x: np.ndarray) -> None:
        """Place every vehicle at the states ``x`` (N, 12); the rotor commands stay as they were."""
        x = np.reshape(np.asarray(x, dtype=float), (self.n, 12))
        qpos, qvel = qpos_qvel_from_state(x)
        self.qpos[...] = qpos
        self.qvel[...] = qvel
        self.data.time = 0.0
        self.yaw[...] = x[:, model.PSI]
        self._mj.mj_forward(self.model, self.data)

    def state(self) -> np.ndarray:
        """The states (N, 12) now (a fresh array; ψ continuous from the last one)."""
        if self._jit is not None:
            x = np.empty((self.n, 12))
            self._jit.fleet_state(self.qpos, self.qvel, self.yaw, x)
            return x
        x = state_from_qpos(self.qpos, self.qvel, self.yaw)
        self.yaw[...] = x[:, model.PSI]
        return x

    def set_rotors(self, w2: np.ndarray, omega_r: np.ndarray) -> None:
        """Squared rotor speeds (N, 4) rad²/s² (already within [0, ω_max²]) and Ω_r (N,) rad/s, held."""
        self.ctrl[...] = np.reshape(w2, (self.n, 4))
        self.omega_r[...] = np.reshape(np.asarray(omega_r, dtype=float), self.n)

    def set_inputs(self, u_applied: np.ndarray, omega_r: np.ndarray) -> None:
        """The applied inputs u (N, 4) (eq. 3.3, already saturated) and Ω_r (N,), held."""
        self.set_rotors(model.rotor_speeds_sq(np.reshape(u_applied, (self.n, 4)), self.v.p), omega_r)

    def step(self, steps: int = 1, force: np.ndarray | None = None) -> None:
        """``steps`` physics steps with the inputs held; ``force`` (N, 3) world force, N, held too."""
        f = None if force is None else np.ascontiguousarray(np.reshape(force, (self.n, 3)), dtype=float)
        for _ in range(int(steps)):
            if self._jit is not None:
                self._jit.fleet_passive(self.qvel, self.omega_r, self.kft, self.kfa, self.jr,
                                        _NO_FORCE if f is None else f, f is not None, self.qfrc)
            else:
                passive_forces(self.qvel, self.omega_r, self.kft, self.kfa, self.jr, f, self.qfrc)
            self._mj.mj_step(self.model, self.data)

    def mj_step(self) -> None:
        """One ``mj_step`` with the controls and generalised forces as they are (a caller that wrote
        both itself, ``tsquad_controller.mujoco_kernel.control_step``)."""
        self._mj.mj_step(self.model, self.data)

    def contact_count(self) -> int:
        """Contacts MuJoCo found at the last step (feet on the ground)."""
        return int(self.data.ncon)


def vehicle_of(p: QuadParams, vehicle: Vehicle | None = None) -> Vehicle:
    """``vehicle`` with the parameters ``p`` (e.g. the flown ones, errors applied); without a vehicle, one
    with ``p`` and the default landing gear (``vehicles.load_vehicle``'s defaults)."""
    from dataclasses import replace
    if vehicle is not None:
        return replace(vehicle, p=p)
    return Vehicle(name="params", path="<quad parameters>", p=p, gear_height=0.25 * p.l, foot_radius=0.05 * p.l)


class MujocoPlant:
    """One vehicle on MuJoCo with ``plant.HeldInputPlant``'s contract (``dynamics_node`` and the graph's
    offline twin use either): ``set_command(u)`` saturates once (``model.saturate_one``),
    ``advance(x, dt, n, force)`` takes ``n`` physics steps of ``dt`` s from ``x`` (12,) and returns the
    state (12,). MuJoCo keeps its own state (quaternion, contacts); ``advance`` continues from it when
    ``x`` is the state it returned last, and places the body at ``x`` otherwise.
    """

    backend = "mujoco"
    plant = "mujoco"

    def __init__(self, p: QuadParams, vehicle: Vehicle | None = None, dt: float = 1e-3, integrator: str = "Euler"):
        self.p = p
        self.fleet = MujocoFleet(vehicle_of(p, vehicle), 1, dt, integrator)
        self.u_applied = np.zeros(4)
        self.omega_r = 0.0
        self._last = None
        self.set_command(model.hover_input(np.zeros(12), p))

    @property
    def active_backend(self) -> str:
        return "mujoco"

    def warm_in_background(self):
        """Nothing to load (the model is built in ``__init__``): None, as ``HeldInputPlant`` on numpy."""
        return None

    def wait_warm(self, timeout: float) -> bool:
        return True

    def set_command(self, u) -> None:
        ua, om = model.saturate_one(np.reshape(u, 4).tolist(), self.p)
        self.set_applied(ua, om)

    def set_applied(self, u_applied, omega_r: float) -> None:
        self.u_applied = np.ascontiguousarray(np.reshape(u_applied, 4), dtype=float)
        self.omega_r = float(omega_r)
        w2 = np.clip(model.rotor_speeds_sq(self.u_applied, self.p), 0.0, self.p.omega_max ** 2)
        self.fleet.set_rotors(w2[None, :], np.array([self.omega_r]))

    def advance(self, x: np.ndarray, dt: float, n: int, force: np.ndarray | None = None) -> np.ndarray:
        """State (12,) after ``n`` MuJoCo steps of ``dt`` s with the held command (and world force (3,), N)."""
        x = np.ascontiguousarray(x, dtype=float)
        if n <= 0:
            return x.copy()
        if abs(dt - self.fleet.model.opt.timestep) > 1e-15:
            self.fleet.model.opt.timestep = float(dt)
        if self._last is None or not np.array_equal(x, self._last):
            self.fleet.set_state(x[None, :])
        self.fleet.step(int(n), None if force is None else np.reshape(force, (1, 3)))
        self._last = self.fleet.state()[0]
        return self._last.copy()
