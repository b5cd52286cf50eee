"""Scenario files: thesis values and errors that name the file and the field."""
import numpy as np
import pytest

from tsquad_formation.neighbours import all_pairs, neighbour_pairs
from tsquad_formation.scenario import (
    THESIS_CASES,
    formation_follower_starts,
    leader_reference,
    load_scenario,
    random_follower_starts,
    with_overrides,
)
from tsquad_formation.trajectories import min_jerk
from tsquad_msgs_py.params_file import ConfigError, config_dir


def test_thesis_files_hold_the_thesis_set_up():
    for case in THESIS_CASES:
        sc = load_scenario(case)
        assert sc.n == 3 and sc.radius == 1.5
        assert sc.spacing == pytest.approx(2.598, abs=5e-4) and sc.sensing_range >= sc.spacing
        np.testing.assert_allclose(sc.leader_start, [1, 0, 2])
        np.testing.assert_allclose(leader_reference(sc, 0.0)[[6, 8, 10]], [1, 0, 2])
    np.testing.assert_allclose(load_scenario("x").follower_starts, [[0.5, -1.4, 2], [0.1, 1.2, 2], [2.5, 0.2, 2]])
    np.testing.assert_allclose(load_scenario("sine").follower_starts,
                               [[2.2, 0.8, 1.8], [-0.3, 0.7, 2.1], [1, -1.5, 1.7]])
    assert load_scenario("xyz").trajectory.waypoints[-1].tolist() == [7, 6, 8]
    assert load_scenario("x").trajectory.waypoints[-1].tolist() == [8, 0, 2]


@pytest.mark.parametrize("old, new, field", [
    ("followers: 3", "followers: 0", "followers"),
    ("radius_m: 1.5", "radius_m: 0.0", "radius_m"),
    ("radius_m: 1.5", "radius_m: -1.0", "radius_m"),
    ("sensing_range_m: 3.0", "sensing_range_m: 2.5", "sensing_range_m"),      # d = 2.598 > D
    ("k_att: 1.0", "k_att: .nan", "k_att"),
    ("tau: 2.0", "tau: 2.0\n    tua: 1.0", "tua"),
    ("hover_s: 1.0", "hover_s: 1.0\n      dwel_s: 1.0", "leader.dwel_s"),
    ("followers_start_m: [0.5, -1.4, 2.0,", "followers_start_m: [.nan, -1.4, 2.0,", "followers_start_m"),
    ("followers_start_m: [0.5, -1.4, 2.0, ", "followers_start_m: [", "followers_start_m"),
])
def test_bad_values_name_file_and_field(tmp_path, scenario_text, old, new, field):
    assert old in scenario_text
    path = tmp_path / "bad.yaml"
    path.write_text(scenario_text.replace(old, new, 1))
    with pytest.raises(ConfigError) as err:
        load_scenario(path)
    assert str(path) in str(err.value) and f": {field}:" in str(err.value)


def test_valid_text_loads(tmp_path, scenario_text):
    path = tmp_path / "ok.yaml"
    path.write_text(scenario_text)
    assert load_scenario(path).duration == pytest.approx(6.0)


@pytest.mark.parametrize("old, new, field", [
    ("dwell_s: 3.0", "dwell_s: 1.0", "leader.dwell_s"),                        # 1 + 2 + 1 = 4 s < 5 s
    ("dwell_s: 3.0", "dwell_s: 2.0", "leader.dwell_s"),                        # 5 s: no sample after 5 s
])
def test_flight_shorter_than_metrics_window_names_file_and_field(tmp_path, scenario_text, old, new, field):
    path = tmp_path / "short.yaml"
    path.write_text(scenario_text.replace(old, new, 1))
    with pytest.raises(ConfigError) as err:
        load_scenario(path)
    msg = str(err.value)
    assert str(path) in msg and f": {field}:" in msg and "metrics window" in msg
    # a tail long enough makes it valid
    path.write_text(scenario_text.replace(old, new, 1) + "    tail_s: 2.0\n")
    assert load_scenario(path).duration > 5.0


def test_short_sine_is_rejected_naming_its_duration(tmp_path):
    text = (config_dir() / "scenarios" / "sine.yaml").read_text()
    assert "hover_s: 5.0" in text and "duration_s: 25.0" in text
    path = tmp_path / "sine_short.yaml"
    path.write_text(text.replace("hover_s: 5.0", "hover_s: 1.0").replace("duration_s: 25.0", "duration_s: 1.0"))
    with pytest.raises(ConfigError) as err:
        load_scenario(path)
    assert str(path) in str(err.value) and ": leader.sine.duration_s:" in str(err.value)


def test_min_jerk_reference_is_smooth_and_consistent():
    sc = load_scenario("xyz")
    traj = sc.trajectory
    t = np.arange(0.0, traj.duration, 1e-3)
    pos, vel, acc = traj.evaluate(t)
    np.testing.assert_allclose(np.gradient(pos, t, axis=0)[1:-1], vel[1:-1], atol=2e-3)
    np.testing.assert_allclose(np.gradient(vel, t, axis=0)[1:-1], acc[1:-1], atol=5e-3)
    for ta, wp in zip(traj.arrival_times(), traj.waypoints):
        np.testing.assert_allclose(traj.evaluate(ta)[0], wp, atol=1e-12)
    s, ds, dds = min_jerk(np.array([0.0, 1.0]))
    assert s.tolist() == [0.0, 1.0] and np.allclose(ds, 0) and np.allclose(dds, 0)
    sine = load_scenario("sine").trajectory
    p, v, _ = sine.evaluate(np.array([0.0, sine.hover_s]))
    np.testing.assert_allclose(p, [[1, 0, 2], [1, 0, 2]], atol=1e-6)
    np.testing.assert_allclose(v, 0, atol=1e-6)       # phi = -pi/2: starts at rest


def test_kdtree_and_brute_force_pairs_agree():
    P = np.random.default_rng(4).uniform(0, 10, size=(300, 3))
    a = neighbour_pairs(P, 1.2, "brute")
    b = neighbour_pairs(P, 1.2, "kdtree")
    assert a.shape[0] > 0 and np.array_equal(a, b)
    assert all_pairs(4).shape == (6, 2)


def test_random_starts_are_seeded_and_apart():
    a = random_follower_starts(200, np.array([1.0, 0, 2]), 1.5, 2 * 1.5 * np.sin(np.pi / 200), seed=7)
    b = random_follower_starts(200, np.array([1.0, 0, 2]), 1.5, 2 * 1.5 * np.sin(np.pi / 200), seed=7)
    assert np.array_equal(a, b)
    dist = np.linalg.norm(a[:, None] - a[None], axis=-1) + np.eye(200) * 1e9
    assert dist.min() >= 0.75 * 2 * 1.5 * np.sin(np.pi / 200) - 1e-12
    assert np.all(np.linalg.norm(a - [1, 0, 2], axis=1) >= 0.75 - 1e-9)
    np.testing.assert_allclose(a[:, 2], 2.0)


@pytest.mark.parametrize("n", [2, 3, 4, 6])
def test_random_starts_keep_min_sep_from_the_leader_too(n):
    # for n <= 6 the default min_sep 0.75 min(R, d) is more than the annulus' 0.5R
    R = 1.5
    d = 2 * R * np.sin(np.pi / n)
    centre = np.array([1.0, 0, 2])
    sep = 0.75 * min(R, d)
    for seed in range(20):
        a = random_follower_starts(n, centre, R, d, seed=seed)
        rho = np.linalg.norm(a - centre, axis=1)
        assert rho.min() >= sep - 1e-12 and rho.max() <= 1.5 * R + 1e-12
    with pytest.raises(ValueError):
        random_follower_starts(3, centre, R, d, min_sep=1.6 * R)


@pytest.mark.parametrize("n", [1, 3, 15, 47])
def test_formation_starts_are_near_the_slots_and_apart(n):
    # follower i within 0.05 min(R, d) of the slot at angle 2 pi i / n on the circle of radius R
    R = 1.5
    d = 2 * R * np.sin(np.pi / n) if n > 1 else 0.0
    jitter = 0.05 * (min(R, d) if d > 0 else R)
    centre = np.array([1.0, 0, 2])
    a = formation_follower_starts(n, centre, R, d, seed=3)
    assert np.array_equal(a, formation_follower_starts(n, centre, R, d, seed=3))
    ang = 2 * np.pi * np.arange(n) / n
    slots = centre + R * np.stack([np.cos(ang), np.sin(ang), np.zeros(n)], axis=1)
    off = np.linalg.norm(a - slots, axis=1)
    assert off.max() <= jitter + 1e-12 and off.max() > 0.2 * jitter     # moved, within the disc
    np.testing.assert_allclose(a[:, 2], 2.0)
    if n > 1:       # neighbours' slots are d apart: each start moves at most jitter = 0.05 d
        dist = np.linalg.norm(a[:, None] - a[None], axis=-1) + np.eye(n) * 1e9
        assert dist.min() >= 0.9 * d - 1e-12
    with pytest.raises(ValueError, match="jitter"):
        formation_follower_starts(n, centre, R, d, jitter=-1.0)


def test_overrides_choose_the_starts():
    x = load_scenario("x")
    assert with_overrides(x) is x and with_overrides(x, starts="auto") is x
    slots = with_overrides(x, starts="formation")           # at the file's n too
    assert slots.n == 3 and slots.planar and slots.notes["starts"] == "formation"
    np.testing.assert_allclose(np.linalg.norm(slots.follower_starts - x.leader_start, axis=1), x.radius,
                               atol=0.05 * x.radius)
    assert not np.allclose(slots.follower_starts, x.follower_starts)
    big = with_overrides(x, 15)                             # auto at another n: random, as before
    assert "starts" not in big.notes
    np.testing.assert_array_equal(big.follower_starts,
                                  random_follower_starts(15, x.leader_start, x.radius, big.spacing, x.seed))
    with pytest.raises(ConfigError, match="starts"):
        with_overrides(x, 15, starts="circle")


@pytest.mark.parametrize("N", [2, 5, 64, 65])
def test_min_pair_distance_in_chunks_matches_all_pairs(N):
    from tsquad_formation.formation_metrics import min_pair_distance

    rng = np.random.default_rng(N)
    pos = rng.uniform(0, 20, size=(300, N, 3))          # 300 samples: several chunks at N = 64
    pos[217, N - 1] = pos[217, 0] + [1e-4, 0, 0]          # the closest pair, late in the run
    iu = np.triu_indices(N, 1)
    ref = min(np.linalg.norm(p[iu[0]] - p[iu[1]], axis=1).min() for p in pos)
    assert min_pair_distance(pos) == pytest.approx(ref, rel=1e-9)
    assert min_pair_distance(pos[:, :1]) == np.inf
