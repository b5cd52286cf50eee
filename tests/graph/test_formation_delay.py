"""formation_node with delayed inputs, in one process through an executor (docs/delay.md):
``delay_compensation: predict`` moves every input from its stamp to the tick's time, and the node
reports the neighbour poses' ages in its shutdown line."""
import numpy as np
import pytest
from helpers import CapturingLogger, spin_until

MS = 1_000_000


def _state(p, v=(0.0, 0.0, 0.0)):
    x = np.zeros(12)
    x[[6, 8, 10]] = p
    x[[7, 9, 11]] = v
    return x


def test_predict_feeds_the_law_every_input_moved_to_the_tick(rt_args):
    """Leader, its reference and two neighbours move at constant velocities; their samples are
    20–40 ms old. With predict, the published reference is the law applied to where each one is
    at the tick's time (exact for constant velocity), not where its newest sample says it was."""
    rt = rt_args("-r", "__ns:=/quad1", "-p", "scenario:=x", "-p", "index:=1", "-p", "rate_hz:=50.0",
                 "-p", "delay_compensation:=predict", "-p", "odom_timeout_s:=5.0", "-p", "max_stamp_age_s:=5.0")
    from tsquad_formation import delay
    from tsquad_formation.formation_node import FormationNode
    from tsquad_formation.logic import follower_reference
    from tsquad_msgs_py import convert
    from tsquad_msgs_py.msg import MultiDOFJointTrajectory, Odometry, PoseStamped
    node = FormationNode()
    cap = CapturingLogger(node.get_logger())
    node._impl._logger = cap
    probe = rt.Node("probe")
    pubs = {k: probe.create_publisher(Odometry if k == 0 else PoseStamped, f"/quad{k}/odom" if k == 0
                                      else f"/quad{k}/pose", 10) for k in range(4)}
    lref_pub = probe.create_publisher(MultiDOFJointTrajectory, "/quad0/reference", 10)
    got = []
    probe.create_subscription(MultiDOFJointTrajectory, "/quad1/reference", lambda m: got.append(m), 50)
    ex = rt.SingleThreadedExecutor()
    ex.add_node(node)
    ex.add_node(probe)
    assert spin_until(ex, lambda: all(p.get_subscription_count() >= 1 for p in pubs.values()))
    start = {0: [1.0, 0.0, 2.0], 1: [0.5, -1.4, 2.0], 2: [0.1, 1.2, 2.0], 3: [1.2, -0.9, 2.0]}
    vel = {0: [0.6, 0.2, 0.0], 1: [0.0, 0.0, 0.0], 2: [0.5, -0.3, 0.1], 3: [-0.4, 0.6, 0.0]}
    t0 = probe.get_clock().now().nanoseconds

    def at(k, t_ns):           # vehicle k's state at t (constant velocity from t0)
        return _state(np.add(start[k], np.multiply(vel[k], (t_ns - t0) * 1e-9)), vel[k])
    lr_at = at                 # the leader's reference runs on the leader (no tracking lag here)
    for s in (t0 - 40 * MS, t0 - 20 * MS):
        pubs[0].publish(convert.state_to_odometry(at(0, s), s, "map", "quad0/base_link"))
        lref_pub.publish(convert.reference_to_trajectory(lr_at(0, s), s, "map", accel=[0.0, 0.0, 0.0]))
        for k in (2, 3):
            pubs[k].publish(convert.state_to_pose_stamped(at(k, s), s, "map"))
    pubs[1].publish(convert.state_to_pose_stamped(at(1, t0 - 20 * MS), t0 - 20 * MS, "map"))
    assert spin_until(ex, lambda: len(node.leader.items) == 2 and len(node.leader_ref.items) == 2
                      and len(node.own.items) == 1 and all(len(b.items) == 2 for b in node.nb.values()))
    ready = probe.get_clock().now().nanoseconds
    assert spin_until(ex, lambda: any(convert.ns_from_stamp(m.header.stamp) > ready for m in got))
    msg = [m for m in got if convert.ns_from_stamp(m.header.stamp) > ready][0]
    t = convert.ns_from_stamp(msg.header.stamp)
    r = convert.trajectory_to_reference(msg)
    expect = follower_reference(node.sc, at(1, t0), at(0, t), [at(2, t), at(3, t)], lr_at(0, t),
                                index=1, neighbour_indices=[2, 3])
    np.testing.assert_allclose(r, expect, atol=1e-9)
    s1 = t0 - 20 * MS                                       # the law as printed: the newest samples
    as_printed = follower_reference(node.sc, at(1, t0), at(0, s1), [at(2, s1), at(3, s1)], lr_at(0, s1),
                                    index=1, neighbour_indices=[2, 3])
    # the leader's own move cancels in r_i = r_0 + (P_i − P_0) + τF; what is left is the change of
    # the forces with the inputs' 10–30 mm moves: millimetres, far above the 1e-9 of the match
    assert np.abs(r[[6, 8, 10]] - as_printed[[6, 8, 10]]).max() > 1e-3
    # ages of the neighbour poses as received: each sample was 20 or 40 ms old when published
    ages = delay.parse_age_line(node.age_line())
    assert set(ages) == {"/quad2/pose", "/quad3/pose"}
    for a in ages.values():
        assert a["received"] == 2 and a["p50_ms"] >= 20.0
    node.destroy_node()
    assert any(delay.AGE_LINE in text for lvl, text in cap.records if lvl == "info")


def test_a_bad_delay_compensation_stops_the_node_naming_it(rt_args):
    rt_args("-r", "__ns:=/quad1", "-p", "delay_compensation:=guess")
    from tsquad_formation.formation_node import FormationNode
    from tsquad_msgs_py.params_file import ConfigError
    with pytest.raises((ConfigError, ValueError)) as ei:
        FormationNode()
    assert "delay_compensation" in str(ei.value)


def test_launch_options_reach_the_formation_nodes():
    """tsquad launch --delay-compensation predict --input-timeout 1.0: both timeouts of every
    formation node (age at the tick and at the gate) follow, the controllers are untouched."""
    import argparse

    from tsquad_bringup.cli import launch
    ap = argparse.ArgumentParser()
    launch.register(ap.add_subparsers())
    args = ap.parse_args(["launch", "--delay-compensation", "predict", "--input-timeout", "1.0"])
    assert launch._node_params(args) == {"formation": {"delay_compensation": "predict", "odom_timeout_s": 1.0,
                                                       "max_stamp_age_s": 1.0}}
    assert launch._node_params(ap.parse_args(["launch"])) == {}
