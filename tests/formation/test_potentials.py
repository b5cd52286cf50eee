"""Potentials (eq. 5.7, 5.8), their exact gradients (eq. 5.23, 5.28 fixed) and d(n) (eq. 5.6)."""
import math

import numpy as np
import pytest

from tsquad_formation.offsets import follower_offset, follower_offsets, limit_step
from tsquad_formation.potentials import (
    attractive_force,
    attractive_potential,
    formation_spacing,
    repulsive_force,
    repulsive_potential,
)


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


def _random_fleet(rng, n, m, coincident):
    P = rng.normal(size=(n, m)) * 1.5
    if coincident:
        # some followers exactly on top of others (and one on the leader)
        for _ in range(max(1, n // 3)):
            a, b = rng.choice(n, size=2, replace=False)
            P[b] = P[a]
    return P


@pytest.mark.parametrize("planar", [False, True])
@pytest.mark.parametrize("coincident", [False, True])
@pytest.mark.parametrize("m", [3, 4])
def test_per_follower_offset_equals_batched(planar, coincident, m):
    from tsquad_formation.neighbours import neighbour_pairs, neighbours_of

    rng = np.random.default_rng(10 + 2 * planar + coincident + 4 * m)
    for trial in range(25):
        n = int(rng.integers(2, 9))
        P = _random_fleet(rng, n, m, coincident)
        p0 = rng.normal(size=m)
        if coincident and trial % 5 == 0:
            P[0] = p0                                    # a follower on top of the leader
        R, d, D = 1.5, 2 * 1.5 * np.sin(np.pi / n), float(rng.uniform(1.0, 4.0))
        pairs = neighbour_pairs(P[:, :3], D)
        batched = follower_offsets(P, p0, pairs, R, d, 1.0, 1.3, 2.0, max_step=0.4, planar=planar)
        for i in range(n):
            nb, idx = neighbours_of(i, P[:, :3], D, return_indices=True)
            nb = P[idx]
            perm = rng.permutation(len(idx))             # the node's neighbour order is arbitrary
            single = follower_offset(P[i], p0, nb[perm], R, d, 1.0, 1.3, 2.0, max_step=0.4, planar=planar,
                                     index=i, neighbour_indices=idx[perm])
            np.testing.assert_allclose(single, batched[i], atol=1e-12)
            if planar:                                   # without the step limit: back to the leader's altitude
                free = follower_offset(P[i], p0, nb, R, d, 1.0, 1.3, 2.0, planar=True, index=i,
                                       neighbour_indices=idx)
                assert free[2] == pytest.approx(0.0, abs=1e-12)


def test_coincident_followers_are_pushed_apart_in_opposite_directions():
    p0 = np.zeros(3)
    a = np.array([1.0, 1.0, 0.0])
    # followers 4 and 7 on the same spot: each node computes its own offset
    o4 = follower_offset(a, p0, a[None], 1.5, 2.0, 1.0, 1.0, 2.0, index=4, neighbour_indices=[7])
    o7 = follower_offset(a, p0, a[None], 1.5, 2.0, 1.0, 1.0, 2.0, index=7, neighbour_indices=[4])
    assert o4[0] - a[0] > 0 > o7[0] - a[0]                       # +x for the lower index, -x for the other
    np.testing.assert_allclose((o4 - a)[1:], (o7 - a)[1:], atol=1e-12)  # only the x push differs
    # the same as the batched law, whichever way the pair is listed
    P = np.stack([a, a])
    for pairs in ([[0, 1]], [[1, 0]]):
        off = follower_offsets(P, p0, np.array(pairs), 1.5, 2.0, 1.0, 1.0, 2.0, order=np.array([4, 7]))
        np.testing.assert_allclose(off, [o4, o7], atol=1e-12)
    # old call (no indices) still works: this follower counts as the lower one
    np.testing.assert_allclose(follower_offset(a, p0, a[None], 1.5, 2.0, 1.0, 1.0, 2.0), o4, atol=1e-12)
    with pytest.raises(ValueError):
        follower_offset(a, p0, a[None], 1.5, 2.0, 1.0, 1.0, 2.0, index=4)


@pytest.mark.parametrize("planar", [False, True])
def test_fleet_kernel_offsets_equal_batched(planar):
    from tsquad_formation import fleet_kernel
    from tsquad_formation.neighbours import all_pairs

    if not fleet_kernel.AVAILABLE:
        pytest.skip("numba is not installed")
    rng = np.random.default_rng(5)
    for coincident in (False, True):
        n = 7
        P = _random_fleet(rng, n, 3, coincident)
        p0 = rng.normal(size=3)
        x = np.zeros((n + 1, 12))
        x[0, [6, 8, 10]] = p0
        x[1:, [6, 8, 10]] = P
        pairs = all_pairs(n)
        d = 2 * 1.5 * np.sin(np.pi / n)
        for ks in (0.0, 0.3):               # and the spacing spring, compiled (``fleet_kernel.spring_forces``)
            force, off = np.zeros((n + 1, 4)), np.zeros((n + 1, 4))
            fleet_kernel.offsets_kernel(x, pairs, 3, 1.5, d, 1.0, 1.3, 2.0, 0.4, planar, force, off, (ks, 1e9))
            batched = follower_offsets(P, p0, pairs, 1.5, d, 1.0, 1.3, 2.0, max_step=0.4, planar=planar,
                                       k_spacing=ks)
            np.testing.assert_allclose(off[1:, :3], batched, atol=1e-12)


# --- the spacing spring (beyond the thesis; docs/formation.md "Spacing spring") ------------------
def _ring(n, R=1.5, phase=0.3, angles=None):
    a = np.asarray(angles if angles is not None else [phase + 2 * math.pi * k / n for k in range(n)])
    return np.stack([R * np.cos(a), R * np.sin(a), np.zeros_like(a)], axis=1)


def _all_pairs(n):
    return np.array([(i, j) for i in range(n) for j in range(i + 1, n)], dtype=np.int64)


@pytest.mark.parametrize("n", [3, 4, 6])
def test_spacing_spring_is_zero_on_the_regular_polygon(n):
    from tsquad_formation.potentials import spacing_spring_force
    d = formation_spacing(n, 1.5)
    np.testing.assert_allclose(spacing_spring_force(_ring(n), _all_pairs(n), d, 1.0), 0.0, atol=1e-12)


def test_spacing_spring_pulls_a_too_far_pair_together_and_leaves_the_rest_to_eq_5_8():
    """Followers at 90°, 190°, 330° (arcs 100°, 140°, 120°): only the 140° pair is farther than d; the
    spring pulls exactly those two towards each other with k (r − d), the others get nothing."""
    from tsquad_formation.potentials import spacing_spring_force
    P = _ring(3, angles=np.radians([90.0, 190.0, 330.0]))
    d = formation_spacing(3, 1.5)
    F = spacing_spring_force(P, _all_pairs(3), d, 0.3)
    r = np.linalg.norm(P[1] - P[2])
    assert r > d
    np.testing.assert_allclose(F[1], -0.3 * (r - d) * (P[1] - P[2]) / r, atol=1e-12)
    np.testing.assert_allclose(F[2], -F[1], atol=1e-12)
    np.testing.assert_allclose(F[0], 0.0, atol=1e-12)          # its pairs are at 100° and 120° (≤ d)


def test_spacing_spring_takes_only_the_two_nearest_partners():
    """On a hexagon with one vertex pushed out radially, its far partners (the diagonals, > d by
    construction) do not pull: only the two ring neighbours, now farther than d, do."""
    from tsquad_formation.potentials import spacing_spring_force
    P = _ring(6)
    P[0] *= 1.2
    d = formation_spacing(6, 1.5)
    F = spacing_spring_force(P, _all_pairs(6), d, 1.0)
    want = sum(-(np.linalg.norm(P[0] - P[j]) - d) * (P[0] - P[j]) / np.linalg.norm(P[0] - P[j]) for j in (1, 5))
    np.testing.assert_allclose(F[0], want, atol=1e-12)


@pytest.mark.long_sim
def test_spacing_spring_closes_a_spacing_error_the_printed_law_leaves():
    """x case, the followers started on the circle 30 cm off their spacing (90°, 190°, 330°): after 6 s
    the law as printed still has > 10 cm of adjacent spacing error (a too-far pair closes only through
    the third follower's push), with k_spacing = 0.3 it is under 5 cm."""
    import dataclasses

    from tsquad_formation.fleet_sim import simulate
    from tsquad_formation.scenario import load_scenario
    sc0 = load_scenario("x")
    c = sc0.leader_start
    starts = c + _ring(3, angles=np.radians([90.0, 190.0, 330.0]))
    errs = {}
    for ks in (0.0, 0.3):
        sc = dataclasses.replace(sc0, follower_starts=starts, k_spacing=ks, duration=6.0)
        r = simulate(sc, "original", backend="numpy")
        rel = r.pos[-1, 1:] - r.pos[-1, 0]
        q = r.pos[-1, 1:][np.argsort(np.arctan2(rel[:, 1], rel[:, 0]))]
        errs[ks] = np.abs(np.linalg.norm(q - np.roll(q, -1, axis=0), axis=1) - sc.spacing).max()
    assert errs[0.0] > 0.10 and errs[0.3] < 0.05, errs
