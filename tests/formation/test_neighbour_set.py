"""The neighbour selection of formation_node (issue 13): the law on the kept set equals the law on all."""
import dataclasses

import numpy as np
import pytest

from tsquad_formation.logic import follower_reference
from tsquad_formation.neighbour_set import NeighbourSet, positions_from_transforms, repulsion_reach
from tsquad_formation.scenario import load_scenario, with_overrides


def _state(p, psi=0.0):
    x = np.zeros(12)
    x[[6, 8, 10]] = p
    x[4] = psi
    return x


def _law(sc, i, P, keep, leader, lref):
    """follower i's reference from the followers in ``keep`` (numbers), in the node's order."""
    nbs = [k for k in range(1, sc.n + 1) if k != i and k in keep]
    return follower_reference(sc, _state(P[i - 1]), leader, [_state(P[k - 1]) for k in nbs], lref,
                              index=i, neighbour_indices=nbs)


@pytest.mark.parametrize("use_yaw", [False, True])
def test_law_on_the_kept_set_equals_the_law_on_every_neighbour(use_yaw):
    sc = dataclasses.replace(with_overrides(load_scenario("x"), 24), use_yaw=use_yaw)
    reach = repulsion_reach(sc.spacing, sc.sensing_range)
    rng = np.random.default_rng(3)
    leader, lref = _state(sc.leader_start), _state(sc.leader_start + 0.1)
    compared = excluded_total = 0
    for trial in range(60):
        P_old = sc.follower_starts + rng.normal(scale=0.3 * trial / 60 + 0.05, size=sc.follower_starts.shape)
        P = P_old + rng.normal(scale=0.15, size=P_old.shape)        # the fleet moved since the summary
        for i in (1, 7, 24):
            others = [k for k in range(1, sc.n + 1) if k != i]
            s = NeighbourSet(others, reach, margin_m=0.3)
            s.update(P_old[i - 1], {k: P_old[k - 1] for k in others})     # selected on stale positions
            outside = [k for k in others if k not in s.kept]
            every = _law(sc, i, P, set(others), leader, lref)
            if all(np.linalg.norm(P[k - 1] - P[i - 1]) > reach for k in outside):
                assert np.array_equal(_law(sc, i, P, s.kept, leader, lref), every)
                compared += 1
                excluded_total += len(outside)
    assert compared > 100 and excluded_total > 10 * compared      # the sets were much smaller than all


def test_a_neighbour_outside_the_kept_set_within_range_changes_the_law():
    """The equality above is not vacuous: leave out a follower that is within range and the law differs."""
    sc = with_overrides(load_scenario("x"), 6)
    P = sc.follower_starts.copy()
    P[1] = P[0] + np.array([0.5 * sc.spacing, 0.0, 0.0])
    leader = _state(sc.leader_start)
    every = _law(sc, 1, P, set(range(2, 7)), leader, None)
    assert not np.allclose(_law(sc, 1, P, set(range(3, 7)), leader, None), every)


def test_hysteresis_enter_leave_and_violations():
    s = NeighbourSet([2, 3], reach_m=1.0, margin_m=0.5, own=np.zeros(3),
                     positions={2: np.array([1.4, 0, 0]), 3: np.array([5.0, 0, 0])})
    assert s.kept == {2}
    own = np.zeros(3)
    assert s.update(own, {2: np.array([1.9, 0, 0]), 3: np.array([1.6, 0, 0])}) == ([], [])   # 2 stays (≤ 2.0)
    assert s.update(own, {2: np.array([2.1, 0, 0]), 3: np.array([1.5, 0, 0])}) == ([3], [2])
    assert s.violations == 0
    assert s.update(own, {2: np.array([0.9, 0, 0]), 3: np.array([1.5, 0, 0])}) == ([2], [])
    assert s.violations == 1                         # 2 was within range while not listened to
    assert s.update(own, {3: np.array([9.0, 0, 0])}) == ([], [3])   # 2 unknown: kept
    assert s.keep_all() == [3] and s.kept == {2, 3}
    with pytest.raises(ValueError):
        NeighbourSet([2], 1.0, margin_m=0.0)


def test_positions_from_the_fleet_summary():
    class T:
        def __init__(self, child, x, y, z):
            self.child_frame_id = child
            self.transform = type("Tf", (), {"translation": type("V", (), {"x": x, "y": y, "z": z})()})()
    got = positions_from_transforms([T("quad3/base_link", 1, 2, 3), T("other/base_link", 0, 0, 0),
                                     T("quad4/base_link", float("nan"), 0, 0), T("quadX/base_link", 0, 0, 0)], "/quad")
    assert list(got) == [3] and np.array_equal(got[3], [1.0, 2.0, 3.0])


def test_distance_in_floats_has_the_bits_of_the_numpy_form():
    """The kept set compares distances computed in float arithmetic; the numpy form sums the three
    squares in the same order, so both give the same bits (and so the same enter/leave decisions)."""
    rng = np.random.default_rng(13)
    for _ in range(2000):
        a, b = rng.normal(scale=10.0 ** rng.integers(-3, 4), size=(2, 3))
        want = float(np.sqrt(((a - b) ** 2).sum()))
        assert NeighbourSet._dist(a, b) == want
        assert NeighbourSet._dist(tuple(a.tolist()), b) == want
