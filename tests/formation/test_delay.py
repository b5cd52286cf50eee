"""Delay on the formation inputs: prediction (eq. D1–D3), the link model, age statistics, the
offline comm model (docs/delay.md)."""
import dataclasses

import numpy as np
import pytest

from tsquad_formation import delay
from tsquad_msgs_py.params_file import ConfigError

POS, VEL = list(delay.POS3), list(delay.VEL3)
MS = 1_000_000


def _state(p, v=(0.0, 0.0, 0.0), yaw=0.3):
    x = np.zeros(12)
    x[POS], x[VEL], x[4] = p, v, yaw
    return x


# --- prediction ---------------------------------------------------------------------------------
def test_neighbour_at_constant_velocity_is_predicted_exactly():
    p0, v = np.array([1.0, -2.0, 3.0]), np.array([0.7, -0.4, 0.25])
    items = [(s * MS, _state(p0 + v * s * 1e-3)) for s in (100, 120)]
    t = 290 * MS
    got = delay.predict_pose(items, t, max_horizon=1.0)
    np.testing.assert_allclose(got[POS], p0 + v * 0.290, rtol=0, atol=1e-12)
    assert got[4] == 0.3                                     # yaw held


def test_lost_samples_widen_the_secant_but_keep_it_exact():
    """Samples 2 and 3 of 1..4 lost: the two newest received are 80 ms apart; still exact."""
    p0, v = np.array([0.0, 1.0, 2.0]), np.array([-1.5, 0.5, 0.0])
    items = [(s * MS, _state(p0 + v * s * 1e-3)) for s in (20, 100)]
    got = delay.predict_pose(items, 250 * MS, max_horizon=1.0)
    np.testing.assert_allclose(got[POS], p0 + v * 0.250, atol=1e-12)


def test_stale_data_is_extrapolated_at_most_max_horizon_and_future_stamps_are_ignored():
    v = np.array([1.0, 0.0, 0.0])
    items = [(0, _state([0, 0, 0])), (20 * MS, _state(v * 0.02)), (5000 * MS, _state([9, 9, 9]))]
    got = delay.predict_pose(items, 3000 * MS, max_horizon=0.2)    # the 5 s sample is not "before"
    np.testing.assert_allclose(got[POS], v * (0.02 + 0.2), atol=1e-12)
    assert delay.predict_pose(items, 0, 1.0) is None
    one = delay.predict_pose(items[:1], 100 * MS, 1.0)             # one sample: held
    np.testing.assert_array_equal(one, items[0][1])


def test_leader_odometry_at_constant_acceleration_is_predicted_exactly():
    p0, v0, a = np.array([1.0, 0.0, 2.0]), np.array([0.5, -0.2, 0.1]), np.array([0.6, 0.3, -0.2])

    def at(s):
        return _state(p0 + v0 * s + 0.5 * a * s * s, v0 + a * s)
    items = [(int(s * 1e9), at(s)) for s in (0.50, 0.51)]
    t = 0.83
    got = delay.predict_leader(items, int(t * 1e9), 1.0)
    np.testing.assert_allclose(got[POS], at(t)[POS], atol=1e-12)
    np.testing.assert_allclose(got[VEL], at(t)[VEL], atol=1e-12)


def test_leader_reference_at_constant_jerk_is_predicted_exactly():
    p0, v0, a0, j = (np.array([1.0, 0.0, 2.0]), np.array([0.2, 0.1, 0.0]), np.array([0.3, -0.1, 0.2]),
                     np.array([0.8, 0.4, -0.6]))

    def at(s):
        r = _state(p0 + v0 * s + 0.5 * a0 * s * s + j * s ** 3 / 6, v0 + a0 * s + 0.5 * j * s * s)
        r[5] = 0.1                                          # yaw rate
        r[4] = 0.1 * s
        return r, a0 + j * s
    stamps = (1.00, 1.02)
    items = [(int(s * 1e9), at(s)[0]) for s in stamps]
    accs = [(int(s * 1e9), at(s)[1]) for s in stamps]
    t = 1.45
    got = delay.predict_leader_reference(items, accs, int(t * 1e9), 1.0)
    np.testing.assert_allclose(got[POS], at(t)[0][POS], atol=1e-12)
    np.testing.assert_allclose(got[VEL], at(t)[0][VEL], atol=1e-12)
    assert got[4] == pytest.approx(0.1 * t, abs=1e-12)


# --- the link model ---------------------------------------------------------------------------
def test_link_delays_are_uniform_in_delay_plus_minus_jitter_and_losses_match():
    rng = np.random.default_rng(3)
    n, d, j, loss = 200_000, 0.150, 0.020, 0.1
    dl, lost = delay.link_delays((n,), d, j, loss, rng)
    assert dl.min() >= d - j and dl.max() <= d + j
    # mean and spread of U[d − j, d + j]: d and j/√3, to 5 standard errors
    assert abs(dl.mean() - d) < 5 * (j / np.sqrt(3)) / np.sqrt(n)
    assert abs(dl.std() - j / np.sqrt(3)) < 0.01 * j
    assert abs(lost.mean() - loss) < 5 * np.sqrt(loss * (1 - loss) / n)
    d0, _ = delay.link_delays((1000,), 0.005, 0.02, 0.0, rng)       # jitter > delay: clipped at 0
    assert d0.min() == 0.0 and d0.max() <= 0.025


def test_bad_comm_settings_name_the_field():
    for kw, field in (({"loss": 1.0}, "loss"), ({"delay_s": -0.1}, "delay_s"),
                      ({"compensation": "guess"}, "compensation"), ({"pose_hz": 0.0}, "pose_hz")):
        with pytest.raises(ConfigError, match=field):
            delay.CommSettings(**kw)


def test_age_statistics_and_the_shutdown_line_round_trip():
    st = delay.AgeStats()
    rng = np.random.default_rng(0)
    stamps = np.arange(1000) * 20 * MS                     # 50 Hz
    keep = rng.random(1000) >= 0.1                         # 10 % lost
    keep[[0, -1]] = True
    ages = (150 + rng.uniform(-20, 20, keep.sum())) * 1e6
    for s, a in zip(stamps[keep], ages):
        st.record(int(s), int(s + a))
    s = st.summary()
    assert s["received"] == keep.sum()
    assert s["delivered_fraction"] == pytest.approx(keep.sum() / 1000, abs=1e-12)
    assert s["p50_ms"] == pytest.approx(np.percentile(ages.astype(np.int64) * 1e-6, 50), abs=1e-6)
    line = delay.format_age_line({"/quad2/pose": st, "/quad3/pose": delay.AgeStats()})
    back = delay.parse_age_line("noise\n[INFO] [x]: " + line + "\n")
    assert back["/quad2/pose"]["received"] == s["received"]
    assert back["/quad2/pose"]["p99_ms"] == pytest.approx(s["p99_ms"], abs=1e-3)
    assert back["/quad3/pose"] == {"received": 0, "p50_ms": None, "p99_ms": None, "delivered_fraction": None}
    merged = delay.merge_age_summaries(list(back.values()))
    assert merged["pose_age_ms"]["p99"] == pytest.approx(s["p99_ms"], abs=1e-3)


# --- the offline comm model -------------------------------------------------------------------
@pytest.fixture(scope="module")
def short_x():
    from tsquad_formation.scenario import load_scenario
    return dataclasses.replace(load_scenario("x"), duration=8.0)


@pytest.fixture(scope="module")
def cl():
    from tsquad_controller.closed_loop import make_closed_loop
    return make_closed_loop("original")


needs_numba = pytest.mark.skipif(not __import__("tsquad_formation.comm_kernel").comm_kernel.AVAILABLE,
                                 reason="the comm model is compiled (numba not installed)")


@pytest.mark.long_sim
@needs_numba
@pytest.mark.parametrize("mode", delay.COMPENSATIONS)
def test_an_ideal_link_reproduces_the_undelayed_flight_exactly(short_x, cl, mode):
    """Zero delay, jitter and loss, every message at the physics rate, the law at the scenario's
    rate: the comm path is the undelayed law, bit for bit (with predict the horizons are all 0)."""
    from tsquad_formation.fleet_sim import DT, simulate
    plain = simulate(short_x, closed_loop=cl)
    ideal = delay.CommSettings(odom_hz=1 / DT, pose_hz=1 / DT, reference_hz=1 / DT, formation_hz=None,
                               compensation=mode)
    got = simulate(short_x, closed_loop=cl, comm=ideal)
    np.testing.assert_array_equal(got.pos, plain.pos)
    np.testing.assert_array_equal(got.ref_pos, plain.ref_pos)


@needs_numba
def test_modelled_ages_and_losses_are_the_asked_ones(short_x):
    from tsquad_formation.fleet_comm import link_statistics, plan_links
    from tsquad_formation.fleet_sim import DT
    comm = delay.graph_comm_settings(0.15, 0.02, 0.1, seed=5)
    plan = plan_links(short_x.n_vehicles, int(short_x.duration / DT), DT, comm)
    st = link_statistics(plan, DT)
    n = int(plan.valid[1:, 1:short_x.n_vehicles].sum())
    assert abs(st["delivered_fraction"] - 0.9) < 5 * np.sqrt(0.09 / n)
    ages = plan.delay_steps[plan.valid & ~plan.lost] * DT
    assert ages.min() >= 0.13 - 1e-12 and ages.max() <= 0.17 + DT + 1e-12   # ceil to the next 1 ms step
    assert st["pose_age_ms"]["p50"] == pytest.approx(150.0, abs=2.0)
    # every delivered message is listed once, in arrival order, on its link
    i, j = 1, 2
    c = plan.count[i, j]
    assert np.all(np.diff(plan.arr_step[i, j, :c]) >= 0)
    assert sorted(plan.arr_msg[i, j, :c]) == sorted(np.flatnonzero(plan.valid[i, j] & ~plan.lost[i, j]))


@needs_numba
def test_inputs_older_than_the_timeout_leave_the_followers_hovering(short_x, cl):
    """A delay beyond the input timeout: no fresh leader input ever, so no follower gets a
    formation reference and each holds hover where it starts while the leader flies on."""
    from tsquad_formation.fleet_sim import simulate
    comm = delay.graph_comm_settings(0.3, 0.0, 0.0, timeout_s=0.2)
    r = simulate(short_x, closed_loop=cl, comm=comm)
    drift = np.linalg.norm(r.pos[:, 1:] - r.pos[0, 1:], axis=2).max()
    assert drift < 1e-3
    assert np.linalg.norm(r.pos[-1, 0] - r.pos[0, 0]) > 0.5            # the leader did move


@needs_numba
def test_prediction_holds_the_target_at_150_ms_where_the_printed_law_lags(cl):
    """Issue 9's target at 150 ± 20 ms and 10 % loss on the x case: radial RMS < 5 cm and min
    separation ≥ 0.5·min(R, d) with prediction; as printed, each follower follows where the
    leader was 150 ms ago, so its radial error is larger."""
    from tsquad_formation.delay_sweep import offline_comm_metrics
    got = {m: offline_comm_metrics("x", delay.graph_comm_settings(0.15, 0.02, 0.1, m, timeout_s=1.0),
                                   closed_loop=cl) for m in delay.COMPENSATIONS}
    p = got["predict"]
    assert p["radial_error_rms_m"] < 0.05 and p["min_separation_m"] >= p["separation_limit_m"]
    assert got["none"]["radial_error_rms_m"] > 2 * p["radial_error_rms_m"]
    assert 0.85 < p["comm"]["delivered_fraction"] < 0.95


def test_margin_is_the_last_delay_of_the_passing_run_from_zero():
    from tsquad_formation.delay_sweep import margins

    def row(case, mode, d, ok):
        return {"case": case, "compensation": mode, "delay_ms": d, "pass": ok}
    rows = ([row("x", "none", d, d <= 50 or d == 150) for d in (0, 50, 100, 150)]      # a late fluke
            + [row("x", "predict", d, True) for d in (0, 50, 100, 150)]
            + [row("xy", "none", d, d == 50) for d in (0, 50, 100, 150)]
            + [row("xy", "predict", d, d <= 100) for d in (0, 50, 100, 150)])
    m = margins(rows)
    assert m["per_case"]["x"] == {"none": 50, "predict": 150}
    assert m["per_case"]["xy"] == {"none": None, "predict": 100}
    assert m["delay_margin_ms"] == {"none": None, "predict": 100}
    assert m["at_sweep_end"] == []


@needs_numba
def test_overtaking_messages_leave_the_two_newest_stamps_as_a_stamped_history_would():
    """Jitter larger than the period lets messages overtake: the receiver's view is the two newest
    *stamps* delivered so far, whatever order they came in (StampedHistory sorts by stamp)."""
    from tsquad_controller.logic import StampedHistory
    from tsquad_formation.comm_kernel import deliver
    arrive = {0: 30, 1: 12, 2: 25, 3: 14, 4: 40}          # message index (stamp order) -> arrival step
    order = sorted(arrive, key=arrive.get)
    arr_step = np.full((2, 3, 5), np.iinfo(np.int64).max, dtype=np.int64)
    arr_msg = np.zeros((2, 3, 5), dtype=np.int64)
    arr_step[1, 1, :] = [arrive[m] for m in order]
    arr_msg[1, 1, :] = order
    count = np.zeros((2, 3), dtype=np.int64)
    count[1, 1] = 5
    ptr = np.zeros((2, 3), dtype=np.int64)
    last = np.full((2, 3, 2), -1, dtype=np.int64)
    hist = StampedHistory(3)
    for k in range(45):
        deliver(1, 1, k, arr_step, arr_msg, count, ptr, last)
        for m in order:
            if arrive[m] == k:
                hist.put(m, np.zeros(1))
        stamps = [s for s, _ in hist.items]
        want = (stamps[-1] if stamps else -1, stamps[-2] if len(stamps) > 1 else -1)
        assert tuple(last[1, 1]) == want, k


@needs_numba
@pytest.mark.parametrize("mode", delay.COMPENSATIONS)
def test_the_compiled_loop_and_the_nodes_functions_give_the_same_reference(cl, mode):
    """At a formation tick while the leader moves, with 150 ± 20 ms delay and 10 % loss: follower
    v's reference in the compiled loop equals ``logic.follower_reference`` (what formation_node
    publishes) fed, through ``delay.predict_*`` or as received, the same newest two samples per
    link the loop's receiver holds."""
    from tsquad_formation import fleet_comm
    from tsquad_formation.fleet_sim import DT, initial_state
    from tsquad_formation.logic import follower_reference
    from tsquad_formation.scenario import leader_reference, load_scenario
    sc = dataclasses.replace(load_scenario("xy"), duration=7.0)
    n_steps = int(round(sc.duration / DT))
    comm = delay.graph_comm_settings(0.15, 0.02, 0.1, mode, seed=2, timeout_s=1.0)
    lref = np.ascontiguousarray(leader_reference(sc, np.arange(n_steps + 1) * DT))
    lacc = np.ascontiguousarray(sc.trajectory.evaluate(np.arange(n_steps + 1) * DT)[2])
    x = initial_state(sc)
    recs = (np.zeros((n_steps, sc.n_vehicles, 3)), np.zeros((n_steps, sc.n_vehicles, 3)),
            np.zeros((n_steps, sc.n_vehicles)), np.zeros((n_steps, sc.n_vehicles, 3)))
    a = fleet_comm.kernel_args(cl, sc, comm, x, lref, lacc, n_steps, DT, 1, 3, recs)
    k = 6000                                                 # t = 6 s: 1 s into the leader's first move
    assert k % a["spu"] == 0
    assert fleet_comm.step_range(a, 0, k + 1) == k + 1
    periods, last = a["links"][0], a["links"][5]
    odom_hist, pose_hist = a["hist"]
    N, t_ns = sc.n_vehicles, k * MS
    horizon = comm.timeout_s

    def items(i, j, value):
        p = int(periods[0] if j == 0 else (periods[2] if j == N else periods[1]))
        return [(int(msg) * p * MS, value(int(msg), int(msg) * p)) for msg in last[i, j, ::-1] if msg >= 0]

    def pose12(j):
        return lambda msg, _: _state(pose_hist[msg, j, :3], yaw=pose_hist[msg, j, 3])
    for v in range(1, N):
        lead = items(v, 0, lambda msg, _: odom_hist[msg].copy())
        ref_items = items(v, N, lambda _, ks: lref[ks].copy())
        acc_items = items(v, N, lambda _, ks: lacc[ks].copy())
        nbs = [items(v, j, pose12(j)) for j in range(1, N) if j != v]
        assert all(s < t_ns for its in [lead, ref_items] + nbs for s, _ in its)   # every sample is late
        if mode == "predict":
            leader = delay.predict_leader(lead, t_ns, horizon)
            lr = delay.predict_leader_reference(ref_items, acc_items, t_ns, horizon)
            nb = [delay.predict_pose(its, t_ns, horizon) for its in nbs]
        else:
            leader, lr, nb = lead[-1][1], ref_items[-1][1], [its[-1][1] for its in nbs]
        own = _state(pose_hist[k // periods[1], v, :3], yaw=pose_hist[k // periods[1], v, 3])
        want = follower_reference(sc, own, leader, nb, lr, index=v,
                                  neighbour_indices=[j for j in range(1, N) if j != v])
        np.testing.assert_allclose(a["work"][3][v], want, rtol=0, atol=1e-9)


def test_a_netns_flights_metrics_become_a_graph_point_and_bad_files_are_named(tmp_path):
    """``tsquad sweep --study delay --graph-points``: the point is the worst follower link, the formation
    nodes' compensation and the flight's radial RMS in cm (the offline rows' unit); a file that is not a
    wall-clock flight names the file and the missing field."""
    import json

    from tsquad_formation.delay_plots import plot_delay_margin
    from tsquad_formation.delay_sweep import graph_point
    link = {"quad0": {"delay_ms": 150.0, "jitter_ms": 20.0, "loss": 0.1},
            "quad1": {"delay_ms": 150.0, "jitter_ms": 20.0, "loss": 0.1},
            "quad2": {"delay_ms": 300.0, "jitter_ms": 20.0, "loss": 0.05}}
    good = tmp_path / "metrics.json"
    good.write_text(json.dumps({"scenario": "x", "radial_error_rms_m": 0.0032, "min_separation_m": 1.41,
                                "network": {"link": link, "delay_compensation": "predict"}}))
    p = graph_point(good)
    assert (p["case"], p["compensation"], p["delay_ms"], p["loss"]) == ("x", "predict", 300.0, 0.05)
    assert p["radial_rms_cm"] == pytest.approx(0.32) and p["min_separation_m"] == 1.41
    rows = [{"case": "x", "compensation": m, "delay_ms": d, "seed": 0, "radial_rms_cm": 1.0 + d / 100,
             "min_separation_m": 1.4, "separation_limit_m": 0.75} for m in ("none", "predict") for d in (0.0, 300.0)]
    assert plot_delay_margin(rows, tmp_path / "m.png", [p]).stat().st_size > 10_000
    lockstep = tmp_path / "lockstep.json"
    lockstep.write_text(json.dumps({"scenario": "x", "radial_error_rms_m": 0.004}))
    with pytest.raises(ValueError, match=r"lockstep\.json: field 'network\.link'"):
        graph_point(lockstep)
    old = tmp_path / "old.json"
    old.write_text(json.dumps({"scenario": "x", "network": {"link": link}}))
    with pytest.raises(ValueError, match=r"old\.json: field 'network\.delay_compensation'"):
        graph_point(old)
