"""controller_node's compiled one-vehicle PDC step and the cached LQR design (issue 13)."""
import dataclasses

import numpy as np
import pytest

from tsquad_controller import kernel, lqr
from tsquad_controller.logic import ControllerLogic
from tsquad_controller.pdc import PDCController


def _states(seed, n=200):
    rng = np.random.default_rng(seed)
    x = rng.normal(size=(n, 12)) * np.array([0.4, 2, 0.4, 2, 2, 2, 3, 2, 3, 2, 3, 2])
    x[:4, 4] = (4.0, -4.0, 3.1, 2 * np.pi + 0.2)[:n]   # yaw far from every centre, wrap paths
    x[n - 1, 0] = x[n - 1, 2] = 1.45                            # the tilt bound of the feed-forward binds
    return x, rng.normal(size=(n, 12))


@pytest.mark.skipif(not kernel.AVAILABLE, reason="numba not installed")
@pytest.mark.parametrize("heading_frame", [False, True])
def test_compiled_one_vehicle_step_equals_the_numpy_law(controller, heading_frame):
    c = PDCController(controller.p, controller.ops, dataclasses.replace(controller.cfg, heading_frame=heading_frame))
    x, ref = _states(7)
    numpy_u = c.control(x, ref)
    assert c.compile_step() is True
    for i in range(len(x)):
        u = c.control_one(x[i], ref[i])
        assert u.shape == (4,)
        assert np.allclose(u, numpy_u[i], rtol=1e-12, atol=1e-12), i


def test_without_the_compiled_step_control_one_is_the_numpy_law(controller):
    c = PDCController(controller.p, controller.ops, controller.cfg)
    c._fast = False                     # as without numba
    x, ref = _states(8, 10)
    for i in range(len(x)):
        assert np.array_equal(c.control_one(x[i], ref[i]), c.control(x[i:i + 1], ref[i:i + 1])[0])


def test_controller_logic_flies_the_one_vehicle_step(controller):
    logic = ControllerLogic(controller, reference_timeout_ns=10**9)
    x, ref = _states(9, 1)
    logic.refs.put(0, ref[0])
    u, holding = logic.command(x[0], 5)
    assert not holding
    assert np.allclose(u, controller.control(x, ref)[0], rtol=1e-12, atol=1e-12)


def test_cached_gains_equal_a_fresh_design(controller, tmp_path, monkeypatch):
    monkeypatch.setenv("TSQUAD_CACHE_DIR", str(tmp_path))
    A, B = controller.ts.A, controller.ts.B
    Q, R = np.diag(controller.cfg.Q), np.diag(controller.cfg.R)
    fresh = lqr.lqr_gains(A, B, Q, R, cache=False)
    first = lqr.lqr_gains(A, B, Q, R)              # designs and stores
    files = list((tmp_path / "lqr").glob("*.npz"))
    assert len(files) == 1 and files[0].stem == lqr.design_key(A, B, Q, R)
    monkeypatch.setattr(lqr, "_design", lambda *a: pytest.fail("designed again instead of loading"))
    cached = lqr.lqr_gains(A, B, Q, R)
    assert np.array_equal(first, fresh) and np.array_equal(cached, fresh)


def test_a_cache_file_that_does_not_solve_the_riccati_equation_is_redesigned(controller, tmp_path, monkeypatch):
    monkeypatch.setenv("TSQUAD_CACHE_DIR", str(tmp_path))
    A, B = controller.ts.A, controller.ts.B
    Q, R = np.diag(controller.cfg.Q), np.diag(controller.cfg.R)
    good = lqr.lqr_gains(A, B, Q, R)
    path = tmp_path / "lqr" / (lqr.design_key(A, B, Q, R) + ".npz")
    with np.load(path) as z:
        K, P = z["K"].copy(), z["P"].copy()
    K.flat[np.abs(K).argmax()] *= 1.001        # a gain that is not R⁻¹BᵀP any more
    np.savez(path, K=K, P=P)
    assert np.array_equal(lqr.lqr_gains(A, B, Q, R), good)
    path.write_bytes(b"not a numpy file")      # and one that does not load at all
    assert np.array_equal(lqr.lqr_gains(A, B, Q, R), good)
    # other weights are another design (another key)
    assert lqr.design_key(A, B, 2 * Q, R) != lqr.design_key(A, B, Q, R)
