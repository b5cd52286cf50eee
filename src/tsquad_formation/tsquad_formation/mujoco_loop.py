"""The fleet loop on MuJoCo: the offline formation flight with every vehicle a rigid body (``--plant mujoco``).

Per 1 ms step, as ``fleet_sim._run_numba`` does on eq. 3.2: the fleet's states from MuJoCo
(``mujoco_jit.fleet_state``), the offset law every ``steps_per_update`` steps (``fleet_kernel.offsets_kernel``),
the references of eq. 5.3 (``references``), the recording, then the compiled control step
(``tsquad_controller.mujoco_kernel.control_step``: eq. 4.5, saturation, rotor speeds, passive forces)
and one ``mj_step``. Only ``mj_step`` is not compiled: it is MuJoCo's. Still air, no network model, no
spacing spring (those fly ``fleet_sim._run_numpy`` with ``ClosedLoop.step`` on MuJoCo).
"""
from __future__ import annotations

import numpy as np

from . import fleet_kernel
from .divergence import raise_diverged
from .neighbours import BRUTE_FORCE_MAX, all_pairs, neighbour_pairs
from .offsets import law_gain

__all__ = [
    "AVAILABLE", "run_mujoco"
]

AVAILABLE = fleet_kernel.AVAILABLE

if AVAILABLE:
    import numba

    from tsquad_controller import mujoco_kernel
    from tsquad_dynamics import mujoco_jit

    @numba.njit(cache=True, fastmath=False, nogil=True)
    def references(x, lref_k, off, m, ff_mode, ref):
        """Row 0 the leader's reference ``lref_k`` (12,), rows 1.. eq. 5.3 on its state (ff_mode 0) or
        its reference (1), with the offsets ``off`` (N, 4)."""
        for j in range(12):
            ref[0, j] = lref_k[j]
        for v in range(1, x.shape[0]):
            if ff_mode == 0:
                fleet_kernel.follower_row(ref, v, x[0], off, m)
            else:
                fleet_kernel.follower_row(ref, v, lref_k, off, m)


def _offsets(x, pairs, law, gain: float, spring, first: bool, force, off) -> None:
    """The offset law on the fleet's state, as ``fleet_kernel.run`` applies it: the anchored law
    (``gain`` > 0; its slots start where the followers are) or the law as printed, with the spring."""
    if gain > 0.0:
        if first:
            m = law[0]
            idx = (6, 8, 10, 4)[:m]
            off[1:, :m] = x[1:, idx] - x[0, idx]
        fleet_kernel.anchored_kernel(x, pairs, *law, gain, force, off, spring)
    else:
        fleet_kernel.offsets_kernel(x, pairs, *law, force, off, spring)


def run_mujoco(cl, sc, x, lref, n_steps, dt, spu, rec_every, m, recs, bar=None) -> None:
    """Fly ``x`` (N, 12) in place on ``cl``'s MuJoCo fleet (``ClosedLoop.mujoco_fleet``) for ``n_steps`` of
    ``dt`` s; ``recs`` = (pos, vel, yaw, ref) recordings every ``rec_every`` steps."""
    rec_pos, rec_vel, rec_yaw, rec_ref = recs
    N = sc.n_vehicles
    fl = cl.mujoco_fleet(N, dt)
    fl.set_state(x)
    consts = cl.mujoco_constants()
    if consts is None:
        raise ValueError("the MuJoCo fleet loop needs numba and the PDC controller")
    pairs = all_pairs(sc.n) if sc.n <= BRUTE_FORCE_MAX else neighbour_pairs(x[1:, [6, 8, 10]], 1e9)
    force, off, ref = np.zeros((N, 4)), np.zeros((N, 4)), np.zeros((N, 12))
    idle = np.zeros(N, dtype=np.bool_)
    no_force = np.zeros((1, 3))
    ff = 0 if sc.feedforward == "state" else 1
    law = (m, float(sc.radius), float(sc.spacing), float(sc.k_att), float(sc.k_rep), float(sc.tau),
           float(sc.max_step), bool(sc.planar))
    gain, spring = law_gain(sc), (float(sc.k_spacing), float(sc.sensing_range))
    for k in range(n_steps):
        mujoco_jit.fleet_state(fl.qpos, fl.qvel, fl.yaw, x)
        if k % spu == 0:
            _offsets(x, pairs, law, gain, spring, k == 0, force, off)
        references(x, lref[k], off, m, ff, ref)
        if k % rec_every == 0:
            s = k // rec_every
            rec_pos[s], rec_vel[s], rec_yaw[s] = x[:, [6, 8, 10]], x[:, [7, 9, 11]], x[:, 4]
            rec_ref[s] = ref[:, [6, 8, 10]]
            if not (np.isfinite(x).all() and np.isfinite(off).all()):
                raise_diverged(sc, k * dt, x, off=off[:, :m])
        mujoco_kernel.control_step(fl.qpos, fl.qvel, fl.yaw, x, ref, idle, *consts, fl.kft, fl.kfa, fl.jr, no_force,
                                   False, fl.ctrl, fl.omega_r, fl.qfrc)
        fl.mj_step()
        if bar is not None and (k + 1) % 1000 == 0:
            bar.update(1.0)
    mujoco_jit.fleet_state(fl.qpos, fl.qvel, fl.yaw, x)


if AVAILABLE:
    __all__ += ["references"]
