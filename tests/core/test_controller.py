"""PDC–LQR controller (docs/readings.md §4): Hurwitz local loops, thesis step and sine targets."""
import numpy as np
import pytest

from tsquad_controller import kernel
from tsquad_controller.closed_loop import ClosedLoop
from tsquad_controller.experiment_config import load_experiment_config
from tsquad_controller.experiments import step_metrics
from tsquad_controller.pdc import tracking_error, wrap_angle
from tsquad_controller.references import StepReference
from tsquad_controller.simulate import simulate
from tsquad_dynamics.model import POS, f, hover_input


def test_every_local_closed_loop_is_hurwitz(controller):
    A, B, K = controller.ts.A, controller.ts.B, controller.K
    for i in range(A.shape[0]):
        eig = np.linalg.eigvals(A[i] - B[i] @ K[i])
        assert eig.real.max() < 0, f"model {i + 1}"
    assert controller.closed_loop_max_real_eig < 0


def test_gains_solve_the_riccati_equation(controller):
    # K_i = R⁻¹ B_iᵀ P_i with P_i from eq. 4.11 (scipy as an independent reference)
    from scipy.linalg import solve_continuous_are
    Q, R = np.diag(controller.cfg.Q), np.diag(controller.cfg.R)
    for i in range(controller.ts.A.shape[0]):
        P = solve_continuous_are(controller.ts.A[i], controller.ts.B[i], Q, R)
        K = np.linalg.solve(R, controller.ts.B[i].T @ P)
        assert np.allclose(K, controller.K[i], rtol=1e-6, atol=1e-8)


def test_at_reference_the_law_gives_the_feed_forward(controller):
    x = np.zeros((1, 12))
    x[0, [6, 8, 10, 4]] = (1, 2, 3, 0.4)
    u = controller.control(x, x.copy())
    assert np.allclose(u, hover_input(x, controller.p))
    assert np.abs(f(x, u, controller.p)).max() < 1e-12


def test_yaw_error_is_wrapped():
    assert np.isclose(wrap_angle(2 * np.pi - 0.1), -0.1)
    assert np.isclose(wrap_angle(np.pi), np.pi) and np.isclose(wrap_angle(-np.pi), np.pi)
    e = tracking_error(np.array([[0, 0, 0, 0, 3.0, 0, 0, 0, 0, 0, 0, 0]]),
                       np.array([[0, 0, 0, 0, -3.0, 0, 0, 0, 0, 0, 0, 0]]))
    assert np.isclose(e[0, 4], 6.0 - 2 * np.pi)


@pytest.mark.skipif(not kernel.AVAILABLE, reason="numba not installed")
def test_compiled_step_equals_numpy_reference(controller):
    rng = np.random.default_rng(4)
    x = rng.normal(size=(64, 12)) * np.array([0.4, 2, 0.4, 2, 2, 2, 3, 2, 3, 2, 3, 2])
    x[:3, 4] = (4.0, -4.0, 3.1)          # yaw far from every centre, wrap paths
    ref = rng.normal(size=(64, 12))
    dist = rng.normal(size=(64, 3)) * 0.2
    fast = ClosedLoop(controller, backend="numba")
    slow = ClosedLoop(controller, backend="numpy")
    for dt in (1e-3, 2e-2):
        a = fast.step(x, ref, dt, disturbance=dist)
        b = slow.step(x, ref, dt, disturbance=dist)
        assert np.allclose(a, b, rtol=1e-12, atol=1e-12)


@pytest.fixture(scope="module")
def experiment_config():
    return load_experiment_config()


def test_default_step_settles_under_5s_on_the_nonlinear_plant(controller, experiment_config):
    run = experiment_config.step
    ref = run.reference
    assert ref.position == (3.0, 4.0, 5.0) and np.isclose(ref.yaw, np.pi / 3)
    traj = simulate(ClosedLoop(controller, "nonlinear"), ref, np.zeros(12), run.duration_s, run.dt_s)
    m = step_metrics(traj.t, traj.x[:, 0], ref, np.zeros(12), controller.closed_loop_max_real_eig)
    assert m["settling_time_s"] < 5.0
    assert m["final_position_error_m"] < 0.01
    assert m["overshoot_pct"] < 20.0


def test_sine_tracking_error_is_bounded(controller, experiment_config):
    run = experiment_config.sine
    traj = simulate(ClosedLoop(controller, "nonlinear"), run.reference, np.zeros(12), 20.0, 2e-3,
                    record_every=5)
    keep = traj.t >= run.transient_s
    err = np.linalg.norm(traj.x[keep, 0][:, POS] - traj.x_ref[keep, 0][:, POS], axis=1)
    # A ≤ 1 m at 0.5 rad/s: the loop must follow within 15 cm, not merely stay stable
    assert err.max() < 0.15
    amplitude = np.ptp(traj.x[keep, 0][:, POS], axis=0)
    assert np.all(amplitude > 0.8 * 2 * np.asarray(run.reference.amplitude))


def test_step_on_the_ts_plant_with_original_set_settles(params):
    from tsquad_controller.closed_loop import make_closed_loop
    loop = make_closed_loop("original", "ts")
    ref = StepReference()
    traj = simulate(loop, ref, np.zeros(12), 8.0, 2e-3, record_every=5)
    m = step_metrics(traj.t, traj.x[:, 0], ref, np.zeros(12), 0.0)
    assert m["settling_time_s"] < 5.0


def _with(controller, **changes):
    import dataclasses

    from tsquad_controller.pdc import PDCController
    return PDCController(controller.p, controller.ops, dataclasses.replace(controller.cfg, **changes))


@pytest.mark.skipif(not kernel.AVAILABLE, reason="numba not installed")
def test_compiled_heading_frame_equals_numpy(controller):
    c = _with(controller, heading_frame=True)
    rng = np.random.default_rng(5)
    x = rng.normal(size=(64, 12))
    x[:, 4] *= 3.0
    ref = rng.normal(size=(64, 12))
    a = ClosedLoop(c, backend="numba").step(x, ref, 1e-3)
    b = ClosedLoop(c, backend="numpy").step(x, ref, 1e-3)
    assert np.allclose(a, b, rtol=1e-12, atol=1e-12)
    # one vehicle as a (12,) vector: both backends accept it
    one = ClosedLoop(c).step(x[0], ref[0], 1e-3)
    assert one.shape == (12,) and np.allclose(one, b[0], atol=1e-12)


def test_memberships_see_the_wrapped_heading(controller):
    x = np.zeros((3, 12))
    x[:, 4] = (0.3, 0.3 + 2 * np.pi, 0.3 - 4 * np.pi)
    mu = controller.memberships(x)
    assert np.allclose(mu[1], mu[0]) and np.allclose(mu[2], mu[0])
    assert np.allclose(controller.control(x, np.zeros((3, 12)))[1:], controller.control(x, np.zeros((3, 12)))[0])


def test_heading_beyond_the_models_needs_the_heading_frame(controller):
    """Eq. 4.5's gains are designed at ψ_i ∈ [−60°, 60°]: at 180° the blended loop is unstable
    (the x/y rows of A rotate with ψ); rotating the errors into each model's frame fixes it."""
    ref = StepReference((1.0, 0.0, 0.0), np.pi)
    x0 = np.zeros(12)
    x0[4] = np.pi                       # already facing the target heading
    plain = ClosedLoop(controller)
    try:
        traj = simulate(plain, ref, x0, 8.0, 2e-3, record_every=10)
        err = np.linalg.norm(traj.x[-1, 0, [6, 8, 10]] - (1.0, 0.0, 0.0))
    except FloatingPointError:
        err = np.inf
    assert err > 1.0
    fixed = ClosedLoop(_with(controller, heading_frame=True))
    traj = simulate(fixed, ref, x0, 8.0, 2e-3, record_every=10)
    m = step_metrics(traj.t, traj.x[:, 0], ref, x0, 0.0)
    assert m["settling_time_s"] < 5.0 and m["final_position_error_m"] < 0.01


def test_yaw_settling_uses_the_wrapped_step(controller):
    ref = StepReference((3.0, 4.0, 5.0), np.radians(300.0))      # = −60°: a 60° turn, not 300°
    traj = simulate(ClosedLoop(controller), ref, np.zeros(12), 10.0, 1e-3, record_every=5)
    m = step_metrics(traj.t, traj.x[:, 0], ref, np.zeros(12), 0.0)
    assert m["settling_time_s"] < 5.0
    assert np.isclose(traj.x[-1, 0, 4], -np.pi / 3, atol=1e-3)


def test_unstabilisable_weights_name_the_field(controller):
    from tsquad_msgs_py.params_file import ConfigError
    with pytest.raises(ConfigError, match="controller.Q_diag"):
        _with(controller, Q=np.zeros(12), source="cfg.yaml")
