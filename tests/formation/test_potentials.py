"""Potentials (eq. 5.7, 5.8), their exact gradients (eq. 5.23, 5.28 fixed) and d(n) (eq. 5.6)."""
import math

import numpy as np
import pytest

from tsquad_formation.offsets import follower_offset, follower_offsets, limit_step
from tsquad_formation.potentials import (attractive_force, attractive_potential, formation_spacing,
                                         repulsive_force, repulsive_potential)


def _num_grad(fun, p, h=1e-6):
    g = np.zeros_like(p)
    for k in range(p.size):
        e = np.zeros_like(p)
        e[k] = h
        g[k] = (fun(p + e) - fun(p - e)) / (2 * h)
    return g


@pytest.mark.parametrize("m", [3, 4])
def test_attractive_force_is_minus_gradient(m):
    rng = np.random.default_rng(1)
    for _ in range(20):
        p0, pi = rng.normal(size=m), rng.normal(size=m) * 2
        g = _num_grad(lambda p: attractive_potential(p, p0, 1.5, 0.7), pi)
        np.testing.assert_allclose(attractive_force(pi, p0, 1.5, 0.7), -g, atol=1e-7)


@pytest.mark.parametrize("m", [3, 4])
def test_repulsive_force_is_minus_gradient_and_vanishes_beyond_d(m):
    rng = np.random.default_rng(2)
    d = 2.598
    for _ in range(40):
        pj, pi = rng.normal(size=m), rng.normal(size=m) * 1.5
        r = np.linalg.norm(pi - pj)
        if abs(r - d) < 1e-3:
            continue
        g = _num_grad(lambda p: repulsive_potential(p, pj, d, 1.3), pi)
        f = repulsive_force(pi, pj, d, 1.3)
        np.testing.assert_allclose(f, -g, atol=1e-7)
        if r >= d:
            assert np.all(f == 0)
        else:
            assert np.dot(f, pi - pj) > 0          # pushes i away from j


def test_eq_5_28_doubled_difference_is_not_used():
    # F_ij = -k (r - d)(P_i - P_j)/r: magnitude k (d - r), not 2 k (d - r)
    f = repulsive_force(np.array([1.0, 0, 0]), np.zeros(3), 2.0, 1.0)
    np.testing.assert_allclose(f, [1.0, 0, 0])


@pytest.mark.parametrize("n, expect", [(1, 0.0), (2, 3.0), (3, 1.5 * math.sqrt(3)), (4, 1.5 * math.sqrt(2)),
                                       (6, 1.5), (12, 3.0 * math.sin(math.pi / 12))])
def test_spacing_d_of_n(n, expect):
    assert formation_spacing(n, 1.5) == pytest.approx(expect, abs=1e-12)
    assert formation_spacing(3, 1.5) == pytest.approx(2.598, abs=5e-4)      # thesis section 5.4


def test_spacing_rejects_bad_inputs():
    with pytest.raises(ValueError):
        formation_spacing(0, 1.5)
    with pytest.raises(ValueError):
        formation_spacing(3, 0.0)


def test_regular_polygon_is_an_equilibrium_of_the_offset_law():
    n, R = 5, 1.5
    d = formation_spacing(n, R)
    ang = 2 * np.pi * np.arange(n) / n
    P = np.stack([R * np.cos(ang), R * np.sin(ang), np.zeros(n)], axis=1) + [1.0, 2.0, 3.0]
    p0 = np.array([1.0, 2.0, 3.0])
    pairs = np.array([(i, j) for i in range(n) for j in range(i + 1, n)])
    off = follower_offsets(P, p0, pairs, R, d, 1.0, 1.0, 2.0)
    np.testing.assert_allclose(off, P - p0, atol=1e-12)


def test_single_and_batched_offsets_agree_and_step_is_limited():
    rng = np.random.default_rng(3)
    P = rng.normal(size=(6, 3)) * 2
    p0 = np.zeros(3)
    pairs = np.array([(i, j) for i in range(6) for j in range(i + 1, 6)])
    batched = follower_offsets(P, p0, pairs, 1.5, 1.5, 1.0, 1.0, 2.0, max_step=0.3)
    for i in range(6):
        nb = np.delete(P, i, axis=0)
        single = follower_offset(P[i], p0, nb, 1.5, 1.5, 1.0, 1.0, 2.0, max_step=0.3)
        np.testing.assert_allclose(single, batched[i], atol=1e-12)
        assert np.linalg.norm(single - (P[i] - p0)) <= 0.3 + 1e-12
    # a follower 100 m away is told to move 0.3 m, straight towards the circle
    far = follower_offset(np.array([100.0, 0, 0]), p0, np.zeros((0, 3)), 1.5, 1.5, 1.0, 1.0, 2.0, max_step=0.3)
    np.testing.assert_allclose(far, [99.7, 0, 0])
    np.testing.assert_allclose(np.linalg.norm(limit_step(np.array([[3.0, 4.0, 0]]), 1.0), axis=1), [1.0])
