"""The launcher measured from the nodes' records (an unrecorded lock-step flight): the same flight,
tick for tick, as from the odometry and references the nodes publish; the progress line from the records' newest rows; a
missing record named, and a respawned plant placed where its record ends."""
import numpy as np


def _states(n_vehicles: int, ticks: int):
    """x[t, k]: vehicle k at x = k * (1 + t / 10) m, z = 2 m, yaw 0.1 k rad (the 12-state of model.py)."""
    x = np.zeros((ticks, n_vehicles, 12))
    for t in range(ticks):
        for k in range(n_vehicles):
            x[t, k, 6], x[t, k, 10], x[t, k, 4] = k * (1 + t / 10), 2.0, 0.1 * k
    return x


def _odom(M, t_ns, x):
    from tsquad_msgs_py import convert
    m = M.Odometry()
    convert.state_to_odometry(x, t_ns, "map", "base_link", msg=m)
    return m


def _reference(M, t_ns, x):
    from tsquad_msgs_py import convert
    return convert.reference_to_trajectory(x, t_ns, "map")


def test_records_give_the_flight_the_odometry_gives(rt_args, tmp_path):
    rt_args()
    from tsquad_bringup.graph.monitor import GraphMonitor
    from tsquad_dynamics.state_record import StateRecord
    from tsquad_msgs_py import msg as M
    from tsquad_msgs_py.codec import stamped_values
    odom_values = stamped_values("nav_msgs/msg/Odometry")
    n, ticks, step = 3, 7, 10_000_000
    xs = _states(n, ticks)
    paths = [tmp_path / f"quad{k}_state.bin" for k in range(n)]
    ref_paths = [tmp_path / f"quad{k}_reference.bin" for k in range(n)]
    recs = [StateRecord(p, flush_every=1) for p in paths]
    ref_recs = [StateRecord(p) for p in ref_paths]
    from_odom = GraphMonitor(n, node_name="from_odom")
    for t in range(ticks):
        for k in range(n):
            recs[k].write(t * step, xs[t, k], pose=t % 2 == 1)
            from_odom._odom_read(k, odom_values(_odom(M, t * step, xs[t, k])))   # as taken unrecorded
            if t % 2 == 0:          # references at half the rate, 1 m above the state
                ref = xs[t, k] + np.eye(12)[10]
                ref_recs[k].write(t * step, ref, pose=False)
                from_odom._ref(k, _reference(M, t * step, ref))
    from_records = GraphMonitor(n, node_name="from_records", records=paths, reference_records=ref_paths)
    # while flying: the progress line from each record's newest row (x = 0, 1.6, 3.2 m at t = 0.06 s)
    assert from_records.status() == from_odom.status()
    assert from_records.status().endswith("follower distance 1.60-3.20 m")
    np.testing.assert_array_equal(from_records.last_state(2), xs[-1, 2])
    for r in recs + ref_recs:
        r.close()
    assert from_records.load_records() == []
    a, b = from_odom.result(None, "original", 1.0), from_records.result(None, "original", 1.0)
    np.testing.assert_array_equal(a.t, b.t)
    assert a.t.size == ticks
    # odometry carries the pose in float64 as the record does: the same positions, not merely close
    np.testing.assert_array_equal(a.pos, b.pos)
    np.testing.assert_allclose(b.pos[:, 2, 0], 2 * (1 + np.arange(ticks) / 10))
    np.testing.assert_allclose(a.yaw, b.yaw, atol=1e-15)
    # each tick's reference is the latest stamped before it (tick 3: the one of tick 2)
    np.testing.assert_array_equal(a.ref_pos, b.ref_pos)
    np.testing.assert_allclose(b.ref_pos[3, 1], xs[2, 1, [6, 8, 10]] + [0, 0, 1])
    from_odom.destroy_node()
    from_records.destroy_node()


def test_a_missing_record_is_named(rt_args, tmp_path):
    rt_args()
    from tsquad_bringup.graph.monitor import GraphMonitor
    from tsquad_dynamics.state_record import StateRecord
    rec = StateRecord(tmp_path / "quad0_state.bin")
    rec.write(0, np.zeros(12), pose=True)
    rec.close()
    (tmp_path / "quad1_state.bin").write_bytes(b"")         # a plant killed before its first flush
    mon = GraphMonitor(3, records=[tmp_path / f"quad{k}_state.bin" for k in range(3)])
    bad = mon.load_records()
    assert [b.split()[0] for b in bad] == ["/quad1", "/quad2"]
    assert str(tmp_path / "quad2_state.bin") in bad[1]
    assert mon.last_state(1) is None and mon.status() == ""
    mon.destroy_node()
