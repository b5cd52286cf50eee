"""Gaussian memberships (eq. 3.14-3.16): normalisation, bounds, far-away fallback."""
import itertools

import numpy as np

from tsquad_dynamics.ts_model import log_weights, memberships


def test_partition_of_unity_on_a_grid_with_far_angles(ops):
    g = np.array([-50.0, -np.pi, -1.0, -0.5, -0.1, 0.0, 0.2, 0.523, 1.047, 3.0, 50.0])
    xi = np.array(list(itertools.product(g, g, g)))
    mu = memberships(xi, ops.centres, ops.sigmas)
    assert np.all(np.isfinite(mu))
    assert np.all(mu >= 0) and np.all(mu <= 1)
    assert np.allclose(mu.sum(axis=1), 1.0, atol=1e-12)


def test_matches_eq_3_15_where_weights_do_not_underflow(ops):
    rng = np.random.default_rng(3)
    xi = rng.uniform(-0.6, 0.6, size=(200, 3))
    w = np.prod(np.exp(-(xi[:, None, :] - ops.centres) ** 2 / (2 * ops.sigmas ** 2)), axis=2)
    assert np.allclose(memberships(xi, ops.centres, ops.sigmas), w / w.sum(axis=1, keepdims=True),
                       atol=1e-12)


def test_far_away_goes_to_largest_log_weight(ops):
    xi = np.array([[40.0, 0.0, 0.0], [0.0, -40.0, 0.0], [0.0, 0.0, 40.0]])
    # in linear space every weight underflows to 0 here
    assert np.all(np.exp(log_weights(xi, ops.centres, ops.sigmas)) == 0)
    mu = memberships(xi, ops.centres, ops.sigmas)
    lw = log_weights(xi, ops.centres, ops.sigmas)
    top = lw >= lw.max(axis=1, keepdims=True) - 1e-9     # models tied for the largest log-weight
    assert np.all((mu * top).sum(axis=1) > 0.99)
    assert np.all(mu[~top] < 0.01)


def test_peak_at_own_centre_for_distinct_centres(ops):
    mu = memberships(ops.centres, ops.centres, ops.sigmas)
    for i in range(ops.size):
        same = np.all(ops.centres == ops.centres[i], axis=1)
        if same.sum() == 1:          # original set: ops 2, 5, 8 share the hover centre
            assert np.argmax(mu[i]) == i
