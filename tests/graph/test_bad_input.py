"""Bad input against running node processes (wall clock): NaN, wrong frames, stale stamps,
odometry and reference that stop. Asserts the warnings, the hover hold, the resume, and that
every node is still alive."""
import os
import signal
import time

import numpy as np
import pytest

from helpers import spin_until


def _start(tmp_path):
    from tsquad_msgs_py.params_file import config_dir
    from tsquad_bringup.launcher import Child, NodeSpec, child_env
    cfg = config_dir()
    fleet, nodes = cfg / "fleet.yaml", cfg / "nodes"
    specs = [
        NodeSpec("dynamics", "/quad0", "tsquad_dynamics.dynamics_node", [cfg / "quadrotor.yaml", fleet,
                 nodes / "dynamics.yaml"], {"initial_position": [1.0, 0.0, 2.0]}, sim_time=False),
        NodeSpec("controller", "/quad0", "tsquad_controller.controller_node",
                 [cfg / "quadrotor.yaml", cfg / "controller.yaml", fleet, nodes / "controller.yaml"], sim_time=False),
        NodeSpec("leader", "/quad0", "tsquad_formation.leader_node", [fleet, nodes / "leader.yaml"],
                 {"scenario": "x"}, sim_time=False),
        NodeSpec("formation", "/quad1", "tsquad_formation.formation_node", [fleet, nodes / "formation.yaml"],
                 {"scenario": "x", "index": 1}, sim_time=False),
    ]
    env = child_env("standalone")
    env["TSQUAD_PDEATHSIG"] = "1"
    return [Child(s, env, tmp_path) for s in specs]


@pytest.mark.timeout(120)
def test_bad_input_is_dropped_and_nodes_survive(tmp_path, rt_args):
    children = _start(tmp_path)
    try:
        rt = rt_args()
        from tsquad_msgs_py import convert
        from tsquad_msgs_py.msg import MultiDOFJointTrajectory, Odometry, WrenchStamped
        from tsquad_dynamics.params import load_quad_params
        p = load_quad_params()
        node = rt.Node("bad_publisher")
        odom0 = node.create_publisher(Odometry, "/quad0/odom", 10)
        odom1 = node.create_publisher(Odometry, "/quad1/odom", 10)
        ref0 = node.create_publisher(MultiDOFJointTrajectory, "/quad0/reference", 10)
        cmd0 = node.create_publisher(WrenchStamped, "/quad0/cmd_wrench", 10)
        cmds = []
        node.create_subscription(WrenchStamped, "/quad0/cmd_wrench", lambda m: cmds.append(m), 100)
        ex = rt.SingleThreadedExecutor()
        ex.add_node(node)
        # the vehicle flies (commands flow) before we start
        assert spin_until(ex, lambda: len(cmds) > 50, timeout=60), [c.tail() for c in children]
        now = lambda: node.get_clock().now().nanoseconds  # noqa: E731
        x = np.zeros(12)
        x[[6, 8, 10]] = [1.0, 0.0, 2.0]
        for _ in range(3):
            nan = convert.state_to_odometry(x, now(), "map", "quad0/base_link")
            nan.pose.pose.orientation.w = float("nan")
            for pub in (odom0, odom1):
                pub.publish(nan)
                pub.publish(convert.state_to_odometry(x, now(), "odom", "quad0/base_link"))          # wrong frame
                pub.publish(convert.state_to_odometry(x, now() - 10**10, "map", "quad0/base_link"))  # stale
            r = convert.reference_to_trajectory(x, now(), "map")
            r.points[0].transforms[0].translation.z = float("inf")
            ref0.publish(r)
            ref0.publish(convert.reference_to_trajectory(x, now(), "base_link"))
            ref0.publish(convert.reference_to_trajectory(x, now() - 10**10, "map"))
            bad = convert.command_to_wrench([p.m * p.g, 0, 0, 0], p.l, now(), "quad0/base_link")
            bad.wrench.torque.x = float("nan")
            cmd0.publish(bad)
            cmd0.publish(convert.command_to_wrench([p.m * p.g, 0, 0, 0], p.l, now(), "map"))
            empty = MultiDOFJointTrajectory()
            empty.header.frame_id = "map"
            ref0.publish(empty)                  # no points: cannot be converted -> dropped
            spin_until(ex, lambda: False, timeout=0.2)

        def log(i):
            return children[i].log_path.read_text(errors="replace")

        assert spin_until(ex, lambda: "NaN/inf" in log(1) and "is not 'map'" in log(1) and "stale" in log(1))
        # dynamics keeps only the latest command (depth 1) and the controller publishes at 100 Hz:
        # repeat each bad command until the plant has seen (and dropped) one
        for make, needle in ((lambda: bad, "NaN/inf"),
                             (lambda: convert.command_to_wrench([p.m * p.g, 0, 0, 0], p.l, now(), "map"),
                              "is not 'quad0/base_link'")):
            def sent_and_seen(make=make, needle=needle):
                cmd0.publish(make())
                return needle in log(0)
            assert spin_until(ex, sent_and_seen, timeout=10)
        assert spin_until(ex, lambda: "NaN/inf" in log(3) and "stale" in log(3))
        # odometry stops: the controller holds the level hover thrust and says so, then resumes
        os.kill(children[0].pid, signal.SIGSTOP)
        try:
            assert spin_until(ex, lambda: "no fresh odometry" in log(1), timeout=10)
            n = len(cmds)
            assert spin_until(ex, lambda: len(cmds) >= n + 3)
            u = convert.wrench_to_command(cmds[-1], p.l)
            np.testing.assert_allclose(u, [p.m * p.g, 0, 0, 0], atol=1e-9)
        finally:
            os.kill(children[0].pid, signal.SIGCONT)
        assert spin_until(ex, lambda: "odometry is back" in log(1), timeout=10)
        # the reference stops (leader paused): hover hold, then tracking again
        os.kill(children[2].pid, signal.SIGSTOP)
        try:
            assert spin_until(ex, lambda: "holding hover" in log(1).split("odometry is back")[-1], timeout=10)
        finally:
            os.kill(children[2].pid, signal.SIGCONT)
        assert spin_until(ex, lambda: "reference is back" in log(1).split("odometry is back")[-1], timeout=10)
        # warnings are rate limited: far fewer lines than bad messages + ticks
        assert log(1).count("[WARN]") < 40
        assert all(c.poll() is None for c in children), [(c.spec.fqn, c.poll(), c.tail()) for c in children]
    finally:
        from tsquad_bringup.launcher import stop_all
        stop_all(children, grace_int=10.0)
    assert all(c.poll() == 0 for c in children), [(c.spec.fqn, c.poll()) for c in children]


@pytest.mark.timeout(60)
@pytest.mark.parametrize("module,args,needle", [
    ("tsquad_dynamics.dynamics_node", ["-p", "odom_rate_hz:=0.0"], "odom_rate_hz"),
    ("tsquad_formation.leader_node", ["-p", "scenario:=/nonexistent/s.yaml"], "s.yaml"),
    ("tsquad_controller.controller_node", ["-p", "ops:=nope"], "nope"),
])
def test_malformed_parameter_exits_2_naming_it(tmp_path, module, args, needle):
    import subprocess
    import sys
    from tsquad_bringup.launcher import child_env
    r = subprocess.run([sys.executable, "-m", module, "--ros-args", *args], env=child_env("standalone"),
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2, r.stderr
    assert needle in r.stderr and "not starting" in r.stderr
