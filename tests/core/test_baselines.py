"""Baselines (issue 11): the hover LQR is the one-model PDC; the cascaded PID holds hover and
settles the default step; the compiled batch kernel flies both as the numpy path does."""
import control
import numpy as np
import pytest

from tsquad_controller import kernel, sweep_kernel
from tsquad_controller.baselines import (
    PIDController,
    PIDGains,
    hover_operating_points,
    lqr_hover_controller,
    make_controller,
    pid_constants,
)
from tsquad_controller.closed_loop import ClosedLoop
from tsquad_controller.pdc import PDCController, load_controller_config
from tsquad_controller.references import StepReference
from tsquad_dynamics.compiled import pack_params
from tsquad_dynamics.linearize import ts_model
from tsquad_dynamics.operating_points import OperatingPoints, load_operating_points


@pytest.fixture(scope="module")
def cfg():
    return load_controller_config()


def test_hover_lqr_equals_pdc_on_a_one_model_operating_set(params, cfg):
    orig = load_operating_points("original")
    i = int(np.flatnonzero(np.all(orig.centres == 0, axis=1))[0])      # a hover point of Table 3.1
    one = OperatingPoints("one", orig.states[i:i + 1], orig.centres[i:i + 1], orig.sigmas[i:i + 1])
    pdc1 = PDCController(params, one, cfg)
    hov = lqr_hover_controller(params, cfg)
    ts = ts_model(hover_operating_points(), params)
    K, _, _ = control.lqr(ts.A[0], ts.B[0], np.diag(cfg.Q), np.diag(cfg.R))
    np.testing.assert_allclose(hov.K[0], K, rtol=1e-10, atol=1e-12)
    rng = np.random.default_rng(0)
    x = rng.normal(size=(50, 12)) * 0.3
    r = rng.normal(size=(50, 12))
    np.testing.assert_allclose(hov.control(x, r), pdc1.control(x, r), rtol=1e-12, atol=1e-12)
    # the multi-model PDC is not the same law away from hover (the comparison means something)
    assert not np.allclose(PDCController(params, orig, cfg).control(x, r), hov.control(x, r), atol=1e-3)


def test_hover_lqr_compiled_and_numpy_paths_agree(params, cfg):
    hov = lqr_hover_controller(params, cfg)
    a, b = ClosedLoop(hov, backend="numba"), ClosedLoop(hov, backend="numpy")
    x = np.zeros((3, 12))
    x[:, 6] = [0.5, -1.0, 2.0]
    ref = np.zeros((3, 12))
    for _ in range(200):
        xa, xb = a.step(x, ref, 1e-3), b.step(x, ref, 1e-3)
        np.testing.assert_allclose(xa, xb, atol=1e-10)
        x = xa


@pytest.mark.long_sim
def test_pid_holds_hover_from_a_perturbed_start(params, cfg):
    loop = ClosedLoop(PIDController(params, cfg))
    assert loop.backend == "numpy"
    x = np.zeros((2, 12))
    x[0, [0, 2, 4, 6, 8, 10]] = [0.15, -0.1, 0.3, 0.5, -0.4, 0.3]
    x[1, [1, 3, 7, 11]] = [1.0, -0.5, 1.0, -0.5]
    ref = np.zeros((2, 12))
    for _ in range(4000):
        x = loop.step(x, ref, 1e-3)
    assert np.abs(x[:, [6, 8, 10]]).max() < 0.05          # back near the set-point after 4 s
    assert np.abs(x[:, [0, 1, 2, 3, 5]]).max() < 0.01      # level and still
    for x0 in np.array([[0.15, 0, -0.1, 0, 0.3, 0, 0.5, 0, -0.4, 0, 0.3, 0],
                        [0, 1.0, 0, -0.5, 0, 0, 0, 1.0, 0, 0, 0, -0.5]]):
        xf, _ = _batch("pid", params, cfg, 20000, x0, np.zeros((1, 12)))      # the same law compiled, 20 s
        assert np.abs(xf).max() < 2e-3
    with pytest.raises(ValueError, match="numba"):
        ClosedLoop(PIDController(params, cfg), backend="numba")


def _batch(kind, params, cfg, n_steps, x0, ref, wind=None, noise=None, bias=None, lag=0.0, delay=0, plant=None):
    """Fly one vehicle through ``sweep_kernel.run_batch``; returns (final x, metrics row)."""
    plant = plant or params
    ctrl = lqr_hover_controller(params, cfg) if kind == "pid" else make_controller(
        kind, params, load_operating_points("original"), cfg)
    pdc = kernel.pack(params, params, ctrl.K, ctrl.ops.centres, ctrl.ops.sigmas, ctrl.cfg.min_cos,
                      ctrl.cfg.heading_frame)
    pdci = kernel.pack_integral(ctrl) if kind == "pdc_i" else kernel.NO_INTEGRAL[:2]
    x = np.array(x0, float)[None].copy()
    mout = np.zeros((1, len(sweep_kernel.METRICS)))
    has_w, has_n = wind is not None, noise is not None
    wind = np.zeros((1, 1, 3)) if wind is None else wind[None]
    noise = np.zeros((1, 1, 12)) if noise is None else noise[None]
    bias = np.zeros((1, 12)) if bias is None else bias[None]
    mset = np.array([0.3, 0, 0.1, -1, -1, -1, -1, 0], float)
    sweep_kernel.run_batch(x, np.ascontiguousarray(ref), {"pid": 1, "pdc_i": 2}.get(kind, 0), pdc,
                           pid_constants(params, PIDGains(), cfg.min_cos), pack_params(params),
                           pack_params(plant)[None], wind, 10, has_w, noise, 10, bias, has_n,
                           np.array([lag]), np.array([delay], dtype=np.int64), 1e-3, n_steps, mset, mout, pdci)
    return x[0], mout[0]


def test_pid_settles_the_default_step(params, cfg):
    ref = StepReference()
    # the compiled PID (checked against the numpy one below) for the 10 s step
    from tsquad_controller.sweep import derive, load_sweep_config
    x, m = _batch("pid", params, cfg, 10000, np.zeros(12), ref(0.0)[None])
    assert np.linalg.norm(x[[6, 8, 10]] - ref.position) < 0.03
    mset_tol = np.array([0.3, 0, 0.1, 0.06, 0.08, 0.1, 0.02 * np.pi / 3, 0], float)
    xx = np.zeros((1, 12))
    mout = np.zeros((1, len(sweep_kernel.METRICS)))
    hov = lqr_hover_controller(params, cfg)
    sweep_kernel.run_batch(xx, ref(0.0)[None], 1, kernel.pack(params, params, hov.K, hov.ops.centres,
                           hov.ops.sigmas, 0.2), pid_constants(params, PIDGains()), pack_params(params),
                           pack_params(params)[None], np.zeros((1, 1, 3)), 10, False, np.zeros((1, 1, 12)), 10,
                           np.zeros((1, 12)), False, np.zeros(1), np.zeros(1, dtype=np.int64), 1e-3, 10000,
                           mset_tol, mout, kernel.NO_INTEGRAL[:2])
    settle = derive(mout, xx, 10000, load_sweep_config())["settling_time_s"][0]
    assert 0 < settle < 5.0


def test_compiled_pid_and_pdc_match_numpy_with_every_disturbance_on(params, cfg):
    from tsquad_dynamics.uncertainty import ParamErrors
    from tsquad_dynamics.wind import with_drag
    rng = np.random.default_rng(5)
    plant = with_drag(ParamErrors(mass=0.25, inertia=-0.1, thrust_factor=0.05, drag_factor=0.1).apply(params),
                      [0.25, 0.25, 0.3])
    wind = rng.normal(size=(101, 3)) * 2.0
    noise = rng.normal(size=(101, 12)) * 0.01
    bias = rng.normal(size=12) * 0.005
    ref = StepReference()(0.0)[None]
    for kind in ("pid", "pdc", "lqr_hover", "pdc_i"):
        x, _ = _batch(kind, params, cfg, 800, np.zeros(12), ref, wind, noise, bias, lag=0.95, delay=4, plant=plant)
        ctrl = make_controller(kind, params, load_operating_points("original"), cfg)
        traj = sweep_kernel.simulate_reference(ctrl, params, plant, np.zeros(12), ref, 1e-3, 800, wind, 10, noise,
                                               10, bias, 0.95, 4)
        np.testing.assert_allclose(x, traj[-1], atol=1e-9, err_msg=kind)


@pytest.mark.long_sim
def test_hover_lqr_fails_the_60_degree_step_unless_errors_are_rotated_into_the_heading(params, cfg):
    """docs/robustness.md: the single LQR designed at ψ = 0 loses the default step (60° yaw);
    with ``heading_frame`` it settles it in < 5 s, as the PDC does."""
    from dataclasses import replace

    from tsquad_controller.experiment_config import load_experiment_config
    from tsquad_controller.experiments import step_metrics
    from tsquad_controller.simulate import simulate
    run = load_experiment_config().step
    out = {}
    for hf in (False, True):
        loop = ClosedLoop(lqr_hover_controller(params, replace(cfg, heading_frame=hf)))
        tr = simulate(loop, run.reference, np.zeros(12), run.duration_s, run.dt_s)
        out[hf] = step_metrics(tr.t, tr.x[:, 0], run.reference, np.zeros(12), 0.0)
    assert out[False]["settling_time_s"] == float("inf") and out[False]["max_tilt_deg"] > 90
    assert out[True]["settling_time_s"] < 5.0 and out[True]["overshoot_pct"] < 5.0
