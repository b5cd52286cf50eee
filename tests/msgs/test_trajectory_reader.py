"""``wire_bytes.trajectory_reader``: a MultiDOFJointTrajectory reference read from its bytes (the
controller's and the formation nodes' 50 Hz input; issue 13) gives what the full decode gives,
and refuses every sample the full decode refuses (issue 12: no malformed sample gets through)."""
import random
import struct

import numpy as np
import pytest
from cyclonedds.idl import Endianness

from tsquad_msgs_py import convert
from tsquad_msgs_py.codec import DecodeError
from tsquad_msgs_py.idl import message_class
from tsquad_msgs_py.wire_bytes import TRAJECTORY, trajectory_reader, trajectory_values

M = message_class(TRAJECTORY)
POINT = message_class("trajectory_msgs/msg/MultiDOFJointTrajectoryPoint")
TF = message_class("geometry_msgs/msg/Transform")
TW = message_class("geometry_msgs/msg/Twist")


def _random_trajectory(rng: random.Random):
    """Every shape the type allows, small: 0-3 joint names of 0-5 characters, 0-3 points of 0-2
    transforms, velocities and accelerations each, a frame_id of 0-7 characters (each alignment)."""
    m = M()
    m.header.stamp.sec, m.header.stamp.nanosec = rng.randint(-5, 10**6), rng.randint(0, 999_999_999)
    m.header.frame_id = "f" * rng.randint(0, 7)
    m.joint_names = ["j" * rng.randint(0, 5) for _ in range(rng.randint(0, 3))]

    def tf():
        t = TF()
        t.translation.x, t.translation.y, t.translation.z = (rng.uniform(-9, 9) for _ in range(3))
        t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w = (rng.uniform(-1, 1) for _ in range(4))
        return t

    def tw():
        t = TW()
        t.linear.x, t.linear.y, t.linear.z = (rng.uniform(-9, 9) for _ in range(3))
        t.angular.x, t.angular.y, t.angular.z = (rng.uniform(-9, 9) for _ in range(3))
        return t
    m.points = [POINT(transforms=[tf() for _ in range(rng.randint(0, 2))],
                      velocities=[tw() for _ in range(rng.randint(0, 2))],
                      accelerations=[tw() for _ in range(rng.randint(0, 2))]) for _ in range(rng.randint(0, 3))]
    return m


def _outcome(fn, data):
    try:
        return fn(data)
    except DecodeError:
        return "refused"


@pytest.mark.parametrize("endian", [Endianness.Little, Endianness.Big])
def test_read_from_the_bytes_is_the_decoded_first_point(endian):
    rng, read = random.Random(3), trajectory_reader()
    shapes = set()
    for _ in range(200):
        m = _random_trajectory(rng)
        data = m.generic_serialize(endianness=endian)
        got = read(data)
        full = M.deserialize(data)
        assert got == trajectory_values(full) == trajectory_values(m)
        stamp, frame, tf, vel, acc = got
        assert (stamp, frame) == (m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec, m.header.frame_id)
        if m.points and m.points[0].transforms:
            t = m.points[0].transforms[0]
            assert tf == (t.translation.x, t.translation.y, t.translation.z,
                          t.rotation.x, t.rotation.y, t.rotation.z, t.rotation.w)
        if m.points and m.points[0].accelerations:
            a = m.points[0].accelerations[0]
            assert acc == (a.linear.x, a.linear.y, a.linear.z, a.angular.x, a.angular.y, a.angular.z)
        shapes.add((tf is None, vel is None, acc is None, len(m.points) > 1))
    # every None / not-None combination was read, and samples with points after the first
    assert {sh[:3] for sh in shapes} == {(a, b, c) for a in (True, False) for b in (True, False) for c in (True, False)}
    assert any(sh[3] for sh in shapes)


def test_refuses_what_the_decoder_refuses():
    """Truncations, lengths overwritten with small, huge and random values, trailing bytes: the
    reader refuses exactly the samples the full decode refuses, and reads the others the same."""
    rng, read = random.Random(5), trajectory_reader()
    refused = accepted = 0
    for _ in range(150):
        data = _random_trajectory(rng).serialize()
        for _ in range(20):
            b = bytearray(data)
            op = rng.randrange(3)
            if op == 0:
                b = b[:rng.randrange(len(b))]
            elif op == 1 and len(b) > 8:
                i = rng.randrange(4, len(b) - 3) & ~3
                b[i:i + 4] = struct.pack("<I", rng.choice([0, 1, 2, 3, 5, 100, 2**31, rng.randrange(2**32)]))
            else:
                b += b"\0" * rng.randint(1, 9)
            want = _outcome(lambda d: trajectory_values(M.deserialize(d)), bytes(b))
            got = _outcome(read, bytes(b))
            assert repr(got) == repr(want)          # repr: a NaN read from overwritten bytes equals itself
            refused += want == "refused"
            accepted += want != "refused"
    assert refused > 1000 and accepted > 300     # both outcomes well represented
    with pytest.raises(DecodeError, match="encapsulation"):
        read(b"\x00\x09" + M().serialize()[2:])


@pytest.mark.standalone_only    # .serialize() is the standalone class's; on rclpy test_nodes reads the nodes' bytes
def test_reference_from_the_read_values_is_the_message_reference():
    x = np.linspace(-1.0, 1.0, 12)
    x[[0, 2, 4]] = (0.1, -0.2, 0.3)                 # attitude within the quaternion's one-to-one range
    m = convert.reference_to_trajectory(x, 7_000_000_000, "map", accel=[1.0, 2.0, 3.0])
    stamp, frame, tf, vel, acc = trajectory_reader()(m.serialize())
    assert (stamp, frame, acc) == (7_000_000_000, "map", (1.0, 2.0, 3.0, 0.0, 0.0, 0.0))
    np.testing.assert_allclose(convert.trajectory_values_to_reference(tf, vel), x, atol=1e-12)
    np.testing.assert_array_equal(convert.trajectory_values_to_reference(tf, vel), convert.trajectory_to_reference(m))
    m.points[0].velocities = []
    ref = convert.trajectory_values_to_reference(*trajectory_reader()(m.serialize())[2:4])
    np.testing.assert_allclose(ref[[1, 3, 5, 7, 9, 11]], 0.0)
    with pytest.raises(ValueError, match="no point/transform"):
        convert.trajectory_values_to_reference(None, None)


@pytest.mark.standalone_only    # .serialize() is the standalone class's; on rclpy test_nodes reads the nodes' bytes
def test_reference_bytes_are_the_serialized_message():
    """What the formation and leader nodes publish: the bytes of reference_to_trajectory's message,
    for every alignment of what follows the frame_id, with and without an acceleration."""
    rng = np.random.default_rng(8)
    for k in range(40):
        x, frame = rng.uniform(-2.0, 2.0, 12), "m" * (k % 10)
        accel = rng.uniform(-3.0, 3.0, 3) if k % 2 else None
        stamp = int(rng.integers(0, 10**12))
        data = convert.reference_to_trajectory_bytes(x, stamp, frame, accel=accel)
        assert data == convert.reference_to_trajectory(x, stamp, frame, accel=accel).serialize()
        assert len(data) % 4 == 0
        got = trajectory_reader()(data)
        assert got[:2] == (stamp, frame)
        np.testing.assert_array_equal(got[4][:3], accel if accel is not None else np.zeros(3))
