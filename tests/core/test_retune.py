"""Live Q/R retuning of the controller: the quick refusal (PBH tests) agrees with the LQR design,
and a redesign off the control path hands over a whole new controller."""
import numpy as np
import pytest

from tsquad_controller.logic import GainRedesign
from tsquad_controller.lqr import lqr_unsolvable_reason
from tsquad_controller.pdc import ControllerConfig, PDCController, load_controller_config
from tsquad_dynamics.operating_points import load_operating_points
from tsquad_dynamics.params import load_quad_params
from tsquad_msgs_py.params_file import ConfigError


@pytest.fixture(scope="module")
def ctrl():
    return PDCController(load_quad_params(), load_operating_points("original"), load_controller_config())


def test_the_project_weights_are_solvable(ctrl):
    assert lqr_unsolvable_reason(ctrl.ts.A, ctrl.ts.B, np.diag(ctrl.cfg.Q), np.diag(ctrl.cfg.R)) is None


@pytest.mark.parametrize("state", [6, 8, 10, 4])     # x, y, z, ψ: integrators of A_i at eigenvalue 0
def test_no_weight_on_an_integrator_is_refused_and_the_design_agrees(ctrl, state):
    Q = np.array(ctrl.cfg.Q, dtype=float)
    Q[state] = 0.0
    why = lqr_unsolvable_reason(ctrl.ts.A, ctrl.ts.B, np.diag(Q), np.diag(ctrl.cfg.R))
    assert why is not None and "no weight" in why and "eigenvalue 0" in why
    with pytest.raises(ConfigError):                  # the full design finds no stabilising gain either
        PDCController(ctrl.p, ctrl.ops, ControllerConfig(Q=Q, R=np.asarray(ctrl.cfg.R)))


def test_a_velocity_weight_of_zero_is_still_solvable(ctrl):
    # ẋ is seen through x (the integrator chain), so Q_ẋ = 0 keeps (Q^1/2, A) detectable
    Q = np.array(ctrl.cfg.Q, dtype=float)
    Q[7] = 0.0
    assert lqr_unsolvable_reason(ctrl.ts.A, ctrl.ts.B, np.diag(Q), np.diag(ctrl.cfg.R)) is None
    assert PDCController(ctrl.p, ctrl.ops, ControllerConfig(Q=Q, R=np.asarray(ctrl.cfg.R))).closed_loop_max_real_eig < 0


def test_r_must_be_positive_definite(ctrl):
    R = np.array(ctrl.cfg.R, dtype=float)
    R[3] = 0.0
    assert "positive definite" in lqr_unsolvable_reason(ctrl.ts.A, ctrl.ts.B, np.diag(ctrl.cfg.Q), np.diag(R))


def test_redesign_hands_over_a_whole_controller(ctrl):
    heavier = ControllerConfig(Q=np.asarray(ctrl.cfg.Q), R=4.0 * np.asarray(ctrl.cfg.R))
    r = GainRedesign()
    assert r.poll() is None and not r.busy
    assert r.reason(ctrl, heavier) is None
    r.start(ctrl, heavier)
    r._thread.join(timeout=60)                       # the worker's end is the event to wait for
    new, error = r.poll()
    assert error is None and new is not ctrl and r.poll() is None
    np.testing.assert_array_equal(new.cfg.R, 4.0 * np.asarray(ctrl.cfg.R))
    assert new.closed_loop_max_real_eig < 0
    assert np.abs(new.K).max() < np.abs(ctrl.K).max()   # a 4x heavier R gives smaller gains
