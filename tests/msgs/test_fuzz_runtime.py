"""Per-sample handling of malformed input in the standalone runtime (issue 12), in one process:
a bad sample taken in the same batch as good ones is dropped and counted on its own, the good
ones are delivered, the warning names topic, writer GUID and reason (at most one per second),
and destroy_node logs the totals."""
import os
import time

import pytest

pytestmark = pytest.mark.skipif(os.environ.get("TSQUAD_RUNTIME") != "standalone",
                                reason="the standalone runtime's own input handling")


class Capture:
    def __init__(self, logger):
        self.inner, self.lines = logger, []
        logger_warning = logger.warning

        def warning(msg, **kw):
            self.lines.append(str(msg))
            return logger_warning(msg, **kw)
        logger.warning = warning


def _setup(rt, topic="/fz/odom"):
    from tsquad_msgs_py.msg import Odometry
    node = rt.Node("fuzz_sub")
    got = []
    sub = node.create_subscription(Odometry, topic, got.append, rt.QoSProfile(depth=100))
    pub_node = rt.Node("fuzz_pub")
    pub = pub_node.create_publisher(Odometry, topic, rt.QoSProfile(depth=100))
    assert pub.wait_for_subscribers(1, 10.0)
    ex = rt.SingleThreadedExecutor()
    ex.add_node(node)
    return node, sub, pub, ex, got


def _odom(i):
    from tsquad_msgs_py.msg import Odometry
    m = Odometry()
    m.header.frame_id, m.child_frame_id = "map", "quad1/base_link"
    m.pose.pose.position.x = float(i)
    return m


def _bad_utf8(m):
    d = m.serialize()
    return d[:16] + b"\xc3\x28" + d[18:]          # header.frame_id = b"\xc3\x28p"


def _spin_until(ex, cond, timeout=10.0):
    deadline = time.monotonic() + timeout
    while not cond() and time.monotonic() < deadline:
        ex.spin_once(0.05)
    return cond()


def _guid(writer):
    b = writer.guid.bytes
    return ".".join(b[i:i + 4].hex() for i in range(0, 16, 4))


def test_bad_sample_in_a_batch_does_not_take_the_good_ones_down(rt):
    node, sub, pub, ex, got = _setup(rt)
    cap = Capture(node.get_logger())
    # written before anything spins: the reader holds all five and takes them in one batch
    pub.publish(_odom(1))
    pub.publish(_bad_utf8(_odom(2)))
    pub.publish(_odom(3))
    pub.publish(_odom(4).serialize() + b"\x07" * 8)      # trailing junk
    pub.publish(_odom(5))
    assert _spin_until(ex, lambda: len(got) == 3 and sub.decode_errors == 2)
    assert [m.pose.pose.position.x for m in got] == [1.0, 3.0, 5.0]
    diag = node.input_diagnostics()
    assert diag["/fz/odom"]["malformed"] == 2
    assert "bytes after the end of the message" in diag["/fz/odom"]["last_reason"]
    # one warning (rate limit), naming topic, writer GUID, field and reason
    assert len(cap.lines) == 1, cap.lines
    w = cap.lines[0]
    assert "/fz/odom" in w and _guid(pub._writer) in w and "header.frame_id" in w and "UTF-8" in w


def test_warnings_rate_limited_to_one_per_second_and_summary_at_destroy(rt, monkeypatch):
    node, sub, pub, ex, got = _setup(rt, "/fz/odom2")
    cap = Capture(node.get_logger())
    for i in range(20):
        pub.publish(_bad_utf8(_odom(i)))
    pub.publish(_odom(99))
    assert _spin_until(ex, lambda: got and sub.decode_errors == 20)
    assert len(cap.lines) == 1
    # a second later the next bad sample warns again and says how many went unreported
    real = time.monotonic
    monkeypatch.setattr(time, "monotonic", lambda: real() + 1.5)   # instead of sleeping 1 s
    pub.publish(_bad_utf8(_odom(100)))
    assert _spin_until(ex, lambda: sub.decode_errors == 21)
    assert len(cap.lines) == 2 and "+19 more" in cap.lines[1]
    node.destroy_node()
    assert "input diagnostics" in cap.lines[-1] and "/fz/odom2: 21" in cap.lines[-1]
    assert cap.lines[-1].count("\n") == 0
    node.destroy_node()                      # idempotent: no second summary
    assert sum("input diagnostics" in line for line in cap.lines) == 1


def test_clean_node_logs_no_summary(rt):
    node, sub, pub, ex, got = _setup(rt, "/fz/odom3")
    cap = Capture(node.get_logger())
    pub.publish(_odom(1))
    assert _spin_until(ex, lambda: got)
    assert node.input_diagnostics() == {"/fz/odom3": {"malformed": 0, "last_reason": None}}
    node.destroy_node()
    assert cap.lines == []


def test_structurally_broken_samples_are_refused_by_cyclone_at_the_writer(rt):
    """What cyclonedds-python itself refuses (it normalizes every sample on write and on
    receive), so only 'parseable but wrong' bytes (bad UTF-8, junk tail, odd encapsulation)
    can reach the decoder through a Cyclone reader; the decoder checks everything anyway."""
    node, sub, pub, ex, got = _setup(rt, "/fz/odom4")
    d = _odom(1).serialize()
    for bad in (d[:-8], d[:12] + b"\xf0\xff\xff\xff" + d[16:], b"\x00\x01\x00"):
        with pytest.raises(ValueError, match="refused"):
            pub.publish(bad)
    with pytest.raises(TypeError, match="expects Odometry"):
        pub.publish("not a message")


def test_malformed_graph_announcement_does_not_break_the_node_list(rt):
    """ros_discovery_info is writable by any participant: a bad announcement is skipped."""
    from tsquad_msgs_py.standalone import discovery
    node = rt.Node("graph_probe")
    ctx = node.context
    good = discovery.message_class(discovery.TYPE)(gid=discovery.gid(ctx.participant.guid))
    d = good.serialize()
    bad = d + b"\x05" * 8                                # junk after the announcement
    from tsquad_msgs_py.standalone import dds_private
    assert dds_private.write_raw(ctx.graph._writer, bad) == 0
    ctx.graph.publish()                                  # and the real announcement after it
    # same participant: Cyclone delivers both to the graph reader synchronously on write
    assert ("graph_probe", "/") in node.get_node_names_and_namespaces()
    assert ctx.graph.malformed == 1
