"""Hot-path samples read from and written to their bytes, without message objects (issue 13).

The counterparts of ``codec.stamped_reader`` for what it cannot read and for the way out:

- :func:`trajectory_reader` / :func:`trajectory_values`: the first point of a
  ``trajectory_msgs/MultiDOFJointTrajectory`` (the 50 Hz references the controller and the
  formation nodes read), with every check of the full decoder;
- :func:`trajectory_bytes`: the one-point reference a formation or leader node publishes;
- :func:`stamped_writer`: the inverse of ``codec.stamped_reader`` for the header-first fixed-layout
  types (the plant's Odometry, the controller's WrenchStamped).

Every writer gives the bytes of the message's own serializer (XCDR1 little-endian, padded to a
multiple of 4; tests/msgs/test_trajectory_reader.py, tests/msgs/test_stamped_writer.py); both
runtimes' ``publish`` takes bytes as a serialized sample (docs/runtime.md).
"""
from __future__ import annotations

import struct

from .codec import MAX_TRAILING, DecodeError, _header_start, _length, _stamped_runs, _string

TRAJECTORY = "trajectory_msgs/msg/MultiDOFJointTrajectory"
#: bytes on the wire of one geometry_msgs/Transform (7 float64) and one Twist (6 float64)
_TRANSFORM_SIZE, _TWIST_SIZE = 56, 48
#: fewest bytes of one MultiDOFJointTrajectoryPoint: three sequence lengths and a Duration
_POINT_LEAST = 20
_F7 = {0: struct.Struct(">7d"), 1: struct.Struct("<7d")}
_F6 = {0: struct.Struct(">6d"), 1: struct.Struct("<6d")}


def _count(data, pos: int, kind: int, least: int, what: str):
    """(n, position after it) of the uint32 length of a sequence at ``pos`` whose elements take at
    least ``least`` bytes each; refused as the decoder refuses it (no room, or too long for the sample)."""
    end = len(data)
    n, pos = _length(data, pos, kind, TRAJECTORY, what)
    if n * least > end - pos:
        raise DecodeError(TRAJECTORY, pos - 4, f"{what}: {n} elements of at least {least} bytes but "
                          f"{end - pos} bytes left")
    return n, pos


def _fixed_seq(data, pos: int, kind: int, size: int, first, what: str):
    """(the first element's values or None, position after it) of a sequence of fixed ``size``-byte
    structs of float64 at ``pos`` (``first``: their struct, or None to skip them)."""
    n, pos = _count(data, pos, kind, size, what)
    if not n:
        return None, pos
    pos += -(pos - 4) % 8
    if pos + n * size > len(data):
        raise DecodeError(TRAJECTORY, pos, f"{what}: {n} x {size} bytes do not fit after their alignment")
    return (first[kind].unpack_from(data, pos) if first is not None else None), pos + n * size


def trajectory_reader():
    """``read(data) -> (stamp_ns, frame_id, transform, velocity, acceleration)`` for a serialized
    ``trajectory_msgs/MultiDOFJointTrajectory``, without building the message: the first point's
    first transform (7 values: translation x, y, z, rotation x, y, z, w), velocity and acceleration
    (6 values each: linear x, y, z, angular x, y, z), each None where its sequence (or ``points``)
    is empty. The references the controller and the formation nodes read at 50 Hz are one point
    (``convert.reference_to_trajectory``); the generic decode built ~15 objects for each.

    Every part of the sample is checked as ``codec.decoder`` checks it (the encapsulation, each string,
    each sequence length against the bytes left, at most ``MAX_TRAILING`` bytes after the end), so it
    refuses what the decoder refuses, raising :class:`DecodeError`."""
    def read(data):
        data, kind, stamp = _header_start(data, TRAJECTORY)
        frame, pos = _string(data, 12, kind, TRAJECTORY, "header.frame_id")
        names, pos = _count(data, pos, kind, 5, "joint_names")
        for _ in range(names):
            _text, pos = _string(data, pos, kind, TRAJECTORY, "a joint name")
        points, pos = _count(data, pos, kind, _POINT_LEAST, "points")
        tf = vel = acc = None
        for i in range(points):
            f7, f6 = (_F7, _F6) if i == 0 else (None, None)     # later points: checked, not read
            t, pos = _fixed_seq(data, pos, kind, _TRANSFORM_SIZE, f7, "transforms")
            v, pos = _fixed_seq(data, pos, kind, _TWIST_SIZE, f6, "velocities")
            a, pos = _fixed_seq(data, pos, kind, _TWIST_SIZE, f6, "accelerations")
            if i == 0:
                tf, vel, acc = t, v, a
            pos += -(pos - 4) % 4
            if pos + 8 > len(data):
                raise DecodeError(TRAJECTORY, pos, "time_from_start: no room for its 8 bytes")
            pos += 8
        if len(data) - pos > MAX_TRAILING:
            raise DecodeError(TRAJECTORY, pos, f"{len(data) - pos} bytes after the end of the message "
                              f"(at most {MAX_TRAILING} padding bytes allowed)")
        return stamp, frame, tf, vel, acc

    return read


def trajectory_values(msg):
    """What :func:`trajectory_reader` reads from a sample, taken from a message object instead (any
    runtime's class) — for the runtimes that hand over messages (``nodekit.create_read_subscription``)."""
    h = msg.header
    tf = vel = acc = None
    if msg.points:
        pt = msg.points[0]
        if pt.transforms:
            t, q = pt.transforms[0].translation, pt.transforms[0].rotation
            tf = (t.x, t.y, t.z, q.x, q.y, q.z, q.w)
        vel = _twist_values(pt.velocities[0]) if pt.velocities else None
        acc = _twist_values(pt.accelerations[0]) if pt.accelerations else None
    return int(h.stamp.sec) * 1_000_000_000 + int(h.stamp.nanosec), h.frame_id, tf, vel, acc


def _twist_values(tw) -> tuple:
    return (tw.linear.x, tw.linear.y, tw.linear.z, tw.angular.x, tw.angular.y, tw.angular.z)


#: the one-point tail of :func:`trajectory_bytes` per alignment padding before its first float64
_ONE_POINT: dict = {}


def trajectory_bytes(stamp_ns: int, frame_id: str, tf, vel, acc) -> bytes:
    """The XCDR1 little-endian sample of a ``trajectory_msgs/MultiDOFJointTrajectory`` with no
    joint names and one point of one transform (7 values: translation, rotation x, y, z, w), one
    velocity and one acceleration (6 values each: linear, angular) and a zero time_from_start:
    the reference a formation or leader node publishes at 50 Hz, the bytes the message's
    serializer gives (``tests/msgs/test_trajectory_reader.py``), without building the ~10 objects
    of the message (22 -> 4 us in a hot loop). Both runtimes publish bytes as a serialized sample."""
    fb = frame_id.encode("utf-8")
    n = len(fb) + 1                                     # the string's length counts its NUL
    sec, nanosec = divmod(stamp_ns, 1_000_000_000)
    pad4 = -(8 + 4 + n) % 4                             # to joint_names' length (offsets after the encapsulation)
    pad8 = -(8 + 4 + n + pad4 + 12) % 8                 # to the transform's float64s
    tail = _ONE_POINT.get(pad8)
    if tail is None:
        # joint_names 0, points 1, transforms 1, the transform, velocities 1 (+4 to align), the
        # velocity, accelerations 1 (+4), the acceleration, time_from_start
        tail = _ONE_POINT[pad8] = struct.Struct("<III" + "x" * pad8 + "7dI4x6dI4x6diI")
    return b"".join((b"\x00\x01\x00\x00", _STAMP_LEN.pack(sec, nanosec, n), fb, b"\x00" * (1 + pad4),
                     tail.pack(0, 1, 1, *tf, 1, *vel, 1, *acc, 0, 0)))


_STAMP_LEN = struct.Struct("<iII")


_HEAD_LE = struct.Struct("<iII")        # stamp sec, nanosec, frame_id's length
_LEN_LE = struct.Struct("<I")


def stamped_writer(type_name: str):
    """``write(stamp_ns, frame_id, values, strings=()) -> bytes``: the inverse of
    ``codec.stamped_reader(type_name)`` — the sample whose reading gives back ``(stamp_ns,
    frame_id, values, strings)`` (every fixed value in wire order, the other strings), the bytes the
    message's serializer gives, without building the message. ValueError for a type
    ``stamped_reader`` cannot read (no leading header, or sequences)."""
    runs, align = _stamped_runs(type_name)
    steps = [None if run == "s" else (struct.Struct("<" + run), len(run)) for run in runs]
    zeros = b"\x00" * 8
    n_values, n_strings = sum(k for step in steps if step is not None for k in step[1:]), runs.count("s")

    def write(stamp_ns: int, frame_id: str, values, strings=()) -> bytes:
        if len(values) != n_values or len(strings) != n_strings:
            raise ValueError(f"{type_name}: {len(values)} values and {len(strings)} strings given, "
                             f"the type has {n_values} and {n_strings}")
        sec, nanosec = divmod(stamp_ns, 1_000_000_000)
        fb = frame_id.encode("utf-8")
        parts = [b"\x00\x01\x00\x00", _HEAD_LE.pack(sec, nanosec, len(fb) + 1), fb, b"\x00"]
        pos = 16 + len(fb) + 1                          # offsets count the encapsulation header
        vi = si = 0
        for step in steps:
            if step is None:
                pad = -(pos - 4) % 4
                sb = strings[si].encode("utf-8")
                si += 1
                parts += (zeros[:pad], _LEN_LE.pack(len(sb) + 1), sb, b"\x00")
                pos += pad + 4 + len(sb) + 1
                continue
            st, k = step
            pad = -(pos - 4) % align
            parts += (zeros[:pad], st.pack(*values[vi:vi + k]))
            vi += k
            pos += pad + st.size
        parts.append(zeros[:-(pos - 4) % 4])
        return b"".join(parts)

    write.__name__ = write.__qualname__ = "write_" + type_name.replace("/", "_")
    return write
