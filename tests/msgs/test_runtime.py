"""The standalone runtime: two-process pub/sub of every type, names, params, QoS, /clock, discovery."""
import os
import subprocess
import sys
import time

import pytest
from samples import runtime_sample, topic_for

from tsquad_msgs_py import defs, select

HERE = os.path.dirname(os.path.abspath(__file__))


def spawn(*args, runtime=None):
    env = dict(os.environ, TSQUAD_RUNTIME=runtime) if runtime else None
    p = subprocess.Popen([sys.executable, os.path.join(HERE, "peer.py"), *args], stdout=subprocess.PIPE,
                         stdin=subprocess.PIPE, text=True, env=env)
    line = p.stdout.readline()
    assert line.startswith("READY"), line
    return p, line.split()[1:]


def spin_until(rt, ex, cond, timeout=15.0):
    deadline = time.monotonic() + timeout
    while not cond() and time.monotonic() < deadline:
        ex.spin_once(0.1)
    return cond()


@pytest.mark.parametrize("peer_runtime", ["same", "other"])
def test_every_type_between_two_processes(rt, peer_runtime):
    """"other": the peer runs on the other runtime (rclpy <-> standalone), the ROS 2 interop check."""
    from tsquad_msgs_py.msg import by_type_name
    other = "standalone" if rt.get_runtime_name() == "rclpy" else "rclpy"
    if peer_runtime == "other" and not select.rclpy_available():
        pytest.skip("rclpy is not importable on this machine (no ROS 2 Jazzy)")
    node = rt.Node("checker")
    got = {}
    for name in defs.PUBLIC:
        node.create_subscription(by_type_name(name), topic_for(name), lambda m, n=name: got.setdefault(n, m), 10)
    ex = rt.SingleThreadedExecutor()
    ex.add_node(node)
    p, _ = spawn("all_types", runtime=other if peer_runtime == "other" else None)
    try:
        assert spin_until(rt, ex, lambda: len(got) == len(defs.PUBLIC)), sorted(set(defs.PUBLIC) - set(got))
    finally:
        p.kill()
        p.wait()
    for name in defs.PUBLIC:
        assert got[name] == runtime_sample(name), name       # field by field, exact


def test_namespace_and_remap_from_command_line(rt):
    from tsquad_msgs_py.msg import String
    node = rt.Node("listener")
    got = []
    node.create_subscription(String, "/quad1/talk", lambda m: got.append(m.data), 10)
    ex = rt.SingleThreadedExecutor()
    ex.add_node(node)
    p, (fqn, topic) = spawn("chatter", "--ros-args", "-r", "__ns:=/quad1", "-r", "__node:=talker",
                            "-r", "chatter:=talk")
    try:
        assert fqn == "/quad1/talker" and topic == "/quad1/talk"
        assert spin_until(rt, ex, lambda: got)
        assert got[0] == "hello"
        # the child announces itself on ros_discovery_info, as a ROS 2 node would
        assert spin_until(rt, ex, lambda: ("talker", "/quad1") in node.get_node_names_and_namespaces())
    finally:
        p.kill()
        p.wait()


def test_parameters_from_cli_and_file(tmp_path):
    f = tmp_path / "params.yaml"
    f.write_text("/**:\n  ros__parameters:\n    rate_hz: 200.0\n    name: fleet\n    wrong: abc\n"
                 "/quad1/dyn:\n  ros__parameters:\n    gains: [1.0, 2.0]\n    enabled: true\n")
    from tsquad_msgs_py import runtime as rt
    rt.init(["prog", "--ros-args", "-r", "__ns:=/quad1", "--params-file", str(f), "-p", "rate_hz:=400"])
    try:
        n = rt.Node("dyn")
        assert n.declare_parameter("rate_hz", 1000.0, "physics rate").value == 400.0   # -p after file wins
        assert n.declare_parameter("name", "x").value == "fleet"
        assert n.declare_parameter("gains", [0.0]).value == [1.0, 2.0]
        assert n.declare_parameter("enabled", False).value is True
        assert n.declare_parameter("untouched", 3).value == 3
        assert n.get_parameter("rate_hz").value == 400.0
        assert n.describe_parameter("rate_hz").description == "physics rate"
        with pytest.raises(rt.ParameterTypeError, match="'wrong'.*params file"):
            n.declare_parameter("wrong", 1.5)      # params file gives a string for a double
        with pytest.raises(rt.ParameterNotDeclaredError, match="nope"):
            n.get_parameter("nope")
        with pytest.raises(rt.ParameterTypeError, match="'untouched'"):
            n.set_parameters([rt.Parameter("untouched", value="str")])
        other = rt.Node("dyn", namespace="/", cli_args=["--ros-args", "-r", "__ns:=/quad2"])
        assert other.get_fully_qualified_name() == "/quad2/dyn"   # node-local args win over global ones
    finally:
        rt.shutdown()


def test_best_effort_subscriber_receives_from_reliable_publisher(rt):
    from tsquad_msgs_py.msg import String
    pub_node, sub_node = rt.Node("pub"), rt.Node("sub")
    pub = pub_node.create_publisher(String, "qos_test", 10)                 # reliable (default)
    got = []
    sub = sub_node.create_subscription(String, "qos_test", lambda m: got.append(m.data), rt.qos_profile_sensor_data)
    assert pub.wait_for_subscribers(1, 5.0) and sub.get_publisher_count() == 1
    pub.publish(String(data="x"))
    ex = rt.SingleThreadedExecutor()
    ex.add_node(sub_node)
    assert spin_until(rt, ex, lambda: got) and got == ["x"]


def test_reliable_subscriber_does_not_match_best_effort_publisher(rt):
    from tsquad_msgs_py.msg import String
    a, b = rt.Node("a"), rt.Node("b")
    qos = rt.QoSProfile(depth=5, reliability=rt.ReliabilityPolicy.BEST_EFFORT)
    pub = a.create_publisher(String, "qos_mismatch", qos)
    b.create_subscription(String, "qos_mismatch", lambda m: None, 10)
    assert not pub.wait_for_subscribers(1, 1.0)     # requested reliable > offered best effort


def test_keep_last_depth_and_reliable_order(rt):
    from tsquad_msgs_py.msg import String
    node = rt.Node("kl")
    pub = node.create_publisher(String, "kl", 10)
    got = []
    node.create_subscription(String, "kl", lambda m: got.append(int(m.data)), rt.QoSProfile(depth=10))
    assert pub.wait_for_subscribers(1)
    for i in range(50):
        pub.publish(String(data=str(i)))        # nothing spins: the reader history keeps the last 10
    ex = rt.SingleThreadedExecutor()
    ex.add_node(node)
    assert spin_until(rt, ex, lambda: len(got) >= 10, 5)
    ex.spin_once(0.05)
    assert got == list(range(40, 50))


def test_transient_local_late_joiner(rt):
    from tsquad_msgs_py.msg import String
    node = rt.Node("latch")
    latched = rt.QoSProfile(depth=1, durability=rt.DurabilityPolicy.TRANSIENT_LOCAL)
    pub = node.create_publisher(String, "latched", latched)
    pub.publish(String(data="map"))
    got = []
    node.create_subscription(String, "latched", lambda m: got.append(m.data), latched)
    ex = rt.SingleThreadedExecutor()
    ex.add_node(node)
    assert spin_until(rt, ex, lambda: got, 5) and got == ["map"]


def test_node_arguments_are_ros_arguments_only_after_ros_args():
    """A node's cli_args parse as rcl parses them, on both runtimes: outside ``--ros-args`` a
    ``-p`` is not a parameter (rclpy ignored the composed vehicle's bare ``-p initial_position``
    and every vehicle started at the origin), while a bare ``name:=value`` is still a remap rule
    (deprecated syntax)."""
    from tsquad_msgs_py import runtime as rt
    rt.init(["p"])
    try:
        bare = rt.Node("bare", cli_args=["-p", "rate_hz:=7.0"], use_global_arguments=False)
        assert bare.declare_parameter("rate_hz", 1.0).value == 1.0
        ros = rt.Node("ros", cli_args=["--ros-args", "-p", "rate_hz:=7.0"], use_global_arguments=False)
        assert ros.declare_parameter("rate_hz", 1.0).value == 7.0
        old = rt.Node("old", namespace="/", cli_args=["__ns:=/quad5"], use_global_arguments=False)
        assert old.get_fully_qualified_name() == "/quad5/old"
    finally:
        rt.shutdown()


def test_sim_time_follows_clock(tmp_path):
    from tsquad_msgs_py import runtime as rt
    rt.init(["p", "--ros-args", "-p", "use_sim_time:=true"])
    try:
        from tsquad_msgs_py.msg import Clock, Time
        sim = rt.Node("sim")
        wall = rt.Node("wall", cli_args=["--ros-args", "-p", "use_sim_time:=false"], use_global_arguments=False)
        assert sim.get_parameter("use_sim_time").value is True
        assert sim.get_clock().now().nanoseconds == 0               # no /clock yet
        assert abs(wall.get_clock().now().nanoseconds - time.time_ns()) < 1e9
        pub = wall.create_publisher(Clock, "/clock", 10)
        ticks = []
        sim.create_timer(1.0, lambda: ticks.append(sim.get_clock().now().nanoseconds))   # 1 s of *sim* time
        ex = rt.SingleThreadedExecutor()
        ex.add_node(sim)
        for s in (42, 42.5, 43.2):
            pub.publish(Clock(clock=Time(sec=int(s), nanosec=int(round((s % 1) * 1e9)))))
            target = int(s * 1e9)
            assert spin_until(rt, ex, lambda: sim.get_clock().now().nanoseconds == target, 5)
        assert sim.get_clock().now().to_msg().sec == 43
        assert ex.spin_once(0.05) is None and len(ticks) >= 1
    finally:
        rt.shutdown()


def test_timer_1khz_never_early_and_future(rt):
    """1000 ticks of a 1 ms timer take at least 1 s (a timer must not fire early), and the
    future completes. How close to 1 s they come depends on machine load: bench/runtime.py
    and bench/graph.py measure that, a test cannot."""
    node = rt.Node("fast")
    n = [0]
    fut = rt.Future()

    def tick():
        n[0] += 1
        if n[0] == 1000:
            fut.set_result(time.monotonic())
    t0 = time.monotonic()
    node.create_timer(0.001, tick)
    ex = rt.SingleThreadedExecutor()
    ex.add_node(node)
    ex.spin_until_future_complete(fut, timeout_sec=60.0)
    assert fut.done()
    elapsed = fut.result() - t0
    assert elapsed >= 0.99, elapsed


def test_composition_two_nodes_one_executor(rt):
    from tsquad_msgs_py.msg import String
    a, b = rt.Node("a", namespace="/quad1"), rt.Node("b", namespace="/quad2")
    got = []
    b.create_subscription(String, "/shared", lambda m: got.append(m.data), 10)
    pub = a.create_publisher(String, "/shared", 10)
    ex = rt.SingleThreadedExecutor()
    ex.add_node(a)
    ex.add_node(b)
    pub.publish(String(data="hi"))
    assert spin_until(rt, ex, lambda: got)
    assert spin_until(rt, ex, lambda: {("a", "/quad1"), ("b", "/quad2")} <= set(a.get_node_names_and_namespaces()))


_READ_PUBLICATIONS = """
import sys, time
from cyclonedds.builtin import BuiltinDataReader, BuiltinTopicDcpsPublication
from cyclonedds.core import Policy
from cyclonedds.domain import DomainParticipant
from tsquad_msgs_py.standalone.config import domain_id
dp = DomainParticipant(domain_id())
r = BuiltinDataReader(dp, BuiltinTopicDcpsPublication)
end = time.monotonic() + 10
while time.monotonic() < end:
    # every endpoint of the domain: nodes now have ~14 more (services, rosout)
    eps = [s for s in r.read(5000) if s.topic_name == sys.argv[1]]
    if eps:
        ud = [p for p in eps[0].qos if isinstance(p, Policy.Userdata)]
        print(eps[0].type_name, ud[0].data.decode() if ud else "-")
        break
    time.sleep(0.05)
"""


def test_endpoints_carry_type_hash_user_data(rt):
    """Type name and USER_DATA of a publisher, read by a plain DDS participant in another process
    (on the rclpy runtime this is what rmw_cyclonedds_cpp announces: the two must agree)."""
    from tsquad_msgs_py import typehash
    from tsquad_msgs_py.msg import Odometry
    node = rt.Node("hashy")
    node.create_publisher(Odometry, "odom_hash", 10)
    r = subprocess.run([sys.executable, "-c", _READ_PUBLICATIONS, "rt/odom_hash"], capture_output=True,
                       text=True, timeout=30, env=dict(os.environ, TSQUAD_RUNTIME="standalone"))
    assert r.stdout.split() == ["nav_msgs::msg::dds_::Odometry_",
                                typehash.user_data("nav_msgs/msg/Odometry").decode()], r.stderr


def test_wrong_message_class_rejected(rt):
    from tsquad_msgs_py.msg import Odometry, String
    node = rt.Node("typed")
    pub = node.create_publisher(String, "typed", 10)
    with pytest.raises(TypeError, match="String"):
        pub.publish(Odometry())
    with pytest.raises(TypeError):
        node.create_publisher(dict, "typed2", 10)
