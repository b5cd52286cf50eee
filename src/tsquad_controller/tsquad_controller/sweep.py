"""Robustness study (issue 11): Monte-Carlo and grid over uncertainty × disturbance × controller ×
operating-point set, each case one vehicle of one compiled batch (``sweep_kernel.run_batch``).

Design
------
- **Grid** (the heat maps): mass error × turbulence W20 (``sweep.robustness.mass_errors``,
  ``w20_m_s``), ``seeds_per_cell`` Monte-Carlo repetitions per cell; in each repetition the
  nuisances are drawn uniform in ± their range (inertia, arm length, thrust and drag factor)
  and the turbulence, odometry noise and bias are drawn; motor lag and delay are fixed.
  Flown on the default step (``config/experiments.yaml``) and, with a quarter of the
  repetitions, on the sine.
- **Moderate step**: the nominal vehicle (no parameter error, no noise, no lag, no delay) on
  the step in moderate turbulence only, ``seeds_per_cell`` realisations — the thesis's case.
- **Mass stability**: the nominal vehicle in still air at each ``stability_mass_errors``.
- **Nominal**: every controller on the step and the sine with nothing on.

Reproducibility: every case draws from its own ``np.random.default_rng([seed, study, cell, rep])``
— keyed by the case, not by the controller or the batch — so the controllers meet the same
realisations (paired comparison) and a case can be re-flown alone (``case_inputs``).

Criteria (all from ``sweep_kernel.METRICS``, at every 1 kHz sample):
``success``: finite, tilt < ``max_tilt_deg`` throughout, ‖p − p_ref‖ ≤ ``success_band_m`` from
``success_after_s`` to the end. ``settling_time_s``: the 2 % band of each axis's step, worst of
x, y, z, ψ (as ``experiments.step_metrics``). ``settle_10cm_s``: last entry into ‖p − p_ref‖ ≤ 0.1 m.
``tracking_rms_m`` (sine): RMS of ‖p − p_ref‖ after the transient. ``stable`` (mass study):
finite, tilt < ``max_tilt_deg``, final speed < 0.05 m/s and body rates < 0.05 rad/s.
"""
from __future__ import annotations

import math
import os
import time
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from tsquad_dynamics.compiled import pack_params
from tsquad_dynamics.disturbances import load_disturbances
from tsquad_dynamics.model import PSI
from tsquad_dynamics.operating_points import load_operating_points
from tsquad_dynamics.params import QuadParams, load_quad_params
from tsquad_dynamics.uncertainty import ParamErrors, delay_steps, lag_factor
from tsquad_dynamics.wind import W20_PRESETS, WindConfig, n_wind_samples, wind_normals, wind_velocity, with_drag
from tsquad_msgs_py.params_file import ConfigError, load_fields

from . import kernel, sweep_kernel
from .baselines import OFFLINE_CONTROLLERS, PIDGains, lqr_hover_controller, make_controller, pid_constants
from .experiment_config import load_experiment_config
from .names import STUDIES
from .pdc import load_controller_config
from .references import StepReference
from .results import write_csv, write_json

__all__ = [
    "COMBOS", "DT", "SMALL_STEP_M", "STABILITY_DURATION_S", "SweepConfig", "load_sweep_config", "Case", "grid_cases",
    "all_cases", "ODOMETRY_DT", "case_inputs", "metric_settings", "run_batch", "wind_cfg_dt", "derive", "run_study",
    "summarise", "comparison_markdown", "write_plots", "controller_choices"
]


#: the (controller, operating-point set) combinations of the study; the baselines use no set
COMBOS = (("pdc", "original"), ("pdc", "uniform"), ("pdc_i", "original"), ("pdc_i", "uniform"), ("lqr_hover", None),
          ("pid", None))
DT = 1e-3
#: ``sweep_kernel.run_batch``'s ``kind`` of each controller (the hover LQR is the PDC on one model)
_KIND = {"pdc": 0, "lqr_hover": 0, "pid": 1, "pdc_i": 2}
_STUDY_ID = {"grid_step": 1, "grid_sine": 2, "moderate_step": 3, "mass_stability": 4, "nominal": 5,
             "mass_stability_small": 6}
#: the small step of the mass-stability study: 1 m on each axis, yaw held at 0
SMALL_STEP_M = (1.0, 1.0, 1.0)
#: duration of the mass-stability flights, s (long enough for a slow integral mode to settle)
STABILITY_DURATION_S = 20.0


@dataclass(frozen=True)
class SweepConfig:
    """``sweep.robustness.*`` of ``config/disturbances.yaml`` (see the file for units)."""

    seed: int
    duration_s: float
    mass_errors: tuple
    w20_m_s: tuple
    seeds_per_cell: int
    ranges: dict
    mean_wind_m_s: tuple
    odometry_sigma: np.ndarray
    odometry_bias: np.ndarray
    motor_lag_s: float
    delay_s: float
    success_band_m: float
    success_after_s: float
    max_tilt_deg: float
    stability_mass_errors: tuple


def load_sweep_config(path: str | os.PathLike = "disturbances") -> SweepConfig:
    """Read ``sweep.robustness.*``; ``ConfigError`` names file and field."""
    f = load_fields(path)
    k = "sweep.robustness."
    cfg = SweepConfig(
        seed=f.int(k + "seed", lo=0),
        duration_s=f.float(k + "duration_s", positive=True),
        mass_errors=tuple(f.array(k + "mass_errors", (None,))),
        w20_m_s=tuple(f.array(k + "w20_m_s", (None,), nonnegative=True)),
        seeds_per_cell=f.int(k + "seeds_per_cell", lo=1),
        ranges={n: f.float(k + f"{n}_range", nonnegative=True, hi=0.9)
                for n in ("inertia", "arm_length", "thrust_factor", "drag_factor")},
        mean_wind_m_s=tuple(f.array(k + "mean_wind_m_s", (3,))),
        odometry_sigma=f.array(k + "odometry_sigma", (12,), nonnegative=True),
        odometry_bias=f.array(k + "odometry_bias", (12,), nonnegative=True),
        motor_lag_s=f.float(k + "motor_lag_s", nonnegative=True),
        delay_s=f.float(k + "delay_s", nonnegative=True),
        success_band_m=f.float(k + "success_band_m", positive=True),
        success_after_s=f.float(k + "success_after_s", nonnegative=True),
        max_tilt_deg=f.float(k + "max_tilt_deg", positive=True, hi=180.0),
        stability_mass_errors=tuple(f.array(k + "stability_mass_errors", (None,))),
    )
    for name in ("mass_errors", "stability_mass_errors"):
        if any(not (-0.95 <= e <= 10.0) for e in getattr(cfg, name)):
            raise ConfigError(f.path, k + name, "every mass error must lie in [-0.95, 10]")
    if cfg.success_after_s >= cfg.duration_s:
        raise ConfigError(f.path, k + "success_after_s", "must be shorter than duration_s")
    return cfg


@dataclass(frozen=True)
class Case:
    """One case: what the vehicle flies and what disturbs it. ``key`` seeds its draws."""

    study: str
    experiment: str          # step | sine
    mass_error: float
    w20_m_s: float
    key: tuple               # (cell index, repetition)
    nuisances: bool          # draw inertia/arm/thrust/drag errors, odometry noise; lag and delay on
    wind: bool = True


def grid_cases(cfg: SweepConfig, study: str, experiment: str, reps: int) -> list[Case]:
    return [Case(study, experiment, float(me), float(w), (i * len(cfg.w20_m_s) + j, r), True)
            for i, me in enumerate(cfg.mass_errors) for j, w in enumerate(cfg.w20_m_s) for r in range(reps)]


def all_cases(cfg: SweepConfig) -> list[Case]:
    """Every case of the robustness study (flown once per controller combination)."""
    mod = W20_PRESETS["moderate"]
    cases = grid_cases(cfg, "grid_step", "step", cfg.seeds_per_cell)
    cases += grid_cases(cfg, "grid_sine", "sine", max(1, cfg.seeds_per_cell // 4))
    cases += [Case("moderate_step", "step", 0.0, mod, (0, r), False) for r in range(cfg.seeds_per_cell)]
    cases += [Case("mass_stability", "step_long", float(me), 0.0, (i, 0), False, wind=False)
              for i, me in enumerate(cfg.stability_mass_errors)]
    cases += [Case("mass_stability_small", "step_small", float(me), 0.0, (i, 0), False, wind=False)
              for i, me in enumerate(cfg.stability_mass_errors)]
    cases += [Case("nominal", exp, 0.0, 0.0, (0, 0), False, wind=False) for exp in ("step", "sine")]
    return cases


def _draws(case: Case, cfg: SweepConfig, design: QuadParams, wind_cfg: WindConfig, duration_s: float) -> dict:
    """One case's random draws, from its own generator (order fixed: errors, turbulence normals,
    odometry normals), and its plant parameters (Kft = K_w when the wind is on)."""
    rng = np.random.default_rng([cfg.seed, _STUDY_ID[case.study], case.key[0], case.key[1]])
    errs = {"mass": case.mass_error}
    if case.nuisances:
        for n, r in cfg.ranges.items():
            errs[n] = float(rng.uniform(-r, r)) if r > 0 else 0.0
    plant = ParamErrors(**errs).apply(design)
    if case.wind:
        plant = with_drag(plant, wind_cfg.drag_coefficients(plant))
    normals = wind_normals(rng, n_wind_samples(wind_cfg, duration_s))
    z = rng.standard_normal((_n_odometry_samples(duration_s) + 1, 12))
    out = {"errors": errs, "plant": plant, "normals": normals, "noise": None, "bias": None, "lag_a": 0.0,
           "delay": 0, "noise_dt": ODOMETRY_DT}
    if case.nuisances:
        out["noise"], out["bias"] = z[1:] * cfg.odometry_sigma, z[0] * cfg.odometry_bias
        out["lag_a"], out["delay"] = lag_factor(cfg.motor_lag_s, DT), delay_steps(cfg.delay_s, DT)
    return out


ODOMETRY_DT = 0.01      #: odometry noise sample period of the sweep, s (held in between)


def _n_odometry_samples(duration_s: float) -> int:
    return int(math.ceil(duration_s / ODOMETRY_DT - 1e-9)) + 1


def _winds(cases: list[Case], draws: list[dict], wind_cfg: WindConfig, duration_s: float) -> np.ndarray:
    """Wind (N, S, 3) of the cases, the Dryden filters run once over the batch."""
    S = n_wind_samples(wind_cfg, duration_s)
    out = np.zeros((len(cases), S, 3))
    on = [i for i, c in enumerate(cases) if c.wind]
    if on:
        z0 = np.concatenate([draws[i]["normals"][0] for i in on])
        z = np.concatenate([draws[i]["normals"][1] for i in on])
        w, _ = wind_velocity(wind_cfg, duration_s, batch=len(on), w20_m_s=[cases[i].w20_m_s for i in on],
                             normals=(z0, z))
        out[on] = w
    return out


def case_inputs(case: Case, cfg: SweepConfig, design: QuadParams, wind_cfg: WindConfig, duration_s: float) -> dict:
    """Everything one case needs, as ``run_batch`` makes it: ``plant`` params, ``wind`` (S, 3) or
    None, ``wind_dt``, ``noise`` (Sn, 12) or None, ``bias`` (12,), ``noise_dt``, ``lag_a``, ``delay``
    steps, ``errors`` — so a case can be re-flown alone (``sweep_kernel.simulate_reference``)."""
    d = _draws(case, cfg, design, wind_cfg, duration_s)
    d["wind"] = _winds([case], [d], wind_cfg, duration_s)[0] if case.wind else None
    d["wind_dt"] = 1.0 / wind_cfg.rate_hz
    return d


def _reference(experiment: str, exp_cfg, step_duration_s: float | None = None) -> tuple[np.ndarray, float, dict]:
    """(ref (R, 12), duration s, metric settings) of the step (``step_duration_s`` long, default
    the experiment's) or the sine."""
    if experiment in ("step", "step_long", "step_small"):
        run = exp_cfg.step
        r = run.reference if experiment != "step_small" else StepReference(SMALL_STEP_M, 0.0)
        dur = STABILITY_DURATION_S if experiment != "step" else (step_duration_s or run.duration_s)
        return r(0.0)[None], dur, {}
    run = exp_cfg.sine
    t = np.arange(int(round(run.duration_s / DT)) + 1) * DT
    return np.stack([run.reference(tk) for tk in t]), run.duration_s, {"rms_from_s": run.transient_s}


def metric_settings(cfg: SweepConfig, experiment: str, ref: np.ndarray, x0: np.ndarray, rms_from_s: float = 0.0,
                    duration_s: float = 10.0) -> np.ndarray:
    """The ``sweep_kernel.SETTINGS`` array."""
    tol = [-1.0] * 4
    if experiment != "sine":
        r = ref[-1]
        for i, idx in enumerate((6, 8, 10)):
            step = abs(r[idx] - x0[idx])
            tol[i] = 0.02 * step if step > 0 else -1.0
        yaw = abs(r[PSI] - x0[PSI])
        tol[3] = 0.02 * yaw if yaw > 0 else -1.0
    after = min(cfg.success_after_s, duration_s)
    if experiment != "sine":
        rms_from_s = after            # step: RMS of ‖e‖ over the success window
    return np.array([cfg.success_band_m, round(after / DT), 0.1, *tol, round(rms_from_s / DT)], dtype=float)


def run_batch(cases: list[Case], kind: str, ops: str | None, cfg: SweepConfig, design: QuadParams,
              wind_cfg: WindConfig, exp_cfg, ctrl_cfg) -> tuple[dict, float]:
    """Fly ``cases`` (one experiment) with one controller; returns (per-case columns, wall s)."""
    if not sweep_kernel.AVAILABLE:
        raise RuntimeError("the robustness sweep runs on the compiled batch kernel: install numba "
                           "(sweep_kernel.simulate_reference flies one case in numpy)")
    experiment = cases[0].experiment
    if any(c.experiment != experiment for c in cases):
        raise ValueError("a batch flies one experiment")
    ref, duration, extra = _reference(experiment, exp_cfg, cfg.duration_s)
    n_steps = int(round(duration / DT))
    N = len(cases)
    x = np.zeros((N, 12))
    draws = [_draws(c, cfg, design, wind_cfg, duration) for c in cases]
    pp = np.stack([pack_params(d["plant"]) for d in draws])
    wind = _winds(cases, draws, wind_cfg, duration)
    noise = np.zeros((N, _n_odometry_samples(duration), 12))
    bias = np.zeros((N, 12))
    for v, d in enumerate(draws):
        if d["noise"] is not None:
            noise[v], bias[v] = d["noise"], d["bias"]
    lag = np.array([d["lag_a"] for d in draws])
    delay = np.array([d["delay"] for d in draws], dtype=np.int64)
    errs = [d["errors"] for d in draws]
    has_wind = any(c.wind for c in cases)
    has_noise = any(c.nuisances for c in cases)
    opset = load_operating_points(ops or "original")
    ctrl = make_controller(kind, design, opset, ctrl_cfg)
    lin = ctrl if kind != "pid" else lqr_hover_controller(design, ctrl_cfg)   # PID: pdc consts unused
    pdc = kernel.pack(design, design, lin.K, lin.ops.centres, lin.ops.sigmas, lin.cfg.min_cos,
                      lin.cfg.heading_frame)
    pidc = pid_constants(design, PIDGains(), ctrl_cfg.min_cos)
    pdci = kernel.pack_integral(ctrl) if kind == "pdc_i" else kernel.NO_INTEGRAL[:2]
    mset = metric_settings(cfg, experiment, ref, x[0], extra.get("rms_from_s", 0.0), duration)
    mout = np.zeros((N, len(sweep_kernel.METRICS)))
    t0, c0 = time.perf_counter(), time.process_time()
    sweep_kernel.run_batch(x, np.ascontiguousarray(ref), _KIND[kind], pdc, pidc, pack_params(design),
                           pp, wind, int(round(wind_cfg_dt(wind_cfg) / DT)), has_wind, noise,
                           int(round(ODOMETRY_DT / DT)), bias,
                           has_noise,
                           lag, delay, DT, n_steps, mset, mout, pdci)
    wall = time.perf_counter() - t0
    cols = derive(mout, x, n_steps, cfg)
    cols["errors"] = errs
    cols["kernel_cpu_s"] = time.process_time() - c0
    return cols, wall


def wind_cfg_dt(wind_cfg: WindConfig) -> float:
    return 1.0 / wind_cfg.rate_hz


def derive(mout: np.ndarray, x_final: np.ndarray, n_steps: int, cfg: SweepConfig) -> dict:
    """Per-case figures from the kernel's raw metrics (``METRICS`` columns)."""
    M = {name: mout[:, i] for i, name in enumerate(sweep_kernel.METRICS)}
    diverged = M["diverged_step"] >= 0
    last = np.where(diverged[:, None], n_steps, np.stack([M[f"last_out_{a}"] for a in ("x", "y", "z", "psi")], 1))
    per_axis = sweep_kernel.settle_from_last_out(last, n_steps, DT)
    settle = per_axis.max(axis=1)
    tilt_ok = M["min_cos_tilt"] > math.cos(math.radians(cfg.max_tilt_deg))
    success = ~diverged & tilt_ok & (M["max_e_after"] <= cfg.success_band_m)
    speed = np.linalg.norm(x_final[:, [7, 9, 11]], axis=1)
    rates = np.abs(x_final[:, [1, 3, 5]]).max(axis=1)
    stable = ~diverged & tilt_ok & (speed < 0.05) & (rates < 0.05)
    s10 = sweep_kernel.settle_from_last_out(np.where(diverged, n_steps, M["last_out_10cm"]), n_steps, DT)
    with np.errstate(invalid="ignore", divide="ignore"):
        rms = np.where(diverged, np.inf, np.sqrt(M["sum_e2"] / np.maximum(M["n_e2"], 1)))
    return {"success": success, "stable": stable, "diverged": diverged, "settling_time_s": settle,
            "settle_10cm_s": s10, "max_error_after_m": np.where(diverged, np.inf, M["max_e_after"]),
            "tracking_rms_m": rms, "final_error_m": np.where(diverged, np.inf, M["final_e"]),
            "max_tilt_deg": np.degrees(np.arccos(np.clip(M["min_cos_tilt"], -1, 1)))}


def _label(kind: str, ops: str | None) -> str:
    return kind if ops is None else f"{kind}/{ops}"


def run_study(out: str | os.PathLike, study: str = "robustness", config: str | os.PathLike = "disturbances",
              combos=COMBOS, seeds_per_cell: int | None = None, plots: bool = True, progress=None) -> dict:
    """Run the study, write ``cases.csv``, ``metrics.json``, ``comparison.md`` and the plots into
    ``out``; return the summary (what ``metrics.json`` holds)."""
    if study not in STUDIES:
        raise ValueError(f"study must be one of {STUDIES}, got {study!r}")
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cfg = load_sweep_config(config)
    if seeds_per_cell is not None:
        cfg = replace(cfg, seeds_per_cell=int(seeds_per_cell))
    dist = load_disturbances(config)
    wind_cfg = replace(dist.wind, enabled=True, mean_m_s=cfg.mean_wind_m_s)
    design = load_quad_params()
    exp_cfg = load_experiment_config()
    ctrl_cfg = load_controller_config()
    cases = all_cases(cfg)
    groups: dict[tuple, list[int]] = {}
    for i, c in enumerate(cases):
        groups.setdefault((c.experiment,), []).append(i)
    rows = []
    steps_total, wall_total, cpu_total = 0, 0.0, 0.0
    for kind, ops in combos:
        for (experiment,), idx in groups.items():
            batch = [cases[i] for i in idx]
            if progress:
                progress(f"{_label(kind, ops)}: {len(batch)} {experiment} cases")
            cols, wall = run_batch(batch, kind, ops, cfg, design, wind_cfg, exp_cfg, ctrl_cfg)
            dur = _reference(experiment, exp_cfg, cfg.duration_s)[1]
            steps_total += len(batch) * int(round(dur / DT))
            wall_total += wall
            cpu_total += cols.pop("kernel_cpu_s")
            for j, c in enumerate(batch):
                e = cols["errors"][j]
                rows.append({"study": c.study, "controller": kind, "ops": ops or "", "experiment": experiment,
                             "cell": c.key[0], "rep": c.key[1], "mass_error": c.mass_error, "w20_m_s": c.w20_m_s,
                             **{f"{n}_error": e.get(n, 0.0) for n in ("inertia", "arm_length", "thrust_factor",
                                                                       "drag_factor")},
                             **{k: (bool(v[j]) if v.dtype == bool else float(v[j]))
                                for k, v in cols.items() if k != "errors"}})
    header = list(rows[0].keys())
    write_csv(out / "cases.csv", header, ([r[h] for h in header] for r in rows))
    summary = summarise(rows, cfg, combos)
    summary["throughput"] = {"vehicle_steps": steps_total, "kernel_wall_s": wall_total, "kernel_cpu_s": cpu_total,
                             "vehicle_steps_per_s": steps_total / wall_total if wall_total > 0 else None,
                             "vehicle_steps_per_cpu_s": steps_total / cpu_total if cpu_total > 0 else None,
                             "note": "one core, compiled kernel only (case generation excluded); per wall second "
                                     "and per CPU second of this process (the machine is shared)"}
    summary["config"] = {"file": str(config), "seed": cfg.seed, "seeds_per_cell": cfg.seeds_per_cell,
                         "mass_errors": list(cfg.mass_errors), "w20_m_s": list(cfg.w20_m_s),
                         "ranges": cfg.ranges, "motor_lag_s": cfg.motor_lag_s, "delay_s": cfg.delay_s,
                         "success_band_m": cfg.success_band_m, "success_after_s": cfg.success_after_s,
                         "drag_model": wind_cfg.drag_model, "drag_N_s_m": list(wind_cfg.drag_N_s_m),
                         "altitude_m": wind_cfg.altitude_m, "airspeed_m_s": wind_cfg.airspeed,
                         "n_cases": len(rows)}
    (out / "comparison.md").write_text(comparison_markdown(summary))
    if plots:
        summary["plots"] = write_plots(out, rows, cfg, combos)
    write_json(out / "metrics.json", summary)
    return summary


def _sel(rows, **kw):
    return [r for r in rows if all(r[k] == v for k, v in kw.items())]


def summarise(rows: list[dict], cfg: SweepConfig, combos=COMBOS) -> dict:
    """Per-combination figures of the study (the comparison table)."""
    res = {}
    for kind, ops in combos:
        lab = _label(kind, ops)
        sel = dict(controller=kind, ops=ops or "")
        nom_step = _sel(rows, study="nominal", experiment="step", **sel)[0]
        nom_sine = _sel(rows, study="nominal", experiment="sine", **sel)[0]
        grid = _sel(rows, study="grid_step", **sel)
        gsine = _sel(rows, study="grid_sine", **sel)
        mod = _sel(rows, study="moderate_step", **sel)
        def reach(study, sign):
            """The mass error farthest from 0 (on one side) up to which every flight is stable."""
            mass = sorted(_sel(rows, study=study, **sel), key=lambda r: sign * r["mass_error"])
            best = None
            for r in mass:
                if sign * r["mass_error"] < 0:
                    continue
                if not r["stable"]:
                    break
                best = r["mass_error"]
            return best
        mass = sorted(_sel(rows, study="mass_stability", **sel), key=lambda r: r["mass_error"])
        mass_s = sorted(_sel(rows, study="mass_stability_small", **sel), key=lambda r: r["mass_error"])
        s10 = np.array([r["settle_10cm_s"] for r in mod])
        cells = {}
        for r in grid:
            cells.setdefault((r["mass_error"], r["w20_m_s"]), []).append(r)
        res[lab] = {
            "controller": kind, "ops": ops,
            "nominal_step_settling_time_s": nom_step["settling_time_s"],
            "nominal_step_max_tilt_deg": nom_step["max_tilt_deg"],
            "nominal_step_final_error_m": nom_step["final_error_m"],
            "nominal_sine_tracking_rms_m": nom_sine["tracking_rms_m"],
            "success_rate": float(np.mean([r["success"] for r in grid])),
            "n_grid_cases": len(grid),
            "success_rate_moderate": float(np.mean([r["success"] for r in grid
                                                    if r["w20_m_s"] == max(cfg.w20_m_s)])),
            "grid_step_settling_time_median_s": float(np.median([r["settling_time_s"] for r in grid])),
            "grid_sine_tracking_rms_median_m": float(np.median([r["tracking_rms_m"] for r in gsine])),
            "largest_mass_error_stable": reach("mass_stability", 1), "most_negative_mass_error_stable":
            reach("mass_stability", -1),
            "largest_mass_error_stable_small_step": reach("mass_stability_small", 1),
            "most_negative_mass_error_stable_small_step": reach("mass_stability_small", -1),
            "mass_stability": {f"{r['mass_error']:+.2f}": bool(r["stable"]) for r in mass},
            "mass_stability_small_step": {f"{r['mass_error']:+.2f}": bool(r["stable"]) for r in mass_s},
            "mass_stability_final_error_m": {f"{r['mass_error']:+.2f}": r["final_error_m"] for r in mass},
            "moderate_step": {"n": len(mod), "settled_10cm_within_5s": float(np.mean(s10 <= 5.0)),
                              "settle_10cm_median_s": float(np.median(s10)),
                              "settle_10cm_max_s": float(np.max(s10)),
                              "max_error_after_5s_median_m": float(np.median([r["max_error_after_m"] for r in mod])),
                              "max_error_after_5s_max_m": float(np.max([r["max_error_after_m"] for r in mod])),
                              "rms_error_after_5s_median_m": float(np.median([r["tracking_rms_m"] for r in mod])),
                              "diverged": int(sum(r["diverged"] for r in mod))},
            "success_grid": {f"{k[0]:+.2f}/{k[1]:.2f}": float(np.mean([r["success"] for r in v]))
                             for k, v in sorted(cells.items())},
        }
    return {"study": "robustness", "combinations": res}


def _fmt(v, digits=2, scale=1.0):
    if v is None:
        return "none"
    if isinstance(v, float) and not math.isfinite(v):
        return "does not settle"
    return f"{v * scale:.{digits}f}"


def _pct(v) -> str:
    return "none" if v is None else f"{100 * v:+.0f} %"


def _range(lo, hi) -> str:
    return "none" if lo is None or hi is None else f"{100 * lo:+.0f} … {100 * hi:+.0f} %"


def comparison_markdown(summary: dict) -> str:
    c = summary["config"]
    lines = [
        "| controller | ops | step settling [s] | sine tracking RMS [m] | success, ±30 % mass × W20 ≤ moderate "
        "| success at moderate | mass errors stabilised, default step | 1 m step, ψ = 0 "
        "| moderate step: in 10 cm by 5 s | its max ‖e‖ after 5 s, median (worst) [m] |",
        "|" + "---|" * 10]
    for lab, r in summary["combinations"].items():
        m = r["moderate_step"]
        lines.append(
            f"| {r['controller']} | {r['ops'] or '—'} | {_fmt(r['nominal_step_settling_time_s'])} | "
            f"{_fmt(r['nominal_sine_tracking_rms_m'], 4)} | {_fmt(r['success_rate'], 0, 100)} % | "
            f"{_fmt(r['success_rate_moderate'], 0, 100)} % | "
            f"{_range(r['most_negative_mass_error_stable'], r['largest_mass_error_stable'])} | "
            f"{_range(r['most_negative_mass_error_stable_small_step'], r['largest_mass_error_stable_small_step'])} | "
            f"{_fmt(m['settled_10cm_within_5s'], 0, 100)} % of {m['n']} | "
            f"{_fmt(m['max_error_after_5s_median_m'])} ({_fmt(m['max_error_after_5s_max_m'])}) |")
    lines += ["", f"{c['n_cases']} cases; seed {c['seed']}, {c['seeds_per_cell']} per grid cell; success: "
              f"‖p − p_ref‖ ≤ {c['success_band_m']} m from {c['success_after_s']} s on, tilt < 80°; nuisances ± "
              + ", ".join(f"{k} {100 * v:.0f} %" for k, v in c["ranges"].items())
              + f"; motor lag {c['motor_lag_s'] * 1000:.0f} ms, delay {c['delay_s'] * 1000:.0f} ms; drag "
              f"{c['drag_model']} {c['drag_N_s_m']} N·s/m; Dryden at h = {c['altitude_m']} m, V = "
              f"{c['airspeed_m_s']} m/s. Kernel throughput {summary['throughput']['vehicle_steps_per_s']:,.0f} "
              f"vehicle-steps per wall second, {summary['throughput']['vehicle_steps_per_cpu_s']:,.0f} "
              "per CPU second.", ""]
    return "\n".join(lines)


def write_plots(out: Path, rows: list[dict], cfg: SweepConfig, combos=COMBOS) -> list[str]:
    """Heat maps (success rate, median settling time over mass error × W20) and distributions;
    the names of the files written to ``out``."""
    import matplotlib
    matplotlib.use("Agg")

    names = [_heatmap(out, rows, cfg, combos, what, key, fn)
             for what, key, fn in (("success rate", "success", np.mean),
                                   ("median settling time [s]", "settling_time_s", np.median))]
    return names + [_distributions(out, rows, combos)]


def _heat_grid(rows: list[dict], key: str, fn, me: list, ww: list) -> np.ndarray:
    """``fn`` of ``key`` over the cases of each (W20, mass error) cell, (len(ww), len(me)); NaN
    where a cell has no case or a non-finite value (does not settle)."""
    Z = np.full((len(ww), len(me)), np.nan)
    for i, w in enumerate(ww):
        for j, m in enumerate(me):
            v = [float(r[key]) for r in rows if r["w20_m_s"] == w and r["mass_error"] == m]
            if v:
                z = fn(v)
                Z[i, j] = z if math.isfinite(z) else np.nan
    return Z


def _heatmap(out: Path, rows: list[dict], cfg: SweepConfig, combos, what: str, key: str, fn) -> str:
    """``heatmap_<key>.png``: one panel per (controller, ops) of ``_heat_grid`` over the step grid."""
    import matplotlib.pyplot as plt
    me = sorted(set(cfg.mass_errors))
    ww = sorted(set(cfg.w20_m_s))
    fig, axes = plt.subplots(1, len(combos), figsize=(4.2 * len(combos), 3.8), squeeze=False)
    for ax, (kind, ops) in zip(axes[0], combos):
        Z = _heat_grid(_sel(rows, study="grid_step", controller=kind, ops=ops or ""), key, fn, me, ww)
        im = ax.imshow(Z, origin="lower", aspect="auto", cmap="viridis",
                       vmin=0 if key == "success" else None, vmax=1 if key == "success" else None,
                       extent=(-0.5, len(me) - 0.5, -0.5, len(ww) - 0.5))
        ax.set_xticks(range(len(me)), [f"{100 * m:+.0f}" for m in me], fontsize=7)
        ax.set_yticks(range(len(ww)), [f"{w:.1f}" for w in ww], fontsize=7)
        for i in range(len(ww)):
            for j in range(len(me)):
                ax.text(j, i, "∞" if np.isnan(Z[i, j]) else f"{Z[i, j]:.2g}", ha="center", va="center",
                        fontsize=6, color="w")
        ax.set_xlabel("mass error [%]")
        ax.set_ylabel("W20 [m/s] (15.4 = moderate)")
        ax.set_title(_label(kind, ops), fontsize=9)
        fig.colorbar(im, ax=ax, shrink=0.8)
    fig.suptitle(f"Step, {what} (∞: does not settle)", fontsize=10)
    fig.tight_layout()
    name = f"heatmap_{key}.png"
    fig.savefig(out / name, dpi=110)
    plt.close(fig)
    return name


def _distributions(out: Path, rows: list[dict], combos) -> str:
    """``distributions.png``: box plots of the step and sine figures per (controller, ops)."""
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(1, 3, figsize=(13, 3.8))
    for ax, (key, title, study) in zip(axes, (("max_error_after_m", "step: max ‖e‖ after 5 s [m]", "grid_step"),
                                              ("settle_10cm_s", "step: 10 cm settle [s]", "grid_step"),
                                              ("tracking_rms_m", "sine: tracking RMS [m]", "grid_sine"))):
        data, ticks = [], []
        for kind, ops in combos:
            v = np.array([float(r[key]) for r in _sel(rows, study=study, controller=kind, ops=ops or "")])
            fin = np.isfinite(v)
            data.append(np.clip(v[fin], 1e-3, None) if fin.any() else np.array([np.nan]))
            ticks.append(f"{_label(kind, ops)}\n{fin.sum()}/{v.size} finite")
        ax.boxplot(data, showfliers=True)
        ax.set_xticks(range(1, len(ticks) + 1), ticks, fontsize=7)
        ax.set_title(title, fontsize=9)
        if any(np.isfinite(d).any() for d in data):
            ax.set_yscale("log")
        ax.grid(alpha=0.3)
    fig.suptitle("Distributions over the grid (±30 % mass × W20 0..moderate, nuisances drawn); "
                 "cases that never settle / diverge are left out and counted under each box", fontsize=9)
    fig.tight_layout()
    fig.savefig(out / "distributions.png", dpi=110)
    plt.close(fig)
    return "distributions.png"


def controller_choices() -> tuple:
    return OFFLINE_CONTROLLERS
