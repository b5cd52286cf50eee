"""/rosout (rcl_interfaces/msg/Log): every node's log records, with its name and severity, as rclpy."""
import os
import time

import pytest

needs_standalone = pytest.mark.skipif(os.environ.get("TSQUAD_RUNTIME") != "standalone",
                                      reason="checks the standalone runtime's DDS writer")


def collect(rt, node, want, timeout=10.0):
    """Subscribe to /rosout as `ros2 topic echo` with rosout's QoS; spin until `want(records)`."""
    from tsquad_msgs_py.msg import Log
    got = []
    qos = rt.QoSProfile(depth=1000, durability=rt.DurabilityPolicy.TRANSIENT_LOCAL)
    node.create_subscription(Log, "/rosout", got.append, qos)
    ex = rt.SingleThreadedExecutor()
    ex.add_node(node)
    deadline = time.monotonic() + timeout
    while not want(got) and time.monotonic() < deadline:
        ex.spin_once(0.1)
    return got


def test_records_carry_name_level_and_caller(rt):
    n = rt.Node("talker", namespace="/quad4")
    n.get_logger().info("starting up")
    n.get_logger().warning("rate low: 95 Hz")
    n.get_logger().error("lost odometry")
    n.get_logger().debug("not shown at info level")
    n.get_logger().get_child("gate").info("from a child logger")
    listener = rt.Node("listener")
    mine = lambda recs: [r for r in recs if r.name.startswith("quad4.talker")]   # noqa: E731
    recs = mine(collect(rt, listener, lambda g: len(mine(g)) >= 4))
    assert [(r.name, r.level, r.msg) for r in recs] == [
        ("quad4.talker", 20, "starting up"), ("quad4.talker", 30, "rate low: 95 Hz"),
        ("quad4.talker", 40, "lost odometry"), ("quad4.talker.gate", 20, "from a child logger")]
    r = recs[0]
    assert r.file.endswith("test_rosout.py") and r.function == "test_records_carry_name_level_and_caller"
    assert r.line > 0
    assert abs(r.stamp.sec + r.stamp.nanosec * 1e-9 - time.time()) < 60


def test_late_subscriber_gets_earlier_records(rt):
    """Transient local: `ros2 topic echo /rosout` started after the node still sees what it logged."""
    n = rt.Node("early")
    n.get_logger().warning("logged before anyone listened")
    listener = rt.Node("late_listener")
    recs = collect(rt, listener, lambda g: any(r.name == "early" for r in g))
    assert [(r.level, r.msg) for r in recs if r.name == "early"] == [(30, "logged before anyone listened")]


def test_level_from_command_line_filters_rosout_too():
    """In its own process: --log-level is process-global, and on rclpy rcl keeps debug logging on after
    shutdown, where the next node's initialisation logs to /rosout before it exists (segfault)."""
    import subprocess
    import sys
    code = ("from test_rosout import collect\n"
            "from tsquad_msgs_py import runtime as rt\n"
            "rt.init(['prog', '--ros-args', '--log-level', 'debug'])\n"
            "n = rt.Node('chatty')\n"
            "n.get_logger().debug('debug shown')\n"
            "recs = collect(rt, rt.Node('ear'), lambda g: any(r.name == 'chatty' for r in g))\n"
            "print('RESULT', [(r.level, r.msg) for r in recs if r.name == 'chatty'])\n"
            "rt.shutdown()\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60,
                       cwd=os.path.dirname(os.path.abspath(__file__)))
    assert "RESULT [(10, 'debug shown')]" in r.stdout, r.stdout[-2000:] + r.stderr[-2000:]


@needs_standalone
def test_writer_qos_is_rclpy_rosout_qos(rt):
    """rcl_qos_profile_rosout_default: reliable, transient local, keep-last 1000, lifespan 10 s."""
    from cyclonedds.builtin import BuiltinDataReader, BuiltinTopicDcpsPublication
    from cyclonedds.core import Policy
    from cyclonedds.domain import DomainParticipant

    from tsquad_msgs_py import typehash
    n = rt.Node("qos_check")
    quiet = rt.Node("quiet", enable_rosout=False)
    dp = DomainParticipant(int(os.environ["ROS_DOMAIN_ID"]))
    rd = BuiltinDataReader(dp, BuiltinTopicDcpsPublication)
    want = {bytes(p._writer.guid.bytes) for p in n._impl.publishers if p.topic_name == "/rosout"}
    assert len(want) == 1
    assert not [p for p in quiet._impl.publishers if p.topic_name == "/rosout"]
    deadline, ep = time.monotonic() + 10, None
    from cyclonedds.core import InstanceState, ReadCondition, SampleState, ViewState, WaitSet
    ws = WaitSet(dp)
    ws.attach(ReadCondition(rd, SampleState.Any | ViewState.Any | InstanceState.Any))
    while ep is None and time.monotonic() < deadline:
        ws.wait(int(0.5e9))
        ep = next((s for s in rd.take(100) if bytes(s.key.bytes) in want), None)
    assert ep is not None and ep.topic_name == "rt/rosout" and ep.type_name == "rcl_interfaces::msg::dds_::Log_"
    q = ep.qos
    assert q[Policy.Lifespan].lifespan == 10_000_000_000
    assert q[Policy.Durability] == Policy.Durability.TransientLocal
    assert q[Policy.History] == Policy.History.KeepLast(1000)
    assert isinstance(q[Policy.Reliability], Policy.Reliability.Reliable)
    assert q[Policy.Userdata].data == typehash.user_data("rcl_interfaces/msg/Log")
