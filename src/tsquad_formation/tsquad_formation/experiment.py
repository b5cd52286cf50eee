"""``run_formation``: one formation flight end to end (simulate, plot, CSV, metrics.json).

This is the contract the ``tsquad formation`` and ``tsquad compare`` commands and the
node-graph launcher call. ``compare_formation`` runs the eight thesis flights (four
cases × two operating-point sets) and returns the table rows.
"""
from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from tsquad_controller.results import write_json

from .fleet_sim import SimResult, simulate
from .formation_metrics import formation_metrics
from .scenario import THESIS_CASES, Scenario, load_scenario, with_overrides

__all__ = [
    "OPS_SETS", "TABLE_METRICS", "write_csv", "run_formation", "compare_formation", "with_law"
]


OPS_SETS = ("original", "uniform")

#: the metrics of every compare row, in table order
TABLE_METRICS = ("radial_error_rms_m", "spacing_error_rms_m", "min_separation_m", "leader_tracking_rms_m",
                 "settle_time_s", "ripple")


def write_csv(result: SimResult, path: str | os.PathLike) -> None:
    """Every vehicle's trajectory, long format: one row per (sample, vehicle).

    Columns: t_s, vehicle (0 = leader), x_m, y_m, z_m, vx_m_s, vy_m_s, vz_m_s, yaw_rad,
    ref_x_m, ref_y_m, ref_z_m (the vehicle's position reference: the leader's trajectory,
    a follower's r_i of eq. 5.3).
    """
    S, N, _ = result.pos.shape
    cols = np.empty((S, N, 12))
    cols[:, :, 0] = result.t[:, None]
    cols[:, :, 1] = np.arange(N)[None, :]
    cols[:, :, 2:5] = result.pos
    cols[:, :, 5:8] = result.vel
    cols[:, :, 8] = result.yaw
    cols[:, :, 9:12] = result.ref_pos
    header = "t_s,vehicle,x_m,y_m,z_m,vx_m_s,vy_m_s,vz_m_s,yaw_rad,ref_x_m,ref_y_m,ref_z_m"
    fmt = ["%.3f", "%d"] + ["%.5f"] * 10
    np.savetxt(path, cols.reshape(S * N, 12), delimiter=",", header=header, comments="", fmt=fmt)


def run_formation(scenario: str | os.PathLike | Scenario, ops: str, out_dir: str | os.PathLike,
                  followers: int | None = None, radius: float | None = None, progress: bool = True,
                  plots: bool = True, csv: bool = True, wind=None, controller: str = "pdc", comm=None,
                  k_spacing: float | None = None, starts: str = "auto", plant: str = "nonlinear",
                  vehicle: str | None = None, law: str | None = None, anchor_time_s: float | None = None) -> dict:
    """Fly ``scenario`` (name, path or ``Scenario``) with operating points ``ops``.

    Writes into ``out_dir``: the plots (``plots.plot_all``), ``trajectories.csv``
    (``write_csv``) and ``metrics.json`` (``tsquad_controller.results.write_json``: inf and
    NaN are written as null, so ``settle_time_s: null`` means never settled). Raises
    ``FloatingPointError`` if the flight diverges. Returns the metrics dict (see
    ``formation_metrics``) plus ``case``, ``ops``, ``scenario_file``. ``followers``
    / ``radius`` override the file's n / R (random starts when n changes; ``starts``: where the
    followers start, ``scenario.STARTS``). ``wind``: a
    ``tsquad_dynamics.wind.WindConfig`` (``fleet_sim.simulate``); ``controller``: ``pdc``,
    ``lqr_hover`` or ``pid`` for every vehicle. None flies in still air and
    the metrics are as without it. ``comm``: a ``delay.CommSettings`` (the formation inputs over a
    delayed, lossy network, ``fleet_sim.simulate``); metrics.json then has ``comm``: the settings,
    the modelled neighbour-pose ages {p50, p99} ms and the delivered fraction. ``k_spacing``: the
    spacing spring's gain (beyond the thesis; None: the scenario's, 0 in the thesis files).
    ``plant``: ``nonlinear`` (the default), ``ts`` or ``mujoco`` (the numpy law, stepped on that plant);
    ``vehicle``: a vehicle name or file (``tsquad_dynamics.vehicles``; its ``vehicle.formation_radius_m``
    is the radius unless ``radius`` is given). ``starts="ground"``: from the ground to the ground
    (``scenario.ground_flight``); the formation metrics are then taken from take-off + 5 s to the start of
    the descent, and metrics.json has the take-off and landing figures (``ground_loop.ground_metrics``).
    ``law``:
    the offset law, ``thesis`` or ``anchored`` (docs/formation.md; None: the scenario's ``law``, the
    printed one when the file has none); ``anchor_time_s``: the anchored law's T_a (None: the scenario's).
    ``pdc_i`` followers need the anchored law (ValueError otherwise, ``fleet_sim.simulate``).
    """
    sc = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    veh = None
    if vehicle is not None:
        from tsquad_dynamics.vehicles import load_vehicle
        veh = load_vehicle(vehicle)
        radius = veh.formation_radius if radius is None else radius
    sc = with_overrides(sc, followers=followers, radius=radius, starts=starts)
    if k_spacing is not None:
        from .logic import reshaped
        sc = reshaped(sc, sc, "k_spacing", k_spacing)
    sc = with_law(sc, law, anchor_time_s)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    cl = None
    if controller != "pdc" or plant != "nonlinear" or vehicle is not None:   # pdc_i (docs/integral.md)
        from tsquad_controller.closed_loop import make_closed_loop  # or a baseline, another plant or vehicle
        cl = make_closed_loop(ops, plant=plant, kind=controller, vehicle=vehicle)
    result = simulate(sc, ops, progress=progress, wind=wind, closed_loop=cl, comm=comm)
    metrics = {"case": sc.name, "scenario": sc.name, "ops": str(ops), "scenario_file": sc.path,
               **_metrics(sc, result)}
    for key, value, default in (("controller", controller, "pdc"), ("plant", plant, "nonlinear"),
                                ("vehicle", veh and veh.name, None)):
        if value != default:
            metrics[key] = value
    if wind is not None and wind.enabled:
        metrics["wind"] = {"w20_m_s": wind.w20_m_s, "mean_m_s": list(wind.mean_m_s), "altitude_m": wind.altitude_m,
                           "airspeed_m_s": wind.airspeed, "correlation": wind.correlation, "seed": wind.seed,
                           "drag_model": wind.drag_model, "drag_N_s_m": list(wind.drag_N_s_m),
                           "gusts": len(wind.gusts)}
    if result.comm is not None:
        metrics["comm"] = result.comm
    metrics["sensing_range_m"] = sc.sensing_range
    metrics["k_att"], metrics["k_rep"], metrics["tau"] = sc.k_att, sc.k_rep, sc.tau
    metrics["k_spacing"] = sc.k_spacing
    if sc.law not in (None, "thesis"):
        metrics["law"], metrics["anchor_time_s"] = sc.law, sc.anchor_time_s
    if plots:
        from .plots import plot_all

        metrics["plots"] = [p.name for p in plot_all(result, metrics, out)]
    if csv:
        write_csv(result, out / "trajectories.csv")
    # the writer every experiment uses: inf and NaN become null (settle_time_s: null = never settled)
    write_json(out / "metrics.json", metrics)
    return metrics


def _metrics(sc: Scenario, result: SimResult) -> dict:
    """``formation_metrics`` of the flight; of a ground-to-ground one, over [take-off + 5 s, descent start]
    plus its take-off and landing figures (the real-time factor of the whole flight)."""
    if not sc.from_ground:
        return formation_metrics(result)
    from dataclasses import replace

    from .formation_metrics import WINDOW_START_S
    from .ground_loop import ground_metrics
    keep = result.t < sc.trajectory.landing_start_s
    flight = replace(result, t=result.t[keep], pos=result.pos[keep], vel=result.vel[keep], yaw=result.yaw[keep],
                     ref_pos=result.ref_pos[keep])
    out = formation_metrics(flight, window_start=sc.trajectory.takeoff_s + WINDOW_START_S)
    out["real_time_factor"] = result.real_time_factor
    out.update(ground_metrics(sc, result, result.ground))
    return out


def with_law(sc: Scenario, law: str | None = None, anchor_time_s: float | None = None) -> Scenario:
    """The scenario with another offset law / anchored time constant (None: keep); ConfigError names a bad one."""
    from dataclasses import replace

    from tsquad_msgs_py.params_file import ConfigError

    from .offsets import LAWS
    if law is not None and law not in LAWS:
        raise ConfigError(sc.path, "law", f"must be one of {', '.join(LAWS)}, got {law!r}")
    if anchor_time_s is not None and not (anchor_time_s > 0 and np.isfinite(anchor_time_s)):
        raise ConfigError(sc.path, "anchor_time_s", f"must be > 0, got {anchor_time_s!r}")
    return replace(sc, law=sc.law if law is None else law,
                   anchor_time_s=sc.anchor_time_s if anchor_time_s is None else float(anchor_time_s))


def compare_formation(out_dir: str | os.PathLike, cases=THESIS_CASES, ops_sets=OPS_SETS,
                      progress: bool = False, plots: bool = True, controller: str = "pdc",
                      law: str | None = "thesis") -> list[dict]:
    """The formation table: one row per (case, ops), each with every metric.

    Each run goes to ``out_dir/<case>_<ops>/``. Rows: ``{"case"/"scenario", "ops",
    <TABLE_METRICS>..., ...}`` as returned by ``run_formation``. ``controller`` / ``law``: what every
    flight flies (``tsquad compare``: the thesis's, pdc and the printed law).
    """
    rows = []
    for case in cases:
        for ops in ops_sets:
            m = run_formation(case, ops, Path(out_dir) / f"{case}_{ops}", progress=progress,
                              plots=plots, controller=controller, law=law)
            rows.append(m)
    return rows
