"""count_publishers / count_subscribers: the domain's endpoints per topic, as rclpy counts them.

The standalone runtime keeps them from the DDS built-in topics incrementally
(``standalone/census.py``); these follow endpoints of a peer process and of this one as they
come and go."""
import gc

from test_runtime import spawn, spin_until


def test_counts_follow_a_peer_process_up_and_down(rt):
    from tsquad_msgs_py.msg import String
    node = rt.Node("counter")
    ex = rt.SingleThreadedExecutor()
    ex.add_node(node)
    assert node.count_publishers("/chatter") == 0
    peer, _ = spawn("chatter")
    try:
        assert spin_until(rt, ex, lambda: node.count_publishers("/chatter") == 1), node.count_publishers("/chatter")
        sub = node.create_subscription(String, "/chatter", lambda m: None, 10)
        # rclpy's graph cache learns of its own process's endpoints from discovery, on
        # another thread, so even this node's new reader is awaited, not assumed
        assert spin_until(rt, ex, lambda: node.count_subscribers("/chatter") == 1), node.count_subscribers("/chatter")
        assert node.count_publishers("/chatter") == 1      # asking again changes nothing
        assert node.count_publishers("/other_topic") == 0
    finally:
        peer.stdin.close()          # the peer shuts down cleanly: its endpoints are disposed
        peer.wait(timeout=30)
    assert spin_until(rt, ex, lambda: node.count_publishers("/chatter") == 0), node.count_publishers("/chatter")
    assert node.count_subscribers("/chatter") == 1
    node.destroy_subscription(sub)


def test_counts_of_this_process_endpoints_per_topic(rt):
    from tsquad_msgs_py.msg import PoseStamped
    node = rt.Node("counter")
    ex = rt.SingleThreadedExecutor()
    ex.add_node(node)
    others = [node.create_publisher(PoseStamped, f"/pose_{k}", 10) for k in range(40)]
    mine = [node.create_publisher(PoseStamped, "/pose_x", 10) for _ in range(3)]
    assert spin_until(rt, ex, lambda: node.count_publishers("/pose_x") == 3), node.count_publishers("/pose_x")
    assert spin_until(rt, ex, lambda: node.count_publishers("/pose_7") == 1), node.count_publishers("/pose_7")
    assert node.count_subscribers("/pose_x") == 0
    node.destroy_publisher(mine.pop())
    gc.collect()
    assert spin_until(rt, ex, lambda: node.count_publishers("/pose_x") == 2), node.count_publishers("/pose_x")
    assert len(others) == 40
