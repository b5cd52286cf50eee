"""Corpus builder for the codec fuzz suite (issue 12): valid samples of every subscribed type
and deterministic malformed variants of them.

The layout walker here is written independently of the generated codec (a slow,
obvious reading of the XCDR1 rules) so the corpus can aim at the exact bytes of every
length field and string of a sample.
"""
from __future__ import annotations

import struct
from dataclasses import dataclass

from cyclonedds.idl import Endianness
from samples import sample

from tsquad_msgs_py import defs
from tsquad_msgs_py.fieldtype import FieldType, parse
from tsquad_msgs_py.idl import message_class

#: Every type a tsquad node subscribes to (grep create_subscription in src/): the vehicle
#: nodes take the first five; graph.monitor also takes MarkerArray.
SUBSCRIBED = [
    "nav_msgs/msg/Odometry",
    "geometry_msgs/msg/PoseStamped",
    "geometry_msgs/msg/WrenchStamped",
    "trajectory_msgs/msg/MultiDOFJointTrajectory",
    "rosgraph_msgs/msg/Clock",
    "visualization_msgs/msg/MarkerArray",
]

_SIZE = {"bool": 1, "byte": 1, "char": 1, "int8": 1, "uint8": 1, "int16": 2, "uint16": 2,
         "int32": 4, "uint32": 4, "int64": 8, "uint64": 8, "float32": 4, "float64": 8}

#: Invalid UTF-8 byte strings put into string fields: lone continuation, truncated
#: two-byte lead, overlong '/', surrogate half, beyond U+10FFFF, 0xFF.
BAD_UTF8 = [b"\x80", b"\xc3", b"\xc0\xaf", b"\xed\xa0\x80", b"\xf4\x90\x80\x80", b"\xff"]


@dataclass(frozen=True)
class Length:
    """A uint32 length field of a sample: where it is, what it counts."""
    offset: int        # byte offset of the uint32 (in the whole sample, header included)
    path: str          # field path, e.g. 'header.frame_id' or 'points[1].transforms'
    kind: str          # 'string' or 'sequence'
    value: int


@dataclass(frozen=True)
class Text:
    """The bytes of one string field (without the NUL)."""
    start: int
    size: int
    path: str


def layout(type_name: str, data: bytes):
    """(lengths, texts, end) of a valid sample: every length field, every string, end of message."""
    big = data[:2] == b"\x00\x00"
    e = ">" if big else "<"
    lengths, texts = [], []
    pos = 4

    def align(n):
        nonlocal pos
        pos += (-(pos - 4)) % n

    def u32():
        nonlocal pos
        align(4)
        v = struct.unpack_from(e + "I", data, pos)[0]
        pos += 4
        return v

    def scalar(ft: FieldType, path):
        nonlocal pos
        if ft.is_string:
            align(4)
            at = pos
            n = u32()
            lengths.append(Length(at, path, "string", n))
            texts.append(Text(pos, n - 1, path))
            pos += n
        elif ft.is_nested:
            struct_(ft.base, path + ".")
        else:
            align(_SIZE[ft.base])
            pos += _SIZE[ft.base]

    def struct_(name, prefix):
        for f in defs.MESSAGES[name]:
            ft = parse(f[1])
            path = prefix + f[0]
            elem = FieldType(ft.base, ft.string_capacity)
            if ft.container == "":
                scalar(ft, path)
                continue
            if ft.container == "array":
                count = ft.size
            else:
                align(4)
                at = pos
                count = u32()
                lengths.append(Length(at, path, "sequence", count))
            for i in range(count):
                scalar(elem, f"{path}[{i}]")
    struct_(type_name, "")
    return lengths, texts, pos


def valid_samples(type_name: str) -> list:
    """A few valid messages: defaults, the shared non-default sample, one realistic one."""
    cls = message_class(type_name)
    out = [cls(), sample(type_name, seed=7)]
    real = cls()
    if hasattr(real, "header"):
        real.header.frame_id = "map"
        real.header.stamp.sec, real.header.stamp.nanosec = 1_700_000_000, 123_456_789
    if hasattr(real, "child_frame_id"):
        real.child_frame_id = "quad1/base_link"
    if hasattr(real, "joint_names"):
        real.joint_names = ["quad1"]
        real.points = [sample("trajectory_msgs/msg/MultiDOFJointTrajectoryPoint", seed=9)]
    out.append(real)
    return out


def encodings(msg) -> list:
    """The sample in both byte orders: (CDR_LE bytes, CDR_BE bytes)."""
    le = msg.serialize()
    be = msg.generic_serialize(endianness=Endianness.Big)
    assert be[:2] == b"\x00\x00" and le[:2] == b"\x00\x01"
    return [le, be[:len(le)]]    # cyclonedds-python pads BE output to 4; compare unpadded


def _put_u32(data: bytes, offset: int, value: int) -> bytes:
    e = ">" if data[:2] == b"\x00\x00" else "<"
    return data[:offset] + struct.pack(e + "I", value & 0xFFFFFFFF) + data[offset + 4:]


def truncations(data: bytes):
    """Every strict prefix of a valid (unpadded) sample: all must be rejected."""
    for k in range(len(data)):
        yield f"truncated to {k} bytes", data[:k]


def bit_flips(data: bytes):
    """Every single-bit flip of the sample (header included)."""
    for i in range(len(data)):
        for b in range(8):
            yield f"bit {b} of byte {i} flipped", data[:i] + bytes([data[i] ^ (1 << b)]) + data[i + 1:]


def bad_utf8(type_name: str, data: bytes):
    """(text, mutated) with invalid UTF-8 written at every position of every non-empty string field."""
    _, texts, _ = layout(type_name, data)
    for t in texts:
        for bad in BAD_UTF8:
            for at in range(t.start, t.start + t.size - len(bad) + 1):
                out = data[:at] + bad + data[at + len(bad):]
                try:        # next to other multi-byte text a pattern can complete a valid character
                    out[t.start:t.start + t.size].decode("utf-8")
                except UnicodeDecodeError:
                    yield t, out


def bad_lengths(type_name: str, data: bytes):
    """(length, label, mutated, must_fail) with every length field set to 0, 0xFFFFFFFF and remaining+1."""
    lengths, _, _ = layout(type_name, data)
    for ln in lengths:
        remaining = len(data) - ln.offset - 4
        for label, value, must_fail in (("0", 0, ln.kind == "string"), ("0xFFFFFFFF", 0xFFFFFFFF, True),
                                        ("remaining+1", remaining + 1, True)):
            yield ln, label, _put_u32(data, ln.offset, value), must_fail


def other_encapsulations(data: bytes):
    """Every encapsulation id except CDR_BE / CDR_LE (same payload)."""
    for enc in range(0x10000):
        if enc not in (0, 1):
            yield enc, bytes([enc >> 8, enc & 0xFF]) + data[2:]


def bounded_sizes(msg, limit: int) -> list:
    """Lengths of every str/list inside a decoded message that exceed ``limit`` (want: none)."""
    bad = []

    def walk(v, path):
        if isinstance(v, (str, list)):
            if len(v) > limit:
                bad.append((path, len(v)))
            if isinstance(v, list):
                for i, x in enumerate(v):
                    if not isinstance(x, (int, float)):
                        walk(x, f"{path}[{i}]")
        elif hasattr(v, "__dict__"):
            for k, x in v.__dict__.items():
                if not isinstance(x, (int, float)):
                    walk(x, f"{path}.{k}")
    walk(msg, "")
    return bad
