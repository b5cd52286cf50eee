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

from tsquad_dynamics.model import POS, PSI, VEL

from . import fleet_kernel
from .neighbours import BRUTE_FORCE_MAX, all_pairs, neighbour_pairs
from .offsets import anchored_slots, follower_offsets, follower_references, law_gain
from .scenario import Scenario, leader_reference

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
    if backend == "auto":
        backend = "numba" if (fleet_kernel.AVAILABLE and cl.backend == "numba") else "numpy"
    if backend not in ("numba", "numpy"):
        raise ValueError(f"backend must be auto, numba or numpy, got {backend!r}")
    wind_v = None
    if wind is not None and wind.enabled:
        from tsquad_dynamics.wind import wind_velocity, with_drag

        K_w = wind.drag_coefficients(cl.p)
        cl = ClosedLoop(cl.controller, plant=cl.plant, plant_params=with_drag(cl.p, K_w), backend=backend)
        rng = np.random.default_rng(wind.seed)
        nw = 1 if wind.correlation == "shared" else sc.n_vehicles
        w, wdt = wind_velocity(wind, sc.duration, rng, batch=nw)
        wind_v = (np.ascontiguousarray(w), max(1, int(round(wdt / DT))), np.ascontiguousarray(K_w, dtype=float))
    if cl.backend != backend:
        cl = ClosedLoop(cl.controller, plant=cl.plant, plant_params=cl.p, backend=backend)
    n_steps = int(round(sc.duration / DT))
    spu = max(1, int(round(1.0 / (sc.formation_rate_hz * DT))))
    rec_every = max(1, int(round(1.0 / (sc.record_rate_hz * DT))))
    n_rec = (n_steps + rec_every - 1) // rec_every
    N = sc.n_vehicles
    lref = np.ascontiguousarray(leader_reference(sc, np.arange(n_steps + 1) * DT))
    x = initial_state(sc)
    for k_bad in np.flatnonzero(~np.all(np.isfinite(lref), axis=1))[:1]:
        _diverged(sc, int(k_bad), x, 0, ref=lref[k_bad][None, :].repeat(N, axis=0))
    if not np.all(np.isfinite(x)):
        _diverged(sc, 0, x)
    rec_pos = np.zeros((n_rec, N, 3))
    rec_vel = np.zeros((n_rec, N, 3))
    rec_yaw = np.zeros((n_rec, N))
    rec_ref = np.zeros((n_rec, N, 3))
    m = 4 if sc.use_yaw else 3
    bar = None
    if progress:
        try:
            from tqdm import tqdm
            bar = tqdm(total=round(sc.duration, 3), unit="sim-s", desc=f"{sc.name}/{ops}", leave=False)
        except ImportError:  # pragma: no cover
            bar = None
    t0 = time.perf_counter()
    rebuilds = 0
    comm_stats = None
    try:
        if comm is not None:
            from . import fleet_comm

            if backend != "numba":
                raise ValueError("the network model (comm) runs on the compiled loop only (backend numba)")
            _, _, lacc = sc.trajectory.evaluate(np.arange(n_steps + 1) * DT)
            comm_stats = fleet_comm.run(cl, sc, comm, x, lref, np.ascontiguousarray(lacc, dtype=float), n_steps,
                                        DT, rec_every, m, (rec_pos, rec_vel, rec_yaw, rec_ref), bar, wind_v)
        elif backend == "numba":
            rebuilds = _run_numba(cl, sc, x, lref, n_steps, spu, rec_every, m, rec_pos, rec_vel, rec_yaw, rec_ref,
                                  bar, wind_v)
        else:
            _run_numpy(cl, sc, x, lref, n_steps, spu, rec_every, m, rec_pos, rec_vel, rec_yaw, rec_ref, bar, wind_v)
        wall = time.perf_counter() - t0
        if not np.all(np.isfinite(x)):
            _diverged(sc, n_steps, x)
    finally:
        if bar is not None:
            bar.close()
    t = np.arange(n_rec) * rec_every * DT
    return SimResult(sc, str(ops), t, rec_pos, rec_vel, rec_yaw, rec_ref, wall, rebuilds, comm_stats)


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
            _diverged(sc, int(status[0]), x, int(status[1]), off=off[:, :m])
        if bar is not None and k_new > k:
            bar.update(round((k_new - k) * DT, 3))
        if k_new < k_end:
            need_pairs = True
        k = k_new
    return rebuilds


def _diverged(sc: Scenario, k: int, x: np.ndarray, vehicle: int | None = None, ref: np.ndarray | None = None,
              off: np.ndarray | None = None) -> None:
    """Raise FloatingPointError: at step k the state x (N, 12), the reference ref (N, 12) or
    the follower offset off (N, m) (row 0 unused) of a vehicle is not finite."""
    rows = {"state": x, "reference": ref, "formation offset": off}
    bad = {w: ~np.all(np.isfinite(a), axis=1) for w, a in rows.items() if a is not None}
    if off is not None:
        bad["formation offset"][0] = False
    if vehicle is None:
        vehicle = int(np.flatnonzero(np.any(list(bad.values()), axis=0))[0])
    what = next((w for w, b in bad.items() if b[vehicle]), "state")
    who = "the leader" if vehicle == 0 else f"follower {vehicle}"
    raise FloatingPointError(f"state diverged at t = {k * DT:.3f} s: vehicle {vehicle} ({who}) has a non-finite "
                             f"{what} (scenario {sc.name!r})")


def _run_numpy(cl, sc, x, lref, n_steps, spu, rec_every, m, rec_pos, rec_vel, rec_yaw, rec_ref, bar,
               wind_v=None) -> None:
    idx = POS + ([PSI] if m == 4 else [])
    off = np.zeros((sc.n, m))
    ref = np.zeros((sc.n_vehicles, 12))
    gain = law_gain(sc)
    for k in range(n_steps):
        if k % spu == 0:
            P = x[:, idx]
            pairs = neighbour_pairs(P[1:, :3], sc.sensing_range)
            if gain > 0:                # the anchored law: the slots start where the followers are
                off = anchored_slots(P[1:] - P[0] if k == 0 else off, P[1:], P[0], pairs, sc.radius, sc.spacing,
                                     sc.k_att, sc.k_rep, sc.tau, gain, sc.max_step, planar=sc.planar,
                                     k_spacing=sc.k_spacing)
            else:
                off = follower_offsets(P[1:], P[0], pairs, sc.radius, sc.spacing, sc.k_att, sc.k_rep, sc.tau,
                                       sc.max_step, planar=sc.planar, k_spacing=sc.k_spacing)
        ref[0] = lref[k]
        ref[1:] = follower_references(x[0], off, sc.feedforward, lref[k])
        if k % rec_every == 0:
            s = k // rec_every
            rec_pos[s] = x[:, POS]
            rec_vel[s] = x[:, VEL]
            rec_yaw[s] = x[:, PSI]
            rec_ref[s] = ref[:, POS]
        if not (np.isfinite(x).all() and np.isfinite(ref).all()):
            _diverged(sc, k, x, ref=ref)
        dist = None
        if wind_v is not None:
            w, sub, K_w = wind_v
            dist = K_w * w[np.minimum(np.arange(sc.n_vehicles), w.shape[0] - 1), k // sub]
        x[...] = cl.step(x, ref, DT, disturbance=dist)
        if bar is not None and (k + 1) % 1000 == 0:
            bar.update(1.0)
