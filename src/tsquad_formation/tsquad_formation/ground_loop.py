"""The fleet loop of a flight from the ground to the ground (``starts: ground``), and its figures.

The loop of ``fleet_sim._run_numpy`` (the offset law at the formation rate, eq. 5.3 every step, the
closed loop at 1 kHz) on a plant with a ground (``ClosedLoop(ground=True)`` for eq. 3.2 and the T-S
model, MuJoCo's contact), plus the touch-down: once the descent has begun, a vehicle whose centre of
mass is within ``TOUCH_Z_M`` of the ground has touched down, and from then on its motors idle (no
thrust). Recorded per vehicle: the touch-down time; the touch-down speed, the fastest it moves down in
the ``IMPACT_S`` after (so the last millimetre of fall on idle motors, and the contact itself, count);
the bounce, the most its centre of mass rises above the lowest it had been since the touch-down.
"""
from __future__ import annotations

import numpy as np

from tsquad_dynamics.model import DZ, Z

from .divergence import raise_diverged
from .fleet_steps import law_step, record_step

__all__ = [
    "TOUCH_Z_M", "IMPACT_S", "run_ground", "ground_metrics"
]

#: a descending vehicle this close to the ground (m, centre of mass above its standing height) has landed
TOUCH_Z_M = 1e-3
#: the touch-down speed is the fastest descent within this long after the touch-down, s
IMPACT_S = 0.5


def run_ground(cl, sc, x, lref, n_steps, dt, spu, rec_every, m, recs, bar=None) -> dict:
    """Fly ``x`` (N, 12) in place for ``n_steps`` steps of ``dt``; fill ``recs`` = (pos, vel, yaw, ref).

    Returns {"touchdown_t_s": (N,), "touchdown_speed_m_s": (N,), "bounce_m": (N,)} (NaN: never landed).
    """
    N = sc.n_vehicles
    off = np.zeros((sc.n, m))
    ref = np.zeros((N, 12))
    k_land = int(np.ceil(sc.trajectory.landing_start_s / dt))
    landed = np.zeros(N, dtype=bool)
    t_td = np.full(N, np.nan)
    v_td = np.full(N, np.nan)
    bounce = np.full(N, np.nan)
    z_low = np.full(N, np.inf)
    for k in range(n_steps):
        off = law_step(sc, x, k, spu, m, off, ref, lref[k])
        if k % rec_every == 0:
            record_step(recs, k // rec_every, x, ref)
        if k >= k_land:
            new = ~landed & (x[:, Z] <= TOUCH_Z_M)
            t_td[new], v_td[new], bounce[new] = k * dt, -x[new, DZ], 0.0
            landed |= new
            impact = landed & (k * dt - t_td <= IMPACT_S)
            v_td[impact] = np.maximum(v_td[impact], -x[impact, DZ])
            z_low[landed] = np.minimum(z_low[landed], x[landed, Z])
            bounce[landed] = np.maximum(bounce[landed], x[landed, Z] - z_low[landed])
        if not (np.isfinite(x).all() and np.isfinite(ref).all()):
            raise_diverged(sc, k * dt, x, ref=ref)
        x[...] = cl.step(x, ref, dt, idle=landed if landed.any() else None)
        if bar is not None and (k + 1) % 1000 == 0:
            bar.update(1.0)
    return {"touchdown_t_s": t_td, "touchdown_speed_m_s": v_td, "bounce_m": bounce}


def ground_metrics(sc, result, ground: dict) -> dict:
    """Take-off and landing figures of a ground-to-ground flight (``metrics.json``).

    ``takeoff_s``: the climb's length; ``climb_time_s``: when every vehicle first reached 95 % of the
    take-off height; ``touchdown_speed_max_m_s``: the fastest vertical touch-down speed; ``bounce_max_m``:
    the most a vehicle rose after its touch-down (above the lowest it had been since);
    ``landed``: every vehicle touched down (and idles); ``touchdown_t_s``: each vehicle's time.
    """
    traj = sc.trajectory
    z = result.pos[:, :, 2]
    high = z >= 0.95 * traj.takeoff_height
    reached = [float(result.t[np.argmax(high[:, v])]) if high[:, v].any() else float("nan") for v in range(z.shape[1])]
    td = ground["touchdown_t_s"]
    return {
        "starts": "ground",
        "takeoff_s": traj.takeoff_s, "takeoff_height_m": traj.takeoff_height, "climb_rate_m_s": traj.climb_rate,
        "climb_time_s": max(reached), "landing_start_s": traj.landing_start_s, "landing_s": traj.landing_s,
        "descent_rate_m_s": traj.descent_rate, "touchdown_reference_m_s": traj.touchdown_m_s,
        "landed": bool(np.all(np.isfinite(td))),
        "touchdown_t_s": [float(v) for v in td],
        "touchdown_speed_max_m_s": float(np.nanmax(ground["touchdown_speed_m_s"])) if np.isfinite(td).any()
        else float("nan"),
        "bounce_max_m": float(np.nanmax(ground["bounce_m"])) if np.isfinite(td).any() else float("nan"),
        "final_altitude_max_m": float(np.abs(z[-1]).max()),
    }
