"""The formation node's one-follower law (``logic.follower_reference`` over ``offset_one``) is the
batched numpy law's row for that follower, bitwise, in every branch the law has."""
import dataclasses
import math

import numpy as np
import pytest

from tsquad_formation.logic import follower_reference
from tsquad_formation.neighbours import neighbours_of
from tsquad_formation.offset_one import offset_one
from tsquad_formation.offsets import follower_offset, follower_references
from tsquad_formation.scenario import load_scenario, with_overrides


def _numpy_reference(sc, own, leader, nbs, lref, index=None, nbi=None, extra=None):
    """The law as the batched functions give it: sensing range, follower_offset, eq. 5.3."""
    idx = [6, 8, 10] + ([4] if sc.use_yaw else [])
    P3 = np.vstack([own[[6, 8, 10]][None, :]] + [nb[[6, 8, 10]][None, :] for nb in nbs])
    _, rows = neighbours_of(0, P3, sc.sensing_range, return_indices=True)
    nb = np.asarray([nbs[r - 1][idx] for r in rows]).reshape(-1, len(idx))
    keep = None if nbi is None else [nbi[r - 1] for r in rows]
    off = follower_offset(own[idx], leader[idx], nb, sc.radius, sc.spacing, sc.k_att, sc.k_rep, sc.tau,
                          sc.max_step, planar=bool(sc.planar), index=index if nbi is not None else None,
                          neighbour_indices=keep, extra_force=extra, k_spacing=sc.k_spacing)
    mode = sc.feedforward if (sc.feedforward == "state" or lref is not None) else "state"
    return follower_references(leader, off[None, :], mode, lref)[0]


def _state(rng, centre, spread, yaw=0.0):
    s = np.zeros(12)
    s[[6, 8, 10]] = centre + rng.normal(scale=spread, size=3)
    s[[7, 9, 11]] = rng.normal(scale=0.5, size=3)
    s[4], s[5] = yaw + rng.normal(scale=0.3), rng.normal(scale=0.1)
    return s


@pytest.mark.parametrize("use_yaw", [False, True])
@pytest.mark.parametrize("planar", [False, True])
@pytest.mark.parametrize("k_spacing", [0.0, 0.3])
def test_one_follower_law_is_the_batched_law_bitwise(use_yaw, planar, k_spacing):
    base = with_overrides(load_scenario("x"), 12)
    rng = np.random.default_rng(11)
    branches = {"repelled": 0, "out_of_range": 0, "limited": 0, "coincident": 0}
    for trial in range(150):
        sc = dataclasses.replace(base, use_yaw=use_yaw, planar=planar, k_spacing=k_spacing,
                                 max_step=(math.inf if trial % 5 == 0 else base.max_step),
                                 feedforward=("state" if trial % 3 else "reference"))
        leader = _state(rng, np.array([0.0, 0.0, 2.0]), 0.2)
        own = _state(rng, leader[[6, 8, 10]] + [1.5, 0.0, 0.0], 0.6)
        k = int(rng.integers(0, 9))
        nbs = [_state(rng, own[[6, 8, 10]], 0.8) for _ in range(k)]
        if k and trial % 7 == 0:                      # coincident with a neighbour: the ±x tie-break
            nbs[0][[4, 6, 8, 10]] = own[[4, 6, 8, 10]]
            branches["coincident"] += 1
        if trial % 11 == 0:                           # on top of the leader: k_att R along +x
            own[[6, 8, 10]] = leader[[6, 8, 10]]
        nbi = list(rng.permutation(np.arange(2, 2 + k) + int(rng.integers(0, 20)))) if trial % 2 else None
        index = int(rng.integers(1, 30)) if nbi is not None else None
        extra = rng.normal(size=4 if use_yaw else 3) if trial % 4 == 0 else None
        lref = leader + rng.normal(scale=0.05, size=12) if trial % 3 == 0 else None
        got = follower_reference(sc, own, leader, nbs, lref, index=index, neighbour_indices=nbi, extra_force=extra)
        want = _numpy_reference(sc, own, leader, nbs, lref, index, nbi, extra)
        assert got.shape == (12,)
        assert np.array_equal(got, want), (trial, got - want)
        d = [np.linalg.norm(nb[[6, 8, 10]] - own[[6, 8, 10]]) for nb in nbs]
        branches["repelled"] += any(1e-9 < r < sc.spacing for r in d)
        branches["out_of_range"] += any(r > sc.sensing_range for r in d)
        idx = [6, 8, 10] + ([4] if use_yaw else [])
        free = offset_one(own[idx], leader[idx], [nb[idx] for nb in nbs], sc.radius, sc.spacing, sc.k_att,
                          sc.k_rep, sc.tau)
        branches["limited"] += np.linalg.norm(np.subtract(free, own[idx] - leader[idx])) > sc.max_step
    assert all(v > 0 for v in branches.values()), branches


def test_one_follower_offset_needs_both_indices_or_neither():
    with pytest.raises(ValueError, match="both index and neighbour_indices"):
        offset_one([1.5, 0, 2], [0, 0, 2], [[1.4, 0, 2]], 1.5, 1.0, 1.0, 1.0, 2.0, index=1)
    with pytest.raises(ValueError, match="2 entries for 1 neighbours"):
        offset_one([1.5, 0, 2], [0, 0, 2], [[1.4, 0, 2]], 1.5, 1.0, 1.0, 1.0, 2.0, index=1,
                   neighbour_indices=[2, 3])
