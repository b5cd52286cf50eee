"""Offline fleet simulation: leader + n followers on the nonlinear plant (thesis §5.4).

One ``(N, 12)`` state array, N = n + 1, row 0 the leader. Physics and control run at
1 kHz (``ClosedLoop`` PDC–LQR + RK4, the same equations as ``ClosedLoop.step``); the
offset law of docs/readings.md §5 runs at ``formation_rate_hz`` (it holds each follower's offset
between updates while the leader's state in eq. 5.3 is read every step); the run is
recorded at ``record_rate_hz``. Neighbours: all pairs for small fleets, a k-d tree
Verlet list (range D + skin, rebuilt when a vehicle has moved skin/2) for large ones,
so no step costs O(N²). Deterministic: the same scenario gives the same numbers.
A state that stops being finite (checked at every recording step and at the end)
raises ``FloatingPointError`` naming the time and the vehicle, as
``tsquad_controller.simulate.simulate`` does.
"""
from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from tsquad_dynamics.model import POS, PSI

from . import fleet_kernel
from .divergence import raise_diverged
from .fleet_steps import law_step, record_step
from .neighbours import BRUTE_FORCE_MAX, all_pairs, neighbour_pairs
from .offsets import law_gain
from .scenario import Scenario, leader_reference

__all__ = ["DT", "SimResult", "initial_state", "simulate"]


DT = 1e-3   #: physics and control period, s (1 kHz)


@dataclass
class SimResult:
    """A recorded formation flight. S samples, N = n + 1 vehicles (row 0 the leader)."""

    scenario: Scenario
    ops: str
    t: np.ndarray          # (S,) s
    pos: np.ndarray        # (S, N, 3) m
    vel: np.ndarray        # (S, N, 3) m/s
    yaw: np.ndarray        # (S, N) rad
    ref_pos: np.ndarray    # (S, N, 3) m: row 0 the leader's reference, rows 1.. eq. 5.3's r_i
    wall_s: float          # wall time of the simulation loop, s
    neighbour_rebuilds: int = 0
    comm: dict | None = None   # the network model's settings and what crossed it (fleet_comm.run)
    ground: dict | None = None  # a ground-to-ground flight's touch-downs (ground_loop.run_ground)

    @property
    def real_time_factor(self) -> float:
        return float(self.scenario.duration / self.wall_s) if self.wall_s > 0 else float("inf")


def initial_state(sc: Scenario) -> np.ndarray:
    """Hover at the start positions, yaw = leader yaw, at rest: (N, 12)."""
    x = np.zeros((sc.n_vehicles, 12))
    x[0, POS] = sc.leader_start
    x[1:, POS] = sc.follower_starts
    x[:, PSI] = sc.leader_yaw
    return x


def simulate(sc: Scenario, ops: str = "original", progress: bool = False, closed_loop=None,
             backend: str = "auto", wind=None, comm=None) -> SimResult:
    """Fly the scenario with the operating-point set ``ops`` (``original``|``uniform``|path).

    ``backend``: ``"numba"`` (compiled loop: ``fleet_kernel``, dynamics by
    ``tsquad_controller.kernel``), ``"numpy"`` (reference loop: ``follower_offsets`` and
    ``ClosedLoop(..., backend="numpy").step`` — numpy controller and plant, ~200× slower)
    or ``"auto"``. ``closed_loop`` is re-made with the backend's dynamics if it has the
    other one. Raises ``FloatingPointError`` if the state diverges.

    ``wind``: a ``tsquad_dynamics.wind.WindConfig`` with ``enabled`` (None or disabled: the
    flight is exactly the windless one). All vehicles fly in one turbulence field:
    ``correlation: shared`` gives every vehicle the same wind velocity (the limit of
    separations ≪ the Dryden scales, L_u ≈ 37 m at 5 m altitude, vs ≈ 1.5 m spacing),
    ``independent`` one independent realisation per vehicle (seeded by ``wind.seed``); the
    drag is −K_w ⊙ (v − v_w) (``tsquad_dynamics.wind``).

    ``comm``: a ``delay.CommSettings`` (None: the law reads the fleet's state at once, as
    printed): each follower's formation inputs cross a delayed, lossy network at the graph's
    message rates (``fleet_comm``, compiled loop only); ``SimResult.comm`` then holds the
    settings and what crossed it (ages, delivered fraction).

    The offset law is the scenario's ``law`` (``thesis`` as printed, ``anchored``: docs/formation.md);
    a controller with integral action (``pdc_i``) needs ``anchored`` for a fleet with followers
    (ValueError). Integral states are reset at the start.
    """
    from tsquad_controller.closed_loop import ClosedLoop, make_closed_loop

    cl = closed_loop or make_closed_loop(ops, plant="nonlinear")
    if getattr(cl.controller, "K_int", None) is not None and sc.n > 0 and sc.law != "anchored":
        raise ValueError("pdc_i (integral action) followers need law: anchored: the law as printed re-measures "
                         "each follower's offset from its own position, so its tracking error never vanishes "
                         "and the integrator winds up (docs/formation.md, 'Anchored law')")
    if hasattr(cl.controller, "reset"):         # integral states (pdc_i, the PID): a flight starts from zero
        cl.controller.reset()
    if sc.from_ground:
        cl, backend = _grounded(cl, comm, wind), "numpy"
    backend = _backend(backend, cl, sc, comm)
    cl, wind_v = _with_wind(cl, wind, sc, backend)
    if cl.backend != backend and cl.plant != "mujoco":
        cl = ClosedLoop(cl.controller, plant=cl.plant, plant_params=cl.p, backend=backend, ground=cl.ground,
                        vehicle=cl.vehicle)
    n_steps = int(round(sc.duration / DT))
    rec_every = max(1, int(round(1.0 / (sc.record_rate_hz * DT))))
    n_rec = (n_steps + rec_every - 1) // rec_every
    lref = np.ascontiguousarray(leader_reference(sc, np.arange(n_steps + 1) * DT))
    x = initial_state(sc)
    _check_start(sc, x, lref)
    N = sc.n_vehicles
    recs = (np.zeros((n_rec, N, 3)), np.zeros((n_rec, N, 3)), np.zeros((n_rec, N)), np.zeros((n_rec, N, 3)))
    bar = _progress_bar(sc, ops) if progress else None
    t0 = time.perf_counter()
    try:
        rebuilds, comm_stats, ground = _fly(cl, sc, backend, comm, x, lref, n_steps, rec_every, recs, bar, wind_v)
        wall = time.perf_counter() - t0
        if not np.all(np.isfinite(x)):
            raise_diverged(sc, n_steps * DT, x)
    finally:
        if bar is not None:
            bar.close()
    t = np.arange(n_rec) * rec_every * DT
    return SimResult(sc, str(ops), t, *recs, wall, rebuilds, comm_stats, ground)


def _grounded(cl, comm, wind):
    """The closed loop of a take-off and landing flight (``ground_loop``): the numpy law on a plant with
    the ground (MuJoCo's contact, or ``ClosedLoop(ground=True)``); still air, no network model."""
    from tsquad_controller.closed_loop import ClosedLoop
    if comm is not None or wind is not None and wind.enabled:
        raise ValueError("starts: ground flies in still air without the network model (comm, wind) for now")
    if cl.plant == "mujoco" or (cl.ground and cl.backend == "numpy"):
        return cl
    return ClosedLoop(cl.controller, plant=cl.plant, plant_params=cl.p, backend="numpy", ground=True,
                      vehicle=cl.vehicle)


def _backend(backend: str, cl, sc: Scenario, comm) -> str:
    """The loop that flies: ``auto`` is numba when the kernel and ``cl`` are compiled; a spacing
    spring (numpy law only) forces numpy. ValueError for an unknown name or an impossible pair."""
    if backend == "auto":
        backend = "numba" if (fleet_kernel.AVAILABLE and cl.backend == "numba") else "numpy"
    if backend not in ("numba", "numpy"):
        raise ValueError(f"backend must be auto, numba or numpy, got {backend!r}")
    return backend


def _with_wind(cl, wind, sc: Scenario, backend: str):
    """(closed loop, wind) of a flight in ``wind``: the plant with the drag K_w and the wind
    velocity (w (V, S, 3) m/s with V = 1 shared or N independent, steps per sample, K_w (3,));
    ``(cl, None)`` in still air."""
    if wind is None or not wind.enabled:
        return cl, None
    from tsquad_controller.closed_loop import ClosedLoop
    from tsquad_dynamics.wind import wind_velocity, with_drag

    K_w = wind.drag_coefficients(cl.p)
    cl = ClosedLoop(cl.controller, plant=cl.plant, plant_params=with_drag(cl.p, K_w), backend=backend)
    rng = np.random.default_rng(wind.seed)
    nw = 1 if wind.correlation == "shared" else sc.n_vehicles
    w, wdt = wind_velocity(wind, sc.duration, rng, batch=nw)
    return cl, (np.ascontiguousarray(w), max(1, int(round(wdt / DT))), np.ascontiguousarray(K_w, dtype=float))


def _check_start(sc: Scenario, x: np.ndarray, lref: np.ndarray) -> None:
    """FloatingPointError before the flight if the leader's reference lref (K+1, 12) or the start
    state x (N, 12) is not finite."""
    for k_bad in np.flatnonzero(~np.all(np.isfinite(lref), axis=1))[:1]:
        raise_diverged(sc, int(k_bad) * DT, x, 0, ref=lref[k_bad][None, :].repeat(sc.n_vehicles, axis=0))
    if not np.all(np.isfinite(x)):
        raise_diverged(sc, 0.0, x)


def _progress_bar(sc: Scenario, ops: str):
    """A tqdm bar in sim seconds, or None without tqdm."""
    try:
        from tqdm import tqdm
        return tqdm(total=round(sc.duration, 3), unit="sim-s", desc=f"{sc.name}/{ops}", leave=False)
    except ImportError:  # pragma: no cover
        return None


def _fly(cl, sc: Scenario, backend: str, comm, x, lref, n_steps: int, rec_every: int, recs, bar, wind_v):
    """Run the loop of ``backend`` (the network model's with ``comm``), advancing x (N, 12) in place
    and filling ``recs`` (positions, velocities, yaws, references); (neighbour rebuilds, comm stats,
    ground figures)."""
    spu = max(1, int(round(1.0 / (sc.formation_rate_hz * DT))))
    m = 4 if sc.use_yaw else 3
    if sc.from_ground:
        from .ground_loop import run_ground
        return 0, None, run_ground(cl, sc, x, lref, n_steps, DT, spu, rec_every, m, recs, bar)
    if cl.plant == "mujoco" and comm is None and wind_v is None \
            and cl.mujoco_constants() is not None:
        from .mujoco_loop import run_mujoco
        run_mujoco(cl, sc, x, lref, n_steps, DT, spu, rec_every, m, recs, bar)
        return 0, None, None
    if comm is not None:
        from . import fleet_comm

        if backend != "numba":
            raise ValueError("the network model (comm) runs on the compiled loop only (backend numba)")
        _, _, lacc = sc.trajectory.evaluate(np.arange(n_steps + 1) * DT)
        return 0, fleet_comm.run(cl, sc, comm, x, lref, np.ascontiguousarray(lacc, dtype=float), n_steps, DT,
                                 rec_every, m, recs, bar, wind_v), None
    if backend == "numba":
        return _run_numba(cl, sc, x, lref, n_steps, spu, rec_every, m, *recs, bar, wind_v), None, None
    _run_numpy(cl, sc, x, lref, n_steps, spu, rec_every, m, *recs, bar, wind_v)
    return 0, None, None


def _run_numba(cl, sc, x, lref, n_steps, spu, rec_every, m, rec_pos, rec_vel, rec_yaw, rec_ref, bar,
               wind_v=None) -> int:
    N = sc.n_vehicles
    n = sc.n
    brute = n <= BRUTE_FORCE_MAX
    skin = np.inf if brute else max(0.25 * sc.sensing_range, 0.05)
    pairs = all_pairs(n)
    anchor = np.ascontiguousarray(x[:, POS])
    force = np.zeros((N, 4))
    off = np.zeros((N, 4))
    ref = np.zeros((N, 12))
    buf = np.zeros((N, 12))
    if wind_v is None:                                # still air: a wind with no vehicles
        wind_v = (np.zeros((0, 1, 3)), 1, np.zeros(3))
    dist = np.zeros((N if wind_v[0].shape[0] else 1, 3))
    ff_mode = 0 if sc.feedforward == "state" else 1
    chunk = 1000 if bar is not None else n_steps
    k = 0
    rebuilds = 0
    need_pairs = not brute
    status = np.full(2, -1, dtype=np.int64)
    consts = cl.fleet_consts(N)
    while k < n_steps:
        if need_pairs:
            pairs = neighbour_pairs(x[1:, POS], sc.sensing_range + skin, method="kdtree")
            anchor[:] = x[:, POS]
            rebuilds += 1
            need_pairs = False
        k_end = min(n_steps, k + chunk)
        law = (m, float(sc.radius), float(sc.spacing), float(sc.k_att), float(sc.k_rep), float(sc.tau),
               float(sc.max_step), bool(sc.planar), ff_mode, law_gain(sc), float(sc.k_spacing),
               float(sc.sensing_range))
        k_new = fleet_kernel.run(x, lref, k, k_end, (float(DT), spu, rec_every), law, (pairs, anchor, float(skin)),
                                 (buf, force, off, ref, dist), (rec_pos, rec_vel, rec_yaw, rec_ref), consts,
                                 status, *wind_v)
        if status[0] >= 0:
            raise_diverged(sc, int(status[0]) * DT, x, int(status[1]), off=off[:, :m])
        if bar is not None and k_new > k:
            bar.update(round((k_new - k) * DT, 3))
        if k_new < k_end:
            need_pairs = True
        k = k_new
    return rebuilds


def _run_numpy(cl, sc, x, lref, n_steps, spu, rec_every, m, rec_pos, rec_vel, rec_yaw, rec_ref, bar,
               wind_v=None) -> None:
    off = np.zeros((sc.n, m))
    ref = np.zeros((sc.n_vehicles, 12))
    for k in range(n_steps):
        off = law_step(sc, x, k, spu, m, off, ref, lref[k])
        if k % rec_every == 0:
            record_step((rec_pos, rec_vel, rec_yaw, rec_ref), k // rec_every, x, ref)
        if not (np.isfinite(x).all() and np.isfinite(ref).all()):
            raise_diverged(sc, k * DT, x, ref=ref)
        dist = None
        if wind_v is not None:
            w, sub, K_w = wind_v
            dist = K_w * w[np.minimum(np.arange(sc.n_vehicles), w.shape[0] - 1), k // sub]
        x[...] = cl.step(x, ref, DT, disturbance=dist)
        if bar is not None and (k + 1) % 1000 == 0:
            bar.update(1.0)
