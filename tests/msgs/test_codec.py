"""The generated XCDR1 codecs must produce exactly cyclonedds-python's (= rmw_cyclonedds's) bytes."""
import pytest
from cyclonedds.idl import Endianness
from samples import sample

from tsquad_msgs_py import defs
from tsquad_msgs_py.idl import message_class


@pytest.mark.parametrize("name", list(defs.MESSAGES))
def test_bytes_equal_generic_serializer(name):
    m = sample(name)
    assert m.serialize() == m.generic_serialize()
    assert message_class(name).deserialize(m.serialize()) == m


@pytest.mark.parametrize("name", list(defs.MESSAGES))
def test_defaults_roundtrip(name):
    m = message_class(name)()
    assert m.serialize() == m.generic_serialize()
    assert message_class(name).deserialize(m.serialize()) == m


@pytest.mark.parametrize("name", ["nav_msgs/msg/Odometry", "visualization_msgs/msg/MarkerArray",
                                  "trajectory_msgs/msg/MultiDOFJointTrajectory"])
def test_big_endian_input_decoded(name):
    m = sample(name, seed=3)
    be = m.generic_serialize(endianness=Endianness.Big)
    assert be[:2] == b"\x00\x00"
    assert message_class(name).deserialize(be) == m


def test_wire_layout_of_time_and_header():
    Header = message_class("std_msgs/msg/Header")
    h = Header()
    h.stamp.sec, h.stamp.nanosec, h.frame_id = -2, 300_000_000, "odom"
    b = h.serialize()
    # CDR_LE header, int32 sec, uint32 nanosec, uint32 len incl NUL, bytes, NUL
    assert b == b"\x00\x01\x00\x00" + (-2).to_bytes(4, "little", signed=True) + (300_000_000).to_bytes(4, "little") \
        + (5).to_bytes(4, "little") + b"odom\x00"


def test_type_names_and_defaults():
    Odom = message_class("nav_msgs/msg/Odometry")
    assert Odom.__idl_typename__ == "nav_msgs::msg::dds_::Odometry_"
    o = Odom()
    assert o.pose.pose.orientation.w == 1.0 and len(o.pose.covariance) == 36 and o.child_frame_id == ""


def test_bad_value_is_reported_with_type():
    m = message_class("geometry_msgs/msg/Point")(x="nope")
    with pytest.raises(TypeError, match="geometry_msgs/msg/Point"):
        m.serialize()
    cov = message_class("geometry_msgs/msg/PoseWithCovariance")(covariance=[0.0] * 35)
    with pytest.raises(TypeError, match="36"):
        cov.serialize()


@pytest.mark.skipif(not __import__("tsquad_msgs_py.select", fromlist=["x"]).rclpy_available(),
                    reason="rclpy is not importable on this machine (no ROS 2 Jazzy)")
def test_bytes_equal_rclpy_serialize_message():
    """The same values serialized by rmw (rclpy.serialization) and by the standalone codec: same bytes."""
    import json
    import os
    import subprocess
    import sys
    code = ("import json; from rclpy.serialization import serialize_message; from samples import runtime_sample;"
            "from tsquad_msgs_py import defs;"
            "print(json.dumps({n: serialize_message(runtime_sample(n, seed=s)).hex()"
            " for n in defs.PUBLIC for s in (4,)}))")
    r = subprocess.run([sys.executable, "-c", code], env=dict(os.environ, TSQUAD_RUNTIME="rclpy"),
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    ros = json.loads(r.stdout)
    for name in defs.PUBLIC:
        mine = sample(name, seed=4).serialize()
        theirs = bytes.fromhex(ros[name])
        assert mine == theirs, name
        assert message_class(name).deserialize(theirs) == sample(name, seed=4), name


def test_a_process_compiles_only_the_types_it_uses():
    """Codecs are generated per type on first use, with the types nested in it (issue 13: all
    of them at start-up cost every process ~0.12 s); a nested type is compiled once."""
    import json
    import os
    import subprocess
    import sys
    code = ("from tsquad_msgs_py import codec\n"
            "from tsquad_msgs_py.idl import message_class\n"
            "from tsquad_msgs_py.msg import Odometry\n"
            "assert not codec._CODECS['<'].done, codec._CODECS['<'].done\n"
            "de = codec.decoder('nav_msgs/msg/Odometry', message_class)\n"
            "m = de(Odometry(child_frame_id='quad1/base_link').serialize())\n"
            "assert m.child_frame_id == 'quad1/base_link'\n"
            "import json; print(json.dumps([sorted(codec._CODECS[e].done) for e in '<>']))\n")
    env = dict(os.environ, TSQUAD_RUNTIME="standalone")     # the generated codec is the standalone runtime's
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60, env=env)
    assert out.returncode == 0, out.stderr
    le, be = json.loads(out.stdout.strip().splitlines()[-1])
    assert set(le) == {"nav_msgs/msg/Odometry", "std_msgs/msg/Header", "builtin_interfaces/msg/Time",
                       "geometry_msgs/msg/PoseWithCovariance", "geometry_msgs/msg/Pose", "geometry_msgs/msg/Point",
                       "geometry_msgs/msg/Quaternion", "geometry_msgs/msg/TwistWithCovariance",
                       "geometry_msgs/msg/Twist", "geometry_msgs/msg/Vector3"}
    assert be == []          # big-endian decoders are compiled on the first big-endian sample
