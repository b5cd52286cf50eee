"""The thesis's chapter 3-4 experiments: validate, step, sine. Each writes plots, CSV and metrics.json.

Each ``*_experiment`` function takes config names and an output folder and returns
the metrics dict it wrote; the ``tsquad`` subcommands and ``tsquad compare`` call them.
"""
from __future__ import annotations

import math
import os
from dataclasses import replace
from pathlib import Path

import numpy as np

from tsquad_dynamics.linearize import ts_model
from tsquad_dynamics.model import POS, PSI, STATE_NAMES, wrap_angle
from tsquad_dynamics.operating_points import load_operating_points
from tsquad_dynamics.params import load_quad_params
from tsquad_dynamics.validate import run_validation

from . import plots
from .closed_loop import make_closed_loop
from .experiment_config import load_experiment_config
from .metrics import max_tilt_deg, overshoot_pct, ripple, rms, settling_time
from .references import StepReference
from .results import write_csv, write_json
from .simulate import simulate

__all__ = [
    "STEP_RIPPLE_FROM_S", "STEP_SETTLED_FROM_S", "validate_experiment", "step_metrics", "step_experiment", "step_plots",
    "sine_experiment"
]


#: the step's ripple is taken from 1 s (the step edge itself excluded), so it measures the
#: wiggles on the transient that section 4.4.4 looks at; ``ripple_settled`` from 6 s
#: (settling < 5 s, plus 1 s) measures what is left once the vehicle has arrived
STEP_RIPPLE_FROM_S = 1.0
STEP_SETTLED_FROM_S = 6.0

_TRAJ_HEADER = ["t_s"] + [f"{n}" for n in STATE_NAMES] + [f"{n}_ref" for n in STATE_NAMES]


def _write_trajectory_csv(path: Path, t: np.ndarray, x: np.ndarray, r: np.ndarray) -> None:
    write_csv(path, _TRAJ_HEADER, (np.concatenate(([tk], xk, rk)) for tk, xk, rk in zip(t, x, r)))


def validate_experiment(ops: str, out: str | os.PathLike, config: str = "experiments") -> dict:
    """PRBS validation (section 3.5): Fig. 3.5/3.8 memberships, Fig. 3.6 inputs, Fig. 3.7/3.9 states."""
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cfg = load_experiment_config(config).validate
    p = load_quad_params()
    opset = load_operating_points(ops)
    run = run_validation(p, ts_model(opset, p), cfg)
    plots.plot_memberships(out / "memberships.png", opset.centres, opset.sigmas,
                           f"Membership functions, {opset.name} operating points (Fig. 3.5/3.8)")
    plots.plot_inputs(out / "prbs_inputs.png", run.t, run.omega,
                      f"PRBS rotor speeds ω_eq(1 ± {cfg.prbs_amplitude}) (Fig. 3.6)")
    plots.plot_states(out / "states.png", run.t, {"nonlinear": run.x_nonlinear, "T-S": run.x_ts},
                      f"Nonlinear vs T-S model under PRBS, {opset.name} set (Fig. 3.7/3.9)")
    header = ["t_s"] + [f"omega{i + 1}" for i in range(4)] + [f"{n}_nl" for n in STATE_NAMES] + \
        [f"{n}_ts" for n in STATE_NAMES]
    write_csv(out / "trajectory.csv", header,
              (np.concatenate(([t], w, a, b)) for t, w, a, b in
               zip(run.t, run.omega, run.x_nonlinear, run.x_ts)))
    metrics = {"experiment": "validate", "ops": opset.name, "duration_s": cfg.duration_s,
               "prbs_bit_s": cfg.prbs_bit_s, "prbs_amplitude": cfg.prbs_amplitude, "seed": cfg.seed,
               "nrmse": run.nrmse, "nrmse_max": run.nrmse_max}
    write_json(out / "metrics.json", metrics)
    return metrics


def step_metrics(t: np.ndarray, x: np.ndarray, ref: StepReference, start: np.ndarray,
                 loop_eig: float) -> dict:
    """Metrics of a step response; ``x`` (T, 12) of one vehicle, ``start`` its initial state."""
    targets = {"x": (POS[0], ref.position[0]), "y": (POS[1], ref.position[1]),
               "z": (POS[2], ref.position[2]), "psi": (PSI, ref.yaw)}
    settle, over = {}, {}
    for name, (i, target) in targets.items():
        y, y0 = x[:, i], start[i]
        if i == PSI:    # yaw: the step the controller takes is the wrapped one
            y = target + wrap_angle(y - target)
            y0 = target - wrap_angle(target - y0)
        if target == y0:
            continue
        settle[name] = settling_time(t, y, target, y0)
        over[name] = overshoot_pct(y, target, y0)
    err = x[:, POS] - np.asarray(ref.position)
    transient = t >= STEP_RIPPLE_FROM_S
    settled = t >= STEP_SETTLED_FROM_S
    return {
        "settling_time_s": max(settle.values()) if settle else 0.0,
        "settling_time_per_axis_s": settle,
        "overshoot_pct": max(over.values()) if over else 0.0,
        "overshoot_per_axis_pct": over,
        "max_tilt_deg": max_tilt_deg(x),
        "final_position_error_m": float(np.linalg.norm(x[-1, POS] - np.asarray(ref.position))),
        "final_yaw_error_deg": float(np.degrees(abs(wrap_angle(x[-1, PSI] - ref.yaw)))),
        "ripple": ripple(t[transient], err[transient]),
        "ripple_settled": ripple(t[settled], err[settled]),
        "closed_loop_max_real_eig": loop_eig,
    }


def _vehicle(vehicle: str | None):
    """The ``Vehicle`` of a name or file (None: the thesis vehicle's defaults, nothing loaded)."""
    if vehicle is None:
        return None
    from tsquad_dynamics.vehicles import load_vehicle
    return load_vehicle(vehicle)


def step_experiment(ops: str, plant: str, out: str | os.PathLike,
                    target: tuple[float, float, float] | None = None, yaw_deg: float | None = None,
                    config: str = "experiments", controller: str = "pdc", vehicle: str | None = None) -> dict:
    """Step response from rest at the origin (section 4.4.1 a / 4.4.2 a): Fig. 4.3/4.4, 4.8/4.9.

    ``controller``: ``pdc`` (eq. 4.5, the thesis), ``lqr_hover`` or ``pid``
    (``tsquad_controller.baselines``, issue 11); the metrics then carry ``controller``.
    ``vehicle``: a vehicle name or file (``tsquad_dynamics.vehicles``): flown and designed for, the
    default target scaled by its ``vehicle.step_scale``; the metrics then carry ``vehicle``.
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    run = load_experiment_config(config).step
    ref = run.reference
    veh = _vehicle(vehicle)
    if veh is not None and veh.step_scale != 1.0:
        ref = replace(ref, position=tuple(veh.step_scale * float(v) for v in ref.position))
    if target is not None:
        ref = replace(ref, position=tuple(float(v) for v in target))
    if yaw_deg is not None:
        ref = replace(ref, yaw=math.radians(yaw_deg))
    loop = make_closed_loop(ops, plant, kind=controller, vehicle=vehicle)
    x0 = np.zeros(12)
    traj = simulate(loop, ref, x0, run.duration_s, run.dt_s)
    t, x, r = traj.t, traj.x[:, 0], traj.x_ref[:, 0]
    name = loop.controller.ops.name
    metrics = {"experiment": "step", "ops": name, "plant": plant, "target_m": list(ref.position),
               "yaw_deg": math.degrees(ref.yaw), "duration_s": run.duration_s, "dt_s": run.dt_s,
               **step_metrics(t, x, ref, x0, loop.controller.closed_loop_max_real_eig)}
    if controller != "pdc":
        metrics["controller"] = controller
    if veh is not None:
        metrics["vehicle"] = veh.name
    step_plots(out, t, x, r, f"{plant} plant, {_what(controller, name)}")
    _write_trajectory_csv(out / "trajectory.csv", t, x, r)
    write_json(out / "metrics.json", metrics)
    return metrics


def step_plots(out: Path, t, x, r, what: str, kind: str = "Step") -> None:
    every = max(1, len(t) // 2000)
    plots.plot_states(out / "states.png", t[::every], {"response": x[::every], "reference": r[::every]},
                      f"{kind} response of the states, {what}")
    plots.plot_path_3d(out / "path3d.png", {"response": x[:, POS], "reference": r[:, POS]},
                       f"{kind} response in 3-D, {what}")


def _what(controller: str, ops_name: str) -> str:
    return f"{ops_name} operating points" if controller == "pdc" else f"{controller} controller"


def sine_experiment(ops: str, plant: str, out: str | os.PathLike, config: str = "experiments",
                    controller: str = "pdc", vehicle: str | None = None) -> dict:
    """Sinusoidal tracking (section 4.4.1 b / 4.4.2 b): Fig. 4.5/4.6, 4.10/4.11.

    ``tracking_rms_m``: RMS of the position error norm after the transient;
    ``ripple``: ``metrics.ripple`` of the position error over the same window. ``vehicle`` as for
    ``step_experiment`` (amplitudes and offsets scaled by its ``vehicle.step_scale``).
    """
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    run = load_experiment_config(config).sine
    ref = run.reference
    veh = _vehicle(vehicle)
    if veh is not None and veh.step_scale != 1.0:
        k = veh.step_scale
        ref = replace(ref, amplitude=tuple(k * a for a in ref.amplitude), offset=tuple(k * c for c in ref.offset))
    loop = make_closed_loop(ops, plant, kind=controller, vehicle=vehicle)
    traj = simulate(loop, ref, np.zeros(12), run.duration_s, run.dt_s)
    t, x, r = traj.t, traj.x[:, 0], traj.x_ref[:, 0]
    keep = t >= run.transient_s
    err = x[keep][:, POS] - r[keep][:, POS]
    name = loop.controller.ops.name
    metrics = {"experiment": "sine", "ops": name, "plant": plant,
               "amplitude_m": list(ref.amplitude), "omega_rad_s": list(ref.omega),
               "phase_rad": list(ref.phase), "offset_m": list(ref.offset),
               "duration_s": run.duration_s, "transient_s": run.transient_s,
               "tracking_rms_m": rms(np.linalg.norm(err, axis=1)),
               "tracking_max_m": float(np.linalg.norm(err, axis=1).max()),
               "ripple": ripple(t[keep], err),
               "max_tilt_deg": max_tilt_deg(x),
               "closed_loop_max_real_eig": loop.controller.closed_loop_max_real_eig}
    if controller != "pdc":
        metrics["controller"] = controller
    if veh is not None:
        metrics["vehicle"] = veh.name
    step_plots(out, t, x, r, f"{plant} plant, {_what(controller, name)}", kind="Sine")
    _write_trajectory_csv(out / "trajectory.csv", t, x, r)
    write_json(out / "metrics.json", metrics)
    return metrics
