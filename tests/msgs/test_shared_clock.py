"""One /clock subscription per composed process (``runtime.share_sim_clock``, standalone runtime):
every node of the share follows /clock, one DDS reader serves them all, and a node that leaves
(destroyed, or use_sim_time off) leaves the others following /clock."""
import pytest

from test_runtime import spin_until


def _clock_readers(node) -> int:
    return sum(1 for s in node._impl.subscriptions if s.topic_name == "/clock")


def _publish(rt, ex, pub, nodes, sec):
    from tsquad_msgs_py.msg import Clock, Time
    pub.publish(Clock(clock=Time(sec=sec, nanosec=0)))
    return spin_until(rt, ex, lambda: all(n.get_clock().now().nanoseconds == sec * 10**9 for n in nodes), 5)


def test_shared_clock_sets_every_node_and_survives_its_owner():
    from tsquad_msgs_py import runtime as rt
    rt.init(["p", "--ros-args", "-p", "use_sim_time:=true"])
    try:
        if rt.get_runtime_name() != "standalone":
            pytest.skip("the standalone runtime's composition (rclpy keeps a TimeSource per node)")
        from tsquad_msgs_py.msg import Clock
        a, b, c = rt.Node("a"), rt.Node("b"), rt.Node("c")
        wall = rt.Node("wall", cli_args=["-p", "use_sim_time:=false"], use_global_arguments=False)
        pub = wall.create_publisher(Clock, "/clock", 10)
        assert [_clock_readers(n) for n in (a, b, c)] == [1, 1, 1]
        assert rt.share_sim_clock([a, b, c, wall]) == 2            # wall has none to share
        assert [_clock_readers(n) for n in (a, b, c)] == [1, 0, 0]
        ex = rt.SingleThreadedExecutor()
        for n in (a, b, c):
            ex.add_node(n)
        assert _publish(rt, ex, pub, [a, b, c], 7)
        # b leaves sim time: its clock is the wall clock again, a and c still follow /clock
        b.set_parameters([rt.Parameter("use_sim_time", value=False)])
        assert abs(b.get_clock().now().nanoseconds - wall.get_clock().now().nanoseconds) < 10**9
        assert _publish(rt, ex, pub, [a, c], 8)
        # the owner goes: c subscribes on its own and follows /clock
        a.destroy_node()
        assert _clock_readers(c) == 1
        assert _publish(rt, ex, pub, [c], 9)
        assert c.get_clock().now().nanoseconds == 9 * 10**9
    finally:
        rt.shutdown()
