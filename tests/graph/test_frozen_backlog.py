"""A frozen node that resumes drops its stale backlog at the input gate instead of acting on it.

In-process (a frozen process is one whose executor does not run): a controller on sim time answers
odometry at t = 1.00 s; then, while it is not spun, the world goes on — odometry stamped 1.01 …
1.20 s queues in its reader (keep-last 5) and the clock moves to 2.00 s. When it runs again, the
backlog is 0.80 s old against max_stamp_age_s = 0.5 s. Which it takes first — the clock or the
backlog — is the executor's order; either way a gate drops it: the controller's own (it takes the
clock first), or the plant's (it answers the backlog with its stale stamps, and the dynamics node's
gate — the same ``InputGate`` with the same 0.5 s — drops every such command). The next fresh
odometry is answered at once.
(The multi-process flight in test_faults.py freezes a controller with SIGSTOP; what queues there
depends on the kernel's socket buffers, so it asserts the failsafe and the recovery instead.)
"""
import numpy as np
from helpers import spin_until


def test_resumed_controller_drops_the_stale_backlog_and_answers_fresh_odometry(rt_args):
    rt = rt_args("-r", "__ns:=/quad1", "-p", "use_sim_time:=true", "-p", "max_stamp_age_s:=0.5")
    from tsquad_controller.controller_node import ControllerNode
    from tsquad_msgs_py import convert
    from tsquad_msgs_py import msg as M
    ctrl = ControllerNode()
    probe = rt.Node("probe")
    clock = probe.create_publisher(M.Clock, "/clock", 10)
    odom = probe.create_publisher(M.Odometry, "/quad1/odom", 50)
    ref = probe.create_publisher(M.MultiDOFJointTrajectory, "/quad1/reference", 10)
    cmds = []
    probe.create_subscription(M.WrenchStamped, "/quad1/cmd_wrench", lambda m: cmds.append(m), 100)
    ex_ctrl, ex_probe = rt.SingleThreadedExecutor(), rt.SingleThreadedExecutor()
    ex_ctrl.add_node(ctrl)
    ex_probe.add_node(probe)
    assert spin_until(ex_ctrl, lambda: odom.get_subscription_count() >= 1 and clock.get_subscription_count() >= 1
                      and ref.get_subscription_count() >= 1)
    x = np.zeros(12)
    x[[6, 8, 10]] = (0.5, -1.4, 2.0)

    def tick(t_s):
        c = M.Clock()
        c.clock.sec, c.clock.nanosec = divmod(int(round(t_s * 1e9)), 1_000_000_000)
        clock.publish(c)

    def send_odom(t_s):
        odom.publish(convert.state_to_odometry(x, int(round(t_s * 1e9)), "map", "quad1/base_link"))

    tick(1.0)
    assert spin_until(ex_ctrl, lambda: ctrl.get_clock().now().nanoseconds == 1_000_000_000)
    ref.publish(convert.reference_to_trajectory(x, 990_000_000, "map"))
    send_odom(1.0)
    assert spin_until(ex_ctrl, lambda: ctrl.commands >= 1)
    # frozen: the controller does not run while the backlog queues and the clock moves on
    for k in range(1, 21):
        send_odom(1.0 + 0.01 * k)
    tick(2.0)
    spin_until(ex_probe, lambda: False, timeout=0.5)             # the samples reach its reader meanwhile
    dropped0 = ctrl.odom_gate.dropped
    backlog = lambda: [m for m in cmds if 1.0 < convert.ns_from_stamp(m.header.stamp) / 1e9 <= 1.2 + 1e-9]  # noqa: E731

    def handled():
        ex_probe.spin_once(timeout_sec=0.01)
        return ctrl.odom_gate.dropped - dropped0 + len(backlog()) >= 5
    assert spin_until(ex_ctrl, handled, timeout=5.0)     # the 5 queued samples: dropped or answered
    assert ctrl.get_clock().now().nanoseconds == 2_000_000_000
    from tsquad_msgs_py.nodekit import InputGate, Warner
    plant_gate = InputGate(Warner(probe.get_logger()), "quad1/base_link", 0.5)     # dynamics_node's gate
    for m in backlog():                                  # what it answered from the backlog never flies
        assert "stale" in (plant_gate.check("/quad1/cmd_wrench", m.header, [m.wrench.force.z], 2_000_000_000) or "")
    n = len(cmds)
    ref.publish(convert.reference_to_trajectory(x, 1_990_000_000, "map"))
    send_odom(2.0)
    def answered():
        ex_probe.spin_once(timeout_sec=0.01)
        return not ctrl.blind and any(convert.ns_from_stamp(m.header.stamp) == 2_000_000_000 for m in cmds[n:])
    assert spin_until(ex_ctrl, answered)                 # fresh odometry: closed-loop control again
    fresh = [m for m in cmds[n:] if convert.ns_from_stamp(m.header.stamp) == 2_000_000_000][-1]
    assert plant_gate.check("/quad1/cmd_wrench", fresh.header, [fresh.wrench.force.z], 2_000_000_000) is None
    ctrl.destroy_node()
    probe.destroy_node()
