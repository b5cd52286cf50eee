"""``wire_bytes.stamped_writer``: the plant's odometry and the controller's command written as
bytes (issue 13) are the bytes of the message's own serializer, and read back to what was written."""
import numpy as np
import pytest
from cyclonedds.idl import Endianness
from samples import sample

from tsquad_msgs_py import convert
from tsquad_msgs_py.codec import stamped_reader
from tsquad_msgs_py.idl import message_class
from tsquad_msgs_py.wire_bytes import stamped_writer

TYPES = ["geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/WrenchStamped", "nav_msgs/msg/Odometry"]


@pytest.mark.parametrize("name", TYPES)
@pytest.mark.parametrize("endian", [Endianness.Little, Endianness.Big])
def test_writing_what_was_read_gives_the_serialized_message(name, endian):
    read, write = stamped_reader(name), stamped_writer(name)
    for seed in range(1, 4):
        m = sample(name, seed=seed)
        for frame_len in range(8):                  # every alignment of what follows each string
            m.header.frame_id = "f" * frame_len
            if name.endswith("Odometry"):
                m.child_frame_id = "c" * ((seed + frame_len) % 6)
            got = read(m.generic_serialize(endianness=endian))
            data = write(*got)
            assert data == m.serialize()            # little-endian, whatever the sample it was read from
            assert len(data) % 4 == 0 and read(data) == got


def test_a_wrong_count_of_values_or_strings_is_refused():
    write = stamped_writer("nav_msgs/msg/Odometry")
    with pytest.raises(ValueError, match="84 values and 1 strings given, the type has 85 and 1"):
        write(0, "map", (0.0,) * 84, ("base_link",))
    with pytest.raises(ValueError, match="does not begin with a std_msgs/Header"):
        stamped_writer("geometry_msgs/msg/Pose")


@pytest.mark.standalone_only    # .serialize() is the standalone class's; on rclpy test_nodes reads the nodes' bytes
def test_the_nodes_outputs_are_their_messages_bytes():
    rng = np.random.default_rng(4)
    for k in range(50):
        x, stamp = rng.uniform(-1.0, 1.0, 12), int(rng.integers(0, 10**12))
        frame, child = "m" * (k % 9), f"quad{k}/base_link"
        assert convert.state_to_odometry_bytes(x, stamp, frame, child) == \
            convert.state_to_odometry(x, stamp, frame, child).serialize()
        u = rng.uniform(-5.0, 5.0, 4)
        assert convert.command_to_wrench_bytes(u, 0.23, stamp, child) == \
            convert.command_to_wrench(u, 0.23, stamp, child).serialize()
    state = convert.odometry_values_to_state(stamped_reader("nav_msgs/msg/Odometry")(
        convert.state_to_odometry_bytes(x, stamp, frame, child))[2])
    np.testing.assert_allclose(state, x, atol=1e-12)      # the controller's reading inverts the plant's writing
    with pytest.raises(ValueError, match="4 elements"):
        convert.command_to_wrench_bytes([1.0, 2.0], 0.23, 0)
    assert message_class("nav_msgs/msg/Odometry").deserialize(
        convert.state_to_odometry_bytes(x, stamp, frame, child)).child_frame_id == child
