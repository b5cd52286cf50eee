"""The offline fleet flight over a delayed, lossy network (docs/delay.md; issue 9 item 5).

``plan_links`` draws, before the flight, every message's one-way delay and loss on every link
(``delay.link_delays``: each follower hears the leader's odometry and reference and every other
follower's pose over its own link, each message independently), at the graph's message rates
(``delay.CommSettings``); ``run`` then flies ``comm_kernel.run_comm``. Zero delay, jitter and loss
with every message rate equal to the physics rate and the scenario's formation rate reproduces
``fleet_sim``'s undelayed flight bit for bit (tested), so the comm path is the undelayed law plus
the network, nothing else.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from tsquad_dynamics.model import POS, PSI
from tsquad_msgs_py.params_file import ConfigError

from . import comm_kernel
from .delay import CommSettings, link_delays
from .divergence import raise_diverged
from .offsets import law_gain

__all__ = [
    "MAX_FOLLOWERS", "LinkPlan", "plan_links", "link_statistics", "hover_rows", "kernel_args", "step_range", "run"
]


#: largest fleet the per-link model is built for: it keeps (n+1)² links × messages in memory
MAX_FOLLOWERS = 20


@dataclass
class LinkPlan:
    """Every link's delivered messages in arrival order (``comm_kernel`` module doc).

    periods (3,): steps between odometry, pose and reference messages; n_msgs (3,): messages of
    each stream in the flight; arr_step, arr_msg (N, N+1, M): arrival step and message index of
    the delivered messages of link (receiver, source), sorted by arrival; count (N, N+1);
    delay_steps (N, N+1, M) every message's drawn delay in steps, lost (N, N+1, M) bool (padding
    beyond a stream's n_msgs is marked lost and not counted)."""

    periods: np.ndarray
    n_msgs: np.ndarray
    arr_step: np.ndarray
    arr_msg: np.ndarray
    count: np.ndarray
    delay_steps: np.ndarray
    lost: np.ndarray
    valid: np.ndarray

    def source_period(self, j: int) -> int:
        N = self.count.shape[0]
        return int(self.periods[0] if j == 0 else (self.periods[2] if j == N else self.periods[1]))


def _steps(rate_hz: float, dt: float, name: str) -> int:
    p = int(round(1.0 / (rate_hz * dt)))
    if p < 1 or abs(p * dt * rate_hz - 1.0) > 1e-6:
        raise ConfigError("communication settings", name, f"{rate_hz:g} Hz is not a whole number of "
                          f"{dt * 1e3:g} ms physics steps")
    return p


def plan_links(n_vehicles: int, n_steps: int, dt: float, comm: CommSettings) -> LinkPlan:
    """Draw the delays and losses of every message of every link (seeded by ``comm.seed``)."""
    N = int(n_vehicles)
    if N - 1 > MAX_FOLLOWERS:
        raise ConfigError("communication settings", "followers", f"the per-link network model is built for "
                          f"at most {MAX_FOLLOWERS} followers, got {N - 1}")
    periods = np.array([_steps(comm.odom_hz, dt, "odom_hz"), _steps(comm.pose_hz, dt, "pose_hz"),
                        _steps(comm.reference_hz, dt, "reference_hz")], dtype=np.int64)
    n_msgs = n_steps // periods + 1
    M = int(n_msgs.max())
    rng = np.random.default_rng(comm.seed)
    delays, lost = link_delays((N, N + 1, M), comm.delay_s, comm.jitter_s, comm.loss, rng)
    delay_steps = np.ceil(delays / dt - 1e-9).astype(np.int64)
    valid = np.zeros((N, N + 1, M), dtype=bool)
    arr_step = np.full((N, N + 1, M), np.iinfo(np.int64).max, dtype=np.int64)
    arr_msg = np.zeros((N, N + 1, M), dtype=np.int64)
    count = np.zeros((N, N + 1), dtype=np.int64)
    plan = LinkPlan(periods, n_msgs, arr_step, arr_msg, count, delay_steps, lost, valid)
    for i in range(1, N):
        for j in range(N + 1):
            if j == i:
                continue                      # its own pose: same host, neither late nor lost
            period = plan.source_period(j)
            Mj = int(n_msgs[0] if j == 0 else (n_msgs[2] if j == N else n_msgs[1]))
            valid[i, j, :Mj] = True
            arrive = np.arange(Mj, dtype=np.int64) * period + delay_steps[i, j, :Mj]
            keep = np.flatnonzero(~lost[i, j, :Mj])
            order = keep[np.argsort(arrive[keep], kind="stable")]
            count[i, j] = order.size
            arr_step[i, j, :order.size] = arrive[order]
            arr_msg[i, j, :order.size] = order
    return plan


def link_statistics(plan: LinkPlan, dt: float) -> dict:
    """What crossed the modelled network, as the graph's ``network`` section reports it:
    ``pose_age_ms`` {p50, p99} of the neighbours' poses at receipt (receive − stamp),
    ``delivered_fraction`` of them, and the same for the leader's odometry and reference."""
    N = plan.count.shape[0]

    def stats(mask):
        ok = mask & ~plan.lost
        ages = plan.delay_steps[ok] * dt * 1e3
        if ages.size == 0:
            return {"p50": None, "p99": None}, None
        return ({"p50": float(np.percentile(ages, 50)), "p99": float(np.percentile(ages, 99))},
                float(ok.sum() / mask.sum()))
    pose = np.zeros_like(plan.valid)
    pose[1:, 1:N] = plan.valid[1:, 1:N]
    leader = np.zeros_like(plan.valid)
    leader[1:, [0, N]] = plan.valid[1:, [0, N]]
    pa, pf = stats(pose)
    la, lf = stats(leader)
    return {"pose_age_ms": pa, "delivered_fraction": pf, "leader_age_ms": la, "leader_delivered_fraction": lf}


def hover_rows(x: np.ndarray) -> np.ndarray:
    """(N, 12) references holding each vehicle at its position and yaw, at rest (the controller's
    hover hold before a follower's first formation reference)."""
    ref = np.zeros_like(x)
    ref[:, POS] = x[:, POS]
    ref[:, PSI] = x[:, PSI]
    return ref


def kernel_args(cl, sc, comm: CommSettings, x, lref, lacc, n_steps, dt, rec_every, m, recs, wind_v=None) -> dict:
    """Everything ``comm_kernel.run_comm`` takes besides the step range, as a dict of its argument
    names (``plan`` and ``spu`` added): the draws (``plan_links``), the empty histories, views and
    work arrays, the follower reference rows preset to their hover hold."""
    N = sc.n_vehicles
    rate = comm.formation_hz or sc.formation_rate_hz
    spu = max(1, int(round(1.0 / (rate * dt))))
    plan = plan_links(N, n_steps, dt, comm)
    M_o, M_p = int(plan.n_msgs[0]), int(plan.n_msgs[1])
    ptr = np.zeros((N, N + 1), dtype=np.int64)
    last = np.full((N, N + 1, 2), -1, dtype=np.int64)
    timeout_steps = int(np.floor(comm.timeout_s / dt + 1e-9))
    if wind_v is None:
        wind_v = (np.zeros((0, 1, 3)), 1, np.zeros(3))
    work = (np.zeros((N, 12)), np.zeros((N, 4)), np.zeros((N, 4)), hover_rows(x),
            np.zeros((N if wind_v[0].shape[0] else 1, 3)), np.zeros(12), np.zeros(12), np.zeros(4),
            np.zeros((N, 4)), np.zeros(N, dtype=bool))
    ff_mode = 0 if sc.feedforward == "state" else 1
    law = (m, float(sc.radius), float(sc.spacing), float(sc.k_att), float(sc.k_rep), float(sc.tau),
           float(sc.max_step), bool(sc.planar), ff_mode, law_gain(sc, rate), float(sc.k_spacing),
           float(sc.sensing_range))
    return {"x": x, "lref": lref, "lacc": lacc, "timing": (float(dt), spu, rec_every), "law": law,
            "links": (plan.periods, plan.arr_step, plan.arr_msg, plan.count, ptr, last),
            "views": (comm.compensation == "predict", timeout_steps, float(comm.timeout_s), np.zeros(N, dtype=bool)),
            "hist": (np.zeros((M_o, 12)), np.zeros((M_p, N, 4))), "work": work, "rec": recs,
            "consts": cl.fleet_consts(N), "status": np.full(2, -1, dtype=np.int64), "wind": wind_v[0],
            "wind_sub": wind_v[1], "Kw": wind_v[2],
            "plan": plan, "spu": spu, "rate_hz": float(rate)}


def step_range(a: dict, k0: int, k_end: int) -> int:
    """``comm_kernel.run_comm`` over [k0, k_end) with the arguments of ``kernel_args``."""
    return comm_kernel.run_comm(a["x"], a["lref"], a["lacc"], k0, k_end, a["timing"], a["law"], a["links"],
                                a["views"], a["hist"], a["work"], a["rec"], a["consts"], a["status"], a["wind"],
                                a["wind_sub"], a["Kw"])


def run(cl, sc, comm: CommSettings, x, lref, lacc, n_steps, dt, rec_every, m, recs, bar, wind_v) -> dict:
    """Fly with ``comm_kernel.run_comm``; x (N, 12) is advanced in place and recs filled.
    Returns ``link_statistics`` plus the settings (``comm`` in metrics.json).
    Raises FloatingPointError (``divergence.raise_diverged``) on divergence."""
    if not comm_kernel.AVAILABLE:
        raise RuntimeError("the network model (--comm-*) needs numba")
    a = kernel_args(cl, sc, comm, x, lref, lacc, n_steps, dt, rec_every, m, recs, wind_v)
    chunk = 1000 if bar is not None else n_steps
    k = 0
    while k < n_steps:
        k_new = step_range(a, k, min(n_steps, k + chunk))
        if a["status"][0] >= 0:
            raise_diverged(sc, int(a["status"][0]) * dt, x, int(a["status"][1]), off=a["work"][2][:, :m])
        if bar is not None:
            bar.update(round((k_new - k) * dt, 3))
        k = k_new
    return {"settings": comm.as_dict(), "formation_rate_hz": a["rate_hz"], **link_statistics(a["plan"], dt)}
