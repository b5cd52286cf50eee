"""PDC with integral action, ``pdc_i`` (docs/integral.md): the augmented design, its refusal of bad
weights, zero offset under a mass error, anti-windup, bumpless switch-on, compiled = numpy."""
from dataclasses import replace

import numpy as np
import pytest

from tsquad_controller import kernel
from tsquad_controller.closed_loop import ClosedLoop
from tsquad_controller.pdc import PDCController, load_controller_config
from tsquad_controller.pdc_integral import INTEGRATED, PDCIController, augment, integral_design_reason
from tsquad_dynamics.model import PSI, X, Z, rotor_speeds_sq
from tsquad_dynamics.operating_points import load_operating_points
from tsquad_msgs_py.params_file import ConfigError

needs_numba = pytest.mark.skipif(not kernel.AVAILABLE, reason="numba not installed")


@pytest.fixture(scope="module")
def cfg():
    return load_controller_config()


@pytest.fixture(scope="module", params=["original", "uniform"])
def pdci(request, params, cfg):
    return PDCIController(params, load_operating_points(request.param), cfg)


def _with_integral(cfg, **kw):
    return replace(cfg, integral=replace(cfg.integral, **{k: np.asarray(v, float) if isinstance(v, list) else v
                                                          for k, v in kw.items()}))


def test_augmented_design_shapes_and_every_local_loop_is_hurwitz(pdci):
    M = pdci.ops.size
    A_aug, B_aug = augment(pdci.ts.A, pdci.ts.B)
    assert A_aug.shape == (M, 16, 16) and B_aug.shape == (M, 16, 4)
    assert pdci.K.shape == (M, 4, 12) and pdci.K_int.shape == (M, 4, 4) and pdci.K_aug.shape == (M, 4, 16)
    # eq. I1: the integral rows pick x, y, z, ψ and nothing else; B does not reach them
    rows = np.zeros((4, 12))
    rows[np.arange(4), list(INTEGRATED)] = 1.0
    np.testing.assert_array_equal(A_aug[:, 12:, :12], np.broadcast_to(rows, (M, 4, 12)))
    assert not A_aug[:, :, 12:].any() and not B_aug[:, 12:].any()
    for i in range(M):
        eig = np.linalg.eigvals(A_aug[i] - B_aug[i] @ pdci.K_aug[i])
        assert eig.real.max() < 0, f"model {i + 1}"
    assert pdci.closed_loop_max_real_eig < 0


def test_gains_solve_the_augmented_riccati_equation(pdci):
    from scipy.linalg import solve_continuous_are
    A_aug, B_aug = augment(pdci.ts.A, pdci.ts.B)
    ic = pdci.cfg.integral
    Q, R = np.diag(np.concatenate([ic.state_Q, ic.Q])), np.diag(ic.R)
    for i in (0, pdci.ops.size - 1):
        P = solve_continuous_are(A_aug[i], B_aug[i], Q, R)
        np.testing.assert_allclose(np.linalg.solve(R, B_aug[i].T @ P), pdci.K_aug[i], rtol=1e-6, atol=1e-6)


@pytest.mark.parametrize("weights", [[1e4, 1e4, 1e4, 0.0], [0.0, 1e4, 1e4, 10.0]])
def test_integral_weights_with_no_stabilising_gain_are_refused_by_name(params, cfg, weights):
    """A zero weight leaves that integrator's mode (eigenvalue 0) unseen by the cost: no stabilising
    LQR gain exists, and the error names controller.integral.Q_diag (the 12-state weights are fine)."""
    bad = _with_integral(cfg, Q=weights)
    ops = load_operating_points("original")
    with pytest.raises(ConfigError, match=r"controller\.integral\.Q_diag.*no stabilising"):
        PDCIController(params, ops, bad)
    from tsquad_dynamics.linearize import ts_model
    assert integral_design_reason(ts_model(ops, params), bad)[0] == "controller.integral.Q_diag"
    assert integral_design_reason(ts_model(ops, params), cfg) is None


def test_bad_integral_settings_in_the_file_are_refused_naming_file_and_field(tmp_path):
    text = ("/**:\n  ros__parameters:\n    controller:\n      Q_diag: [10, 0.5, 10, 0.5, 50, 1, 6, 5, 6, 5, "
            "6, 5]\n      R_diag: [1, 2, 2, 1000]\n      integral:\n        Q_diag: [1, 1, 1]\n")
    p = tmp_path / "c.yaml"
    p.write_text(text)
    with pytest.raises(ConfigError, match=r"c\.yaml.*controller\.integral\.Q_diag.*shape 4"):
        load_controller_config(p)
    p.write_text(text.replace("Q_diag: [1, 1, 1]", "limit: [1, 1, 0, 1]"))
    with pytest.raises(ConfigError, match=r"controller\.integral\.limit"):
        load_controller_config(p)


def _hover_flight(ctrl, plant, seconds, x0=None):
    cl = ClosedLoop(ctrl, plant_params=plant)
    x = np.zeros((1, 12)) if x0 is None else np.array(x0, float)[None]
    ref = np.zeros((1, 12))
    for _ in range(int(seconds * 1000)):
        x = cl.step(x, ref, 1e-3)
    return x[0]


@needs_numba
def test_a_constant_mass_error_leaves_no_offset_with_integral_action(params, cfg):
    """+20 % mass at hover: the PDC settles Δm g / K_z below the reference (the blended z-gain of its
    u1 row), the PDC with integral action at the reference, its integral supplying Δm g of thrust."""
    ops = load_operating_points("original")
    heavy = replace(params, m=1.2 * params.m)
    dmg = 0.2 * params.m * params.g
    pdc = PDCController(params, ops, cfg)
    x = _hover_flight(pdc, heavy, 15.0)
    mu = pdc.memberships(np.zeros((1, 12)))[0]
    k_z = mu @ pdc.K[:, 0, Z]
    assert x[Z] == pytest.approx(-dmg / k_z, rel=0.02)
    assert abs(x[Z]) > 0.05                                 # the offset is there to be removed
    pi = PDCIController(params, ops, cfg)
    x = _hover_flight(pi, heavy, 15.0)
    assert abs(x[Z]) < 1e-3 and np.abs(x[[6, 8]]).max() < 1e-3
    k_qz = mu @ pi.K_int[:, 0, 2]
    assert -k_qz * pi.state[0, 2] == pytest.approx(dmg, rel=0.01)


def test_no_integration_while_a_rotor_saturates(params, cfg):
    """Eq. I5: a command whose rotor speeds leave [0, ω_max²] (here a 6 m/s sink: u1 beyond four
    rotors at ω_max) leaves q unchanged; the same error without the sink integrates Δt·ē."""
    ctrl = PDCIController(params, load_operating_points("original"), cfg)
    x = np.zeros((1, 12))
    x[0, [X, Z]] = (0.1, -0.1)
    ref = np.zeros((1, 12))
    ctrl.reset()
    u = ctrl.control(x, ref)
    assert not ctrl.saturates(u)[0]
    np.testing.assert_allclose(ctrl.state[0, :4], 1e-3 * np.array([0.1, 0.0, -0.1, 0.0]), atol=1e-15)
    sink = x.copy()
    sink[0, 11] = -6.0
    ctrl.reset()
    u = ctrl.control(sink, ref)
    w2 = rotor_speeds_sq(u, params)
    assert (w2 > params.omega_max ** 2).any()
    np.testing.assert_array_equal(ctrl.state[0, :4], 0.0)


def test_an_integral_at_its_clamp_is_held_there_and_flagged(params, cfg):
    ctrl = PDCIController(params, load_operating_points("original"), _with_integral(cfg, limit=[1e-4, 1.0, 1.0, 1.0]))
    x = np.zeros((1, 12))
    x[0, X] = 0.1
    for _ in range(3):
        ctrl.control(x, np.zeros((1, 12)))
    assert ctrl.state[0, 0] == 1e-4 and ctrl.state[0, 4] == 1.0          # clamped, flagged
    assert ctrl.state[0, 5:].sum() == 0.0


def test_no_integration_beyond_the_zone(params, cfg):
    ctrl = PDCIController(params, load_operating_points("original"), cfg)
    x = np.zeros((1, 12))
    x[0, X] = 1.5 * ctrl.zone
    ctrl.control(x, np.zeros((1, 12)))
    np.testing.assert_array_equal(ctrl.state[0, :4], 0.0)


@needs_numba
def test_bumpless_switch_on_in_flight(params, cfg):
    """Fly the PDC half-way into the default step, then switch to pdc_i with ``bumpless_start``: the
    first pdc_i command equals the PDC's at that state (bound: ‖Σμ K_q‖ times what the clamp cut, 0
    here, plus rounding), where a switch with q = 0 would jump by ‖(K̄_pdc − K̄_i) ē‖ (> 0.1 here).
    With a clamp too small for the needed q the jump is within that bound."""
    from tsquad_controller.references import StepReference
    ops = load_operating_points("original")
    pdc = PDCController(params, ops, cfg)
    cl = ClosedLoop(pdc)
    ref = StepReference()(0.0)[None]
    x = np.zeros((1, 12))
    for _ in range(2500):
        x = cl.step(x, ref, 1e-3)
    x[0, [X, 8, Z]] = ref[0, [X, 8, Z]] + (0.1, -0.08, 0.05)        # inside the zone, moving
    u_pdc = pdc.control(x, ref)
    pi = PDCIController(params, ops, cfg)
    cold = pi.command(x, ref)[0]
    assert np.abs(cold - u_pdc).max() > 0.1
    warm = pi.bumpless_start(x, ref, u_pdc)
    np.testing.assert_allclose(warm, u_pdc, atol=1e-9)
    np.testing.assert_allclose(pi.control(x, ref), u_pdc, atol=1e-9)   # control() gives it, then integrates
    small = PDCIController(params, ops, _with_integral(cfg, limit=[1e-4] * 4))
    u0 = small.command(x, ref)[0][0]                                   # q = 0
    got = small.bumpless_start(x, ref, u_pdc)
    kq = small.blended_integral_gain(x)[0]
    q_star = np.linalg.pinv(kq) @ (u0 - u_pdc[0])                      # the q that would match exactly
    bound = np.linalg.norm(kq, 2) * np.linalg.norm(q_star - np.clip(q_star, -1e-4, 1e-4))
    assert 0 < np.linalg.norm(got[0] - u_pdc[0]) <= bound * (1 + 1e-9) + 1e-9


@needs_numba
@pytest.mark.parametrize("heading", [True, False])
def test_compiled_law_equals_the_numpy_law(params, cfg, heading):
    """``kernel.pdci_step`` / ``step_fleet_i`` against ``PDCIController.control`` + the numpy RK4: one
    step from random states and integrals to 1e-12, and 400 steps of a fleet to 1e-10."""
    ops = load_operating_points("original")
    c_np = PDCIController(params, ops, _with_integral(cfg, heading_frame=heading))
    c_nb = PDCIController(params, ops, _with_integral(cfg, heading_frame=heading))
    rng = np.random.default_rng(7)
    n = 16
    x = rng.normal(size=(n, 12)) * np.array([0.3, 1, 0.3, 1, 2, 1, 0.4, 1, 0.4, 1, 0.4, 1])
    x[:2, PSI] = (4.0, -3.5)
    ref = rng.normal(size=(n, 12)) * 0.2
    q0 = np.zeros((n, 8))
    q0[:, :4] = rng.normal(size=(n, 4)) * 0.01
    c_np.state, c_nb.state = q0.copy(), q0.copy()
    u_np = c_np.control(x, ref)
    one = kernel.OneVehiclePDCI(c_nb)
    for v in range(n):
        c_nb.state = q0[v:v + 1].copy()
        np.testing.assert_allclose(one(x[v], ref[v]), u_np[v], atol=1e-12, rtol=0)
        np.testing.assert_allclose(c_nb.state[0], c_np.state[v], atol=1e-15, rtol=0)
    fast, slow = ClosedLoop(c_nb, backend="numba"), ClosedLoop(c_np, backend="numpy")
    c_np.state, c_nb.state = q0.copy(), q0.copy()
    a, b = x.copy(), x.copy()
    for _ in range(400):
        a, b = fast.step(a, ref, 1e-3), slow.step(b, ref, 1e-3)
    np.testing.assert_allclose(a, b, atol=1e-10, rtol=0)
    np.testing.assert_allclose(c_nb.state, c_np.state, atol=1e-12, rtol=0)
