"""Exact linearisation (docs/readings.md §3): Jacobians vs finite differences, affine local models."""
import numpy as np
import pytest

from tsquad_dynamics.linearize import jacobians, local_models, operating_input
from tsquad_dynamics.model import f, f_smooth


def _fd(fun, x0, h=1e-6):
    cols = []
    for k in range(x0.size):
        e = np.zeros_like(x0)
        e[k] = h
        cols.append((fun(x0 + e) - fun(x0 - e)) / (2 * h))
    return np.stack(cols, axis=-1)


def test_jacobians_match_finite_differences(params, ops):
    u0 = operating_input(ops.states, params)
    for i in range(ops.size):
        x0, ui = ops.states[i], u0[i]
        A, B = jacobians(x0, ui, params)
        A_fd = _fd(lambda x: f_smooth(x, ui, params), x0)
        B_fd = _fd(lambda u: f_smooth(x0, u, params), ui)
        assert np.allclose(A, A_fd, rtol=1e-6, atol=1e-6), f"A_{i + 1}"
        assert np.allclose(B, B_fd, rtol=1e-6, atol=1e-6), f"B_{i + 1}"


def test_gyroscopic_term_is_in_B_where_rates_are_nonzero(params, ops):
    # Ω_r depends on u4; with θ̇ ≠ 0 at an operating point, ∂φ̈/∂u4 ≠ 0 (dropped by eq. 3.11)
    A, B, _ = local_models(ops, params)
    moving = np.flatnonzero(ops.states[:, 3] != 0)
    assert moving.size > 0
    assert np.all(np.abs(B[moving, 1, 3]) > 0)
    still = np.flatnonzero((ops.states[:, 1] == 0) & (ops.states[:, 3] == 0))
    assert np.all(B[still, 1, 3] == 0)


def test_local_affine_model_is_exact_at_its_point(params, ops):
    A, B, d = local_models(ops, params)
    u0 = operating_input(ops.states, params)
    for i in range(ops.size):
        x0, ui = ops.states[i], u0[i]
        local = lambda x, u: A[i] @ x + B[i] @ u + d[i]  # noqa: E731
        # value: the saturated plant too, since u_i is inside the rotor limits
        assert np.allclose(local(x0, ui), f(x0, ui, params), atol=1e-10)
        # Jacobian: the affine model's is A_i, B_i by construction; compare with the plant's
        assert np.allclose(_fd(lambda x: f(x, ui, params), x0), A[i], atol=1e-5)


@pytest.mark.parametrize("phi", [-0.523, 0.0, 0.523])
def test_operating_input_holds_altitude(params, phi):
    x = np.zeros(12)
    x[0] = phi
    u = operating_input(x[None], params)[0]
    assert abs(f_smooth(x, u, params)[11]) < 1e-12
