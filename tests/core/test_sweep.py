"""The robustness sweep (issue 11): reproducible, agrees with direct simulation, defaults unchanged."""
import csv
import json
from dataclasses import replace

import numpy as np
import pytest

from tsquad_controller import sweep, sweep_kernel
from tsquad_controller.baselines import make_controller
from tsquad_controller.closed_loop import make_closed_loop
from tsquad_controller.experiment_config import load_experiment_config
from tsquad_controller.experiments import step_metrics
from tsquad_controller.pdc import load_controller_config
from tsquad_controller.references import StepReference
from tsquad_controller.simulate import simulate
from tsquad_dynamics.disturbances import load_disturbances
from tsquad_dynamics.operating_points import load_operating_points
from tsquad_dynamics.params import load_quad_params

SMALL = """/**:
  ros__parameters:
    sweep:
      robustness:
        seed: 3
        duration_s: 3.0
        mass_errors: [-0.3, 0.3]
        w20_m_s: [0.0, 15.433]
        seeds_per_cell: 2
        inertia_range: 0.1
        arm_length_range: 0.05
        thrust_factor_range: 0.05
        drag_factor_range: 0.1
        mean_wind_m_s: [1.0, 0.0, 0.0]
        odometry_sigma: [0.0035, 0.0087, 0.0035, 0.0087, 0.0087, 0.0087, 0.01, 0.02, 0.01, 0.02, 0.01, 0.02]
        odometry_bias: [0.0035, 0.0, 0.0035, 0.0, 0.0087, 0.0, 0.01, 0.0, 0.01, 0.0, 0.01, 0.0]
        motor_lag_s: 0.02
        delay_s: 0.005
        success_band_m: 2.5
        success_after_s: 2.0
        max_tilt_deg: 80.0
        stability_mass_errors: [0.0, 0.5]
"""


@pytest.fixture(scope="module")
def small_cfg(tmp_path_factory):
    p = tmp_path_factory.mktemp("sweep") / "small.yaml"
    p.write_text(SMALL)
    return p


def _rows(path):
    with open(path) as fh:
        return list(csv.DictReader(fh))


@pytest.mark.long_sim
def test_sweep_is_reproducible_and_writes_its_outputs(tmp_path, small_cfg):
    combos = (("pdc", "original"), ("pid", None))
    a = sweep.run_study(tmp_path / "a", config=small_cfg, combos=combos, plots=True)
    sweep.run_study(tmp_path / "b", config=small_cfg, combos=combos, plots=False)
    ra, rb = _rows(tmp_path / "a" / "cases.csv"), _rows(tmp_path / "b" / "cases.csv")
    assert ra == rb and len(ra) == 2 * a["config"]["n_cases"] // 2
    for name in ("metrics.json", "comparison.md", "heatmap_success.png", "heatmap_settling_time_s.png",
                 "distributions.png"):
        assert (tmp_path / "a" / name).stat().st_size > 100
    m = json.loads((tmp_path / "a" / "metrics.json").read_text())
    assert set(m["combinations"]) == {"pdc/original", "pid"}
    # paired draws: the two controllers meet the same parameter errors case by case
    pdc = [r for r in ra if r["controller"] == "pdc" and r["study"] == "grid_step"]
    pid = [r for r in ra if r["controller"] == "pid" and r["study"] == "grid_step"]
    assert [r["inertia_error"] for r in pdc] == [r["inertia_error"] for r in pid]
    assert len({r["inertia_error"] for r in pdc}) == len(pdc)        # ... and differ between cases
    # success is not trivially all-or-nothing in this small study (the check can fail)
    assert 0 < np.mean([r["success"] == "True" for r in ra if r["study"] == "grid_step"]) < 1


@pytest.mark.parametrize("kind,mass,w20,rep", [("pdc", 0.3, 15.433, 1), ("pid", -0.3, 15.433, 0),
                                               ("lqr_hover", 0.3, 0.0, 0)])
def test_sweep_success_agrees_with_direct_simulation(small_cfg, kind, mass, w20, rep):
    cfg = sweep.load_sweep_config(small_cfg)
    wind_cfg = replace(load_disturbances(small_cfg).wind, enabled=True, mean_m_s=cfg.mean_wind_m_s)
    p, ctrl_cfg, exp = load_quad_params(), load_controller_config(), load_experiment_config()
    cases = sweep.grid_cases(cfg, "grid_step", "step", cfg.seeds_per_cell)
    cols, _ = sweep.run_batch(cases, kind, "original", cfg, p, wind_cfg, exp, ctrl_cfg)
    i = next(j for j, c in enumerate(cases) if c.mass_error == mass and c.w20_m_s == w20 and c.key[1] == rep)
    # the same case re-made alone and flown by the numpy model functions and controller
    ci = sweep.case_inputs(cases[i], cfg, p, wind_cfg, cfg.duration_s)
    ref = StepReference()(0.0)[None]
    ctrl = make_controller(kind, p, load_operating_points("original"), ctrl_cfg)
    n = int(round(cfg.duration_s / sweep.DT))
    traj = sweep_kernel.simulate_reference(ctrl, p, ci["plant"], np.zeros(12), ref, sweep.DT, n, ci["wind"], 10,
                                           ci["noise"], 10, ci["bias"], ci["lag_a"], ci["delay"])
    err = np.linalg.norm(traj[:, [6, 8, 10]] - ref[0, [6, 8, 10]], axis=1)
    after = int(round(cfg.success_after_s / sweep.DT))
    tilt = np.degrees(np.arccos(np.cos(traj[:, 0]) * np.cos(traj[:, 2]))).max()
    direct = bool(np.isfinite(err).all() and tilt < cfg.max_tilt_deg and err[after:].max() <= cfg.success_band_m)
    assert bool(cols["success"][i]) == direct
    assert cols["max_error_after_m"][i] == pytest.approx(err[after:].max(), rel=1e-6)


def test_defaults_off_give_the_existing_step_metrics():
    assert not load_disturbances().active
    loop = make_closed_loop("original", "nonlinear")
    run = load_experiment_config().step
    tr = simulate(loop, run.reference, np.zeros(12), run.duration_s, run.dt_s)
    m = step_metrics(tr.t, tr.x[:, 0], run.reference, np.zeros(12), 0.0)
    assert m["settling_time_s"] == pytest.approx(4.24, abs=0.006)          # README's 4.24 s
    # the sweep's nominal case (nothing on) is that same flight through the batch kernel
    cfg = replace(sweep.load_sweep_config(), duration_s=run.duration_s)
    case = sweep.Case("nominal", "step", 0.0, 0.0, (0, 0), False, wind=False)
    wind_cfg = replace(load_disturbances().wind, enabled=True)
    cols, _ = sweep.run_batch([case], "pdc", "original", cfg, load_quad_params(), wind_cfg,
                              load_experiment_config(), load_controller_config())
    assert cols["settling_time_s"][0] == pytest.approx(m["settling_time_s"], abs=1e-9)
    assert cols["final_error_m"][0] == pytest.approx(m["final_position_error_m"], rel=1e-6)


def test_bad_sweep_config_names_the_field(tmp_path):
    from tsquad_msgs_py.params_file import ConfigError
    f = tmp_path / "bad.yaml"
    f.write_text(SMALL.replace("seeds_per_cell: 2", "seeds_per_cell: 0"))
    with pytest.raises(ConfigError, match="seeds_per_cell"):
        sweep.load_sweep_config(f)
    f.write_text(SMALL.replace("success_after_s: 2.0", "success_after_s: 5.0"))
    with pytest.raises(ConfigError, match="success_after_s"):
        sweep.load_sweep_config(f)


def test_step_and_sine_commands_take_a_controller(tmp_path):
    from tsquad_bringup.cli import main
    assert main(["step", "--controller", "lqr_hover", "--out", str(tmp_path / "s"), "--target", "0.5,0,1",
                 "--yaw-deg", "0"]) == 0
    m = json.loads((tmp_path / "s" / "metrics.json").read_text())
    assert m["controller"] == "lqr_hover" and m["ops"] == "hover" and m["settling_time_s"] < 5.0
