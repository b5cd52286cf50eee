"""Bad input against running node processes (wall clock): NaN, wrong frames, stale stamps,
odometry and reference that stop. Asserts the warnings, the hover hold, the resume, and that
every node is still alive."""
import os
import signal

import numpy as np
import pytest
from helpers import spin_until


def _start(tmp_path):
    from tsquad_bringup.graph.fleet import NodeSpec
    from tsquad_bringup.graph.processes import Child, child_env
    from tsquad_msgs_py.params_file import config_dir
    cfg = config_dir()
    fleet, nodes = cfg / "fleet.yaml", cfg / "nodes"
    specs = [
        NodeSpec("dynamics", "/quad0", "tsquad_dynamics.dynamics_node", [cfg / "quadrotor.yaml", fleet,
                 nodes / "dynamics.yaml"], params={"initial_position": [1.0, 0.0, 2.0]}, sim_time=False),
        NodeSpec("controller", "/quad0", "tsquad_controller.controller_node",
                 [cfg / "quadrotor.yaml", cfg / "controller.yaml", fleet, nodes / "controller.yaml"], sim_time=False),
        NodeSpec("leader", "/quad0", "tsquad_formation.leader_node", [fleet, nodes / "leader.yaml"],
                 params={"scenario": "x"}, sim_time=False),
        NodeSpec("formation", "/quad1", "tsquad_formation.formation_node", [fleet, nodes / "formation.yaml"],
                 params={"scenario": "x", "index": 1}, sim_time=False),
    ]
    env = child_env("standalone")
    env["TSQUAD_PDEATHSIG"] = "1"
    return [Child(s, env, tmp_path) for s in specs]


def _tracking(log: str) -> bool:
    """The controller follows a fresh reference: no hover hold in its log since its last resume
    (at start-up it holds until the leader's first reference arrives)."""
    return log.rfind("holding hover") <= log.rfind("reference is back")


class Rig:
    """The four node processes, a test node publishing bad input at them, and the commands seen."""

    def __init__(self, children, rt, node, ex, cmds, p):
        self.children, self.rt, self.node, self.ex, self.cmds, self.p = children, rt, node, ex, cmds, p
        from tsquad_msgs_py import msg as M
        self.pub = {t: node.create_publisher(cls, t, 10) for t, cls in (
            ("/quad0/odom", M.Odometry), ("/quad1/odom", M.Odometry),
            ("/quad0/reference", M.MultiDOFJointTrajectory), ("/quad0/cmd_wrench", M.WrenchStamped))}
        self.x = np.zeros(12)
        self.x[[6, 8, 10]] = [1.0, 0.0, 2.0]

    def now(self) -> int:
        return self.node.get_clock().now().nanoseconds

    def log(self, i: int) -> str:
        return self.children[i].log_path.read_text(errors="replace")

    def until(self, cond, timeout=10.0) -> bool:
        return spin_until(self.ex, cond, timeout)


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    """Started once for the module's cases; stopped (and checked for exit code 0) at the end."""
    tmp = tmp_path_factory.mktemp("bad_input")
    children = _start(tmp)
    from tsquad_dynamics.params import load_quad_params
    from tsquad_msgs_py import msg as M
    from tsquad_msgs_py import runtime as rt
    rt.init(["test"])
    try:
        node = rt.Node("bad_publisher")
        cmds = []
        node.create_subscription(M.WrenchStamped, "/quad0/cmd_wrench", lambda m: cmds.append(m), 100)
        ex = rt.SingleThreadedExecutor()
        ex.add_node(node)
        r = Rig(children, rt, node, ex, cmds, load_quad_params())
        # the vehicle flies (commands flow) on the leader's reference before any case starts
        assert r.until(lambda: len(cmds) > 50 and _tracking(r.log(1)), timeout=60), [c.tail() for c in children]
        yield r
        assert all(c.poll() is None for c in children), [(c.spec.fqn, c.poll(), c.tail()) for c in children]
    finally:
        from tsquad_bringup.graph.processes import stop_all
        stop_all(children, grace_int=10.0)
        rt.shutdown()
    assert all(c.poll() == 0 for c in children), [(c.spec.fqn, c.poll()) for c in children]


@pytest.mark.timeout(60)
def test_nan_wrong_frame_and_stale_odometry_are_dropped_by_controller_and_formation(rig):
    from tsquad_msgs_py import convert
    x, now = rig.x, rig.now
    for _ in range(3):
        nan = convert.state_to_odometry(x, now(), "map", "quad0/base_link")
        nan.pose.pose.orientation.w = float("nan")
        for topic in ("/quad0/odom", "/quad1/odom"):
            rig.pub[topic].publish(nan)
            rig.pub[topic].publish(convert.state_to_odometry(x, now(), "odom", "quad0/base_link"))          # frame
            rig.pub[topic].publish(convert.state_to_odometry(x, now() - 10**10, "map", "quad0/base_link"))  # stale
        rig.until(lambda: False, timeout=0.2)
    assert rig.until(lambda: "NaN/inf" in rig.log(1) and "is not 'map'" in rig.log(1) and "stale" in rig.log(1))
    assert rig.until(lambda: "NaN/inf" in rig.log(3) and "stale" in rig.log(3))


@pytest.mark.timeout(60)
def test_bad_references_are_dropped_by_the_controller(rig):
    from tsquad_msgs_py import convert
    from tsquad_msgs_py import msg as M
    x, now, pub = rig.x, rig.now, rig.pub["/quad0/reference"]
    before = rig.log(1).count("/quad0/reference")
    for _ in range(3):
        r = convert.reference_to_trajectory(x, now(), "map")
        r.points[0].transforms[0].translation.z = float("inf")
        pub.publish(r)
        pub.publish(convert.reference_to_trajectory(x, now(), "base_link"))
        pub.publish(convert.reference_to_trajectory(x, now() - 10**10, "map"))
        empty = M.MultiDOFJointTrajectory()
        empty.header.frame_id = "map"
        pub.publish(empty)                  # no points: cannot be converted -> dropped
        rig.until(lambda: False, timeout=0.2)
    assert rig.until(lambda: rig.log(1).count("/quad0/reference") > before)
    tail = rig.log(1)
    assert "dropped a message on /quad0/reference" in tail and "is not 'map'" in tail


@pytest.mark.timeout(60)
def test_bad_commands_are_dropped_by_dynamics(rig):
    from tsquad_msgs_py import convert
    p, now = rig.p, rig.now
    bad = convert.command_to_wrench([p.m * p.g, 0, 0, 0], p.l, now(), "quad0/base_link")
    bad.wrench.torque.x = float("nan")
    # dynamics keeps only the latest command (depth 1) and the controller publishes at 100 Hz:
    # repeat each bad command until the plant has seen (and dropped) one
    for make, needle in ((lambda: bad, "NaN/inf"),
                         (lambda: convert.command_to_wrench([p.m * p.g, 0, 0, 0], p.l, now(), "map"),
                          "is not 'quad0/base_link'")):
        def sent_and_seen(make=make, needle=needle):
            rig.pub["/quad0/cmd_wrench"].publish(make())
            return needle in rig.log(0)
        assert rig.until(sent_and_seen, timeout=10)


@pytest.mark.timeout(60)
def test_odometry_stops_open_loop_hover_thrust_then_resumes(rig):
    from tsquad_msgs_py import convert
    p = rig.p
    os.kill(rig.children[0].pid, signal.SIGSTOP)
    try:
        assert rig.until(lambda: "no fresh odometry" in rig.log(1), timeout=10)
        n = len(rig.cmds)
        assert rig.until(lambda: len(rig.cmds) >= n + 3)
        u = convert.wrench_to_command(rig.cmds[-1], p.l)
        np.testing.assert_allclose(u, [p.m * p.g, 0, 0, 0], atol=1e-9)     # level hover thrust m g
    finally:
        os.kill(rig.children[0].pid, signal.SIGCONT)
    assert rig.until(lambda: "odometry is back" in rig.log(1), timeout=10)


@pytest.mark.timeout(60)
def test_reference_stops_hover_hold_then_tracking_again(rig):
    # tracking when the leader stops (a hold still running would log no new one)
    assert rig.until(lambda: _tracking(rig.log(1)), timeout=10), rig.log(1)[-1500:]
    mark = len(rig.log(1))
    os.kill(rig.children[2].pid, signal.SIGSTOP)
    try:
        assert rig.until(lambda: "holding hover" in rig.log(1)[mark:], timeout=10), \
            (rig.log(1)[mark:][-1500:], rig.children[2].tail())
    finally:
        os.kill(rig.children[2].pid, signal.SIGCONT)
    assert rig.until(lambda: "reference is back" in rig.log(1)[mark:], timeout=10), rig.log(1)[mark:][-1500:]


@pytest.mark.timeout(30)
def test_warnings_are_rate_limited(rig):
    # every case above sent dozens of bad messages and the watchdog ticks at 20 Hz; one warning
    # per second and kind keeps the log far shorter than that
    assert 0 < rig.log(1).count("[WARN]") < 40


@pytest.mark.timeout(60)
@pytest.mark.parametrize("module,args,needle", [
    ("tsquad_dynamics.dynamics_node", ["-p", "odom_rate_hz:=0.0"], "odom_rate_hz"),
    ("tsquad_formation.leader_node", ["-p", "scenario:=/nonexistent/s.yaml"], "s.yaml"),
    ("tsquad_controller.controller_node", ["-p", "ops:=nope"], "nope"),
])
def test_malformed_parameter_exits_2_naming_it(tmp_path, module, args, needle):
    import subprocess
    import sys

    from tsquad_bringup.graph.processes import child_env
    r = subprocess.run([sys.executable, "-m", module, "--ros-args", *args], env=child_env("standalone"),
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2, r.stderr
    assert needle in r.stderr and "not starting" in r.stderr
