"""Stamp-only inputs (issue 13): ``codec.header_stamp_ns`` reads the header of a serialized sample
without decoding the rest, and ``nodekit.create_stamp_subscription`` (raw subscriptions, both
runtimes) hands a node just that — what the lock-step clock counts answers with."""
import pytest
from cyclonedds.idl import Endianness
from samples import sample
from test_runtime import spin_until

from tsquad_msgs_py import defs
from tsquad_msgs_py.codec import DecodeError, header_stamp_ns
from tsquad_msgs_py.idl import message_class

#: every message type whose first field is a std_msgs/Header
HEADED = [n for n, fields in defs.MESSAGES.items() if fields and fields[0][1] == defs.HEADER]


def test_every_header_first_type_is_covered():
    assert {"nav_msgs/msg/Odometry", "geometry_msgs/msg/WrenchStamped", "geometry_msgs/msg/PoseStamped",
            "trajectory_msgs/msg/MultiDOFJointTrajectory"} <= set(HEADED)


@pytest.mark.parametrize("name", HEADED)
@pytest.mark.parametrize("endian", [Endianness.Little, Endianness.Big])
def test_stamp_read_from_the_bytes_is_the_decoded_stamp(name, endian):
    m = sample(name, seed=5)
    m.header.stamp.sec, m.header.stamp.nanosec = 1_234_567, 890_123_456
    data = m.generic_serialize(endianness=endian)
    assert header_stamp_ns(data, name) == 1_234_567 * 1_000_000_000 + 890_123_456
    assert header_stamp_ns(bytearray(data), name) == header_stamp_ns(data, name)


def test_negative_seconds_are_signed():
    H = message_class("std_msgs/msg/Header")
    h = H()
    h.stamp.sec, h.stamp.nanosec, h.frame_id = -2, 5, "map"
    assert header_stamp_ns(h.serialize()) == -2 * 1_000_000_000 + 5


def test_malformed_headers_are_refused_with_the_reason():
    m = sample("geometry_msgs/msg/WrenchStamped", seed=2)
    good = m.serialize()
    n = int.from_bytes(good[12:16], "little")
    cases = {
        "too short": good[:15],
        "unsupported encapsulation": b"\x00\x07" + good[2:],
        "does not fit": good[:12] + (len(good)).to_bytes(4, "little") + good[16:],
        "does not end in NUL": good[:15 + n] + b"x" + good[16 + n:],
        "length 0": good[:12] + (0).to_bytes(4, "little") + good[16:],
    }
    for what, data in cases.items():
        with pytest.raises(DecodeError) as exc:
            header_stamp_ns(data, "geometry_msgs/msg/WrenchStamped")
        assert "WrenchStamped" in str(exc.value), what
    with pytest.raises(DecodeError, match="not bytes"):
        header_stamp_ns("text")


def test_raw_subscription_gets_the_serialized_sample(rt):
    from tsquad_msgs_py.msg import PoseStamped
    node = rt.Node("raw_reader")
    ex = rt.SingleThreadedExecutor()
    ex.add_node(node)
    got = []
    node.create_subscription(PoseStamped, "/raw_pose", got.append, 10, raw=True)
    pub = node.create_publisher(PoseStamped, "/raw_pose", 10)
    msg = PoseStamped()
    msg.header.stamp.sec, msg.header.frame_id, msg.pose.position.y = 7, "map", -2.5
    assert spin_until(rt, ex, lambda: pub.get_subscription_count() >= 1)
    pub.publish(msg)
    assert spin_until(rt, ex, lambda: got)
    assert isinstance(got[0], bytes)
    back = message_class("geometry_msgs/msg/PoseStamped").deserialize(got[0])
    assert (back.header.stamp.sec, back.header.frame_id, back.pose.position.y) == (7, "map", -2.5)


def test_read_subscription_hands_over_the_read_values_on_both_runtimes(rt):
    """The same (stamp, frame, values, strings) whether read from the bytes (standalone) or taken
    from the message (rclpy); on the standalone runtime a sample the reader refuses is dropped,
    named with its writer and counted, as the message decoder's refusals are."""
    import numpy as np

    from tsquad_msgs_py import convert
    from tsquad_msgs_py.codec import stamped_reader, stamped_values
    from tsquad_msgs_py.msg import Odometry
    from tsquad_msgs_py.nodekit import create_read_subscription
    node = rt.Node("read_sub")
    ex = rt.SingleThreadedExecutor()
    ex.add_node(node)
    got = []
    name = "nav_msgs/msg/Odometry"
    create_read_subscription(node, Odometry, "/read_odom", got.append, 10, stamped_reader(name), stamped_values(name))
    pub = node.create_publisher(Odometry, "/read_odom", 10)
    assert spin_until(rt, ex, lambda: pub.get_subscription_count() >= 1)
    x = np.arange(12) * 0.1 - 0.4
    msg = convert.state_to_odometry(x, 3_000_000_123, "map", "quad3/base_link")
    pub.publish(msg)
    assert spin_until(rt, ex, lambda: got)
    stamp, frame, values, strings = got[0]
    assert (stamp, frame, strings) == (3_000_000_123, "map", ("quad3/base_link",))
    assert np.array_equal(convert.odometry_values_to_state(values), convert.odometry_to_state(msg))
    assert np.allclose(convert.odometry_values_to_state(values), x, atol=1e-12)
    if rt.get_runtime_name() == "standalone":       # Cyclone passes a non-UTF-8 string; the reader does not
        warned = []
        node._logger.warning = lambda text, **_: warned.append(text)
        data = message_class(name)(header=message_class("std_msgs/msg/Header")(frame_id="ab")).serialize()
        data = data[:16] + b"\xff" + data[17:]      # frame_id "\xffb": not UTF-8
        pub.publish_serialized(data)
        assert spin_until(rt, ex, lambda: warned)
        assert "dropped malformed sample on /read_odom from writer" in warned[0] and "UTF-8" in warned[0]
        assert node.input_diagnostics()["/read_odom"]["malformed"] == 1
        assert len(got) == 1


def test_bytes_subscription_hands_over_the_wire_bytes_and_drops_what_its_reader_refuses(rt):
    """What the recording launcher takes (``nodekit.create_bytes_subscription``): the sample's bytes
    exactly as the writer serialized them, with the values read from them, on both runtimes; a sample
    the reader refuses is neither handed over nor lost silently: a warning names the topic."""
    import numpy as np

    from tsquad_msgs_py import convert
    from tsquad_msgs_py.codec import stamped_reader
    from tsquad_msgs_py.msg import Odometry
    from tsquad_msgs_py.nodekit import create_bytes_subscription
    node = rt.Node("bytes_sub")
    warned = []
    if rt.get_runtime_name() == "standalone":
        node._logger.warning = lambda text, **_: warned.append(text)
    else:
        class Logger:
            def warning(self, text, **_):
                warned.append(text)
        node.get_logger = Logger
    ex = rt.SingleThreadedExecutor()
    ex.add_node(node)
    got = []
    name = "nav_msgs/msg/Odometry"
    create_bytes_subscription(node, Odometry, "/bytes_odom", got.append, 10, stamped_reader(name))
    pub = node.create_publisher(Odometry, "/bytes_odom", 10)
    assert spin_until(rt, ex, lambda: pub.get_subscription_count() >= 1)
    x = np.arange(12) * 0.1 - 0.4
    wire = convert.state_to_odometry(x, 5_000_000_007, "map", "quad1/base_link", msg=message_class(name)()).serialize()
    pub.publish(wire)
    assert spin_until(rt, ex, lambda: got)
    data, (stamp, frame, values, strings) = got[0]
    assert bytes(data) == wire
    assert (stamp, frame, strings) == (5_000_000_007, "map", ("quad1/base_link",))
    assert np.allclose(convert.odometry_values_to_state(values), x, atol=1e-12)
    bad = wire[:16] + b"\xff" + wire[17:]          # frame_id "\xffap": not UTF-8
    pub.publish(bad)
    pub.publish(wire)                               # after it: the reader goes on
    assert spin_until(rt, ex, lambda: warned and len(got) == 2)
    assert "dropped malformed sample on /bytes_odom" in warned[0] and "UTF-8" in warned[0]
    assert bytes(got[1][0]) == wire
    node.destroy_node()


@pytest.mark.parametrize("name", ["geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/WrenchStamped",
                                  "nav_msgs/msg/Odometry"])
@pytest.mark.parametrize("endian", [Endianness.Little, Endianness.Big])
def test_stamped_reader_gives_the_decoded_header_and_values(name, endian):
    from tsquad_msgs_py.codec import stamped_reader
    m = sample(name, seed=6)
    data = m.generic_serialize(endianness=endian)
    stamp, frame, values, strings = stamped_reader(name)(data)
    full = message_class(name).deserialize(data)
    assert stamp == full.header.stamp.sec * 1_000_000_000 + full.header.stamp.nanosec
    assert frame == full.header.frame_id
    if name.endswith("PoseStamped"):
        p, o = full.pose.position, full.pose.orientation
        assert (values, strings) == ((p.x, p.y, p.z, o.x, o.y, o.z, o.w), ())
    elif name.endswith("WrenchStamped"):
        f, t = full.wrench.force, full.wrench.torque
        assert (values, strings) == ((f.x, f.y, f.z, t.x, t.y, t.z), ())
    else:
        pp, tw = full.pose, full.twist
        want = (pp.pose.position.x, pp.pose.position.y, pp.pose.position.z, pp.pose.orientation.x,
                pp.pose.orientation.y, pp.pose.orientation.z, pp.pose.orientation.w, *pp.covariance,
                tw.twist.linear.x, tw.twist.linear.y, tw.twist.linear.z, tw.twist.angular.x,
                tw.twist.angular.y, tw.twist.angular.z, *tw.covariance)
        assert (values, strings) == (want, (full.child_frame_id,))
    for frame_len in (0, 1, 2, 3, 7):               # every alignment of what follows the frame_id
        m.header.frame_id = "f" * frame_len
        if name.endswith("Odometry"):
            m.child_frame_id = "c" * (7 - frame_len)
        data = m.serialize()
        got = stamped_reader(name)(data)
        assert got[1:3] == (m.header.frame_id, values)
        assert got == (stamp, m.header.frame_id, values, strings if not name.endswith("Odometry")
                       else (m.child_frame_id,))


@pytest.mark.parametrize("name", ["geometry_msgs/msg/PoseStamped", "nav_msgs/msg/Odometry"])
def test_stamped_reader_refuses_what_the_decoder_refuses(name):
    from tsquad_msgs_py.codec import stamped_reader
    read, decode = stamped_reader(name), message_class(name).deserialize
    good = sample(name, seed=2).serialize()
    n = int.from_bytes(good[12:16], "little")
    bad = {
        "truncated": good[:-8],
        "trailing bytes": good + b"\x00" * 8,
        "not UTF-8": good[:16] + b"\xff" + good[17:],
        "unterminated": good[:15 + n] + b"x" + good[16 + n:],
        "encapsulation": b"\x00\x09" + good[2:],
    }
    if name.endswith("Odometry"):                   # the child_frame_id after the header
        p = 16 + n
        p += -(p - 4) % 4
        bad["child_frame_id not UTF-8"] = good[:p + 4] + b"\xff" + good[p + 5:]
    for what, data in bad.items():
        with pytest.raises(DecodeError):
            decode(data)
        with pytest.raises(DecodeError):
            read(data)
    with pytest.raises(ValueError, match="does not begin with a std_msgs/Header"):
        stamped_reader("geometry_msgs/msg/Pose")
    with pytest.raises(ValueError, match="not a fixed-size field"):
        stamped_reader("visualization_msgs/msg/Marker")     # sequences


@pytest.mark.parametrize("name", ["geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/WrenchStamped",
                                  "nav_msgs/msg/Odometry"])
def test_values_from_a_message_are_the_values_read_from_its_bytes(name):
    from tsquad_msgs_py.codec import stamped_reader, stamped_values
    m = sample(name, seed=9)
    assert stamped_values(name)(m) == stamped_reader(name)(m.serialize())


@pytest.mark.parametrize("endian", [Endianness.Little, Endianness.Big])
def test_clock_read_from_the_bytes_is_the_decoded_time(endian):
    """``codec.clock_ns``: what every sim-time node reads from /clock at the control rate."""
    from tsquad_msgs_py.codec import clock_msg_ns, clock_ns
    C = message_class("rosgraph_msgs/msg/Clock")
    for sec, nanosec in ((0, 0), (1_234_567, 890_123_456), (-3, 7), (2**31 - 1, 999_999_999)):
        m = C()
        m.clock.sec, m.clock.nanosec = sec, nanosec
        data = m.generic_serialize(endianness=endian)
        full = C.deserialize(data)
        assert clock_ns(data) == full.clock.sec * 1_000_000_000 + full.clock.nanosec
        assert clock_ns(data) == sec * 1_000_000_000 + nanosec
        assert clock_ns(bytearray(data)) == clock_ns(memoryview(data)) == clock_ns(data)
        assert clock_msg_ns(full) == clock_ns(data)          # what rclpy's path takes from the message


def test_clock_reader_refuses_what_the_decoder_refuses():
    from tsquad_msgs_py.codec import clock_ns
    C = message_class("rosgraph_msgs/msg/Clock")
    good = C().serialize()
    assert len(good) == 12
    bad = {"truncated": good[:11], "empty": b"", "trailing bytes": good + b"\x00" * 4,
           "encapsulation": b"\x00\x09" + good[2:], "XCDR2": b"\x00\x07" + good[2:]}
    for what, data in bad.items():
        with pytest.raises(DecodeError):
            C.deserialize(data)
        with pytest.raises(DecodeError, match="Clock"):
            clock_ns(data)
    assert clock_ns(good + b"\x00" * 3) == C.deserialize(good + b"\x00" * 3).clock.sec * 1_000_000_000
    with pytest.raises(DecodeError, match="not bytes"):
        clock_ns("text")
