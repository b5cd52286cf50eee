"""MCAP recording of the node graph, as ``ros2 bag record -s mcap`` writes it.

Profile ``ros2``, message encoding ``cdr`` (the exact bytes on the DDS wire, with
the 4-byte encapsulation header), schemas in ``ros2msg`` encoding: the ``.msg`` text
of the type followed by every nested type after a ``====`` line and ``MSG: pkg/Type``
— what rosbag2, ``ros2 bag info/play`` and Foxglove read. The text is generated from
``tsquad_msgs_py.defs`` (the same table the wire codecs and REP-2011 type hashes come
from).

Flushed as it goes: a chunk is closed and written every ``flush_period_s`` (wall), so
a run that is killed keeps all but the last fraction of a second (the file then lacks
its summary section: ``mcap recover`` or any streaming reader reads it).
"""
from __future__ import annotations

import time
from pathlib import Path

from tsquad_msgs_py import defs
from tsquad_msgs_py.fieldtype import parse

SEPARATOR = "=" * 80


def _short(full: str) -> str:
    pkg, _, name = full.split("/")
    return f"{pkg}/{name}"


def _field_line(field) -> str:
    name, ros_type = field[0], field[1]
    ft = parse(ros_type)
    base = _short(ft.base) if ft.is_nested else ros_type.split("[")[0]
    suffix = ros_type[len(ros_type.split("[")[0]):] if "[" in ros_type else ""
    line = f"{base}{suffix} {name}"
    if len(field) > 2:
        line += f" {field[2]}"
    return line


def _deps(full: str, out: list) -> None:
    for f in defs.MESSAGES[full]:
        ft = parse(f[1])
        if ft.is_nested and ft.base not in out:
            out.append(ft.base)
            _deps(ft.base, out)


def _body(full: str) -> str:
    lines = []
    for k, v in defs.CONSTANTS.get(full, {}).items():
        typ = "int32" if isinstance(v, int) else "float64"
        lines.append(f"{typ} {k}={v}")
    lines += [_field_line(f) for f in defs.MESSAGES[full]]
    return "\n".join(lines)


def ros2msg_schema(full: str) -> str:
    """The ros2msg text of ``pkg/msg/Type`` with its dependencies (rosbag2's format)."""
    deps: list = []
    _deps(full, deps)
    parts = [_body(full)]
    for d in deps:
        parts.append(f"{SEPARATOR}\nMSG: {_short(d)}\n{_body(d)}")
    return "\n".join(parts) + "\n"


class McapRecorder:
    """Write serialized ROS 2 samples to an MCAP file; ``write_bytes(topic, type, data, log_ns, pub_ns)``."""

    def __init__(self, path: str | Path, flush_period_s: float = 0.5):
        from mcap.writer import CompressionType, Writer
        try:
            import zstandard  # noqa: F401
            comp = CompressionType.ZSTD
        except ImportError:  # pragma: no cover
            comp = CompressionType.NONE
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._f = open(self.path, "wb")
        self._w = Writer(self._f, chunk_size=256 * 1024, compression=comp)
        self._w.start(profile="ros2", library="tsquad recorder")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._period = flush_period_s
        self._last_flush = time.monotonic()
        self.count = 0
        self.closed = False

    def _channel(self, topic: str, type_name: str) -> int:
        ch = self._channels.get(topic)
        if ch is None:
            sid = self._schemas.get(type_name)
            if sid is None:
                sid = self._schemas[type_name] = self._w.register_schema(
                    name=type_name, encoding="ros2msg", data=ros2msg_schema(type_name).encode())
            ch = self._channels[topic] = self._w.register_channel(
                topic=topic, message_encoding="cdr", schema_id=sid,
                metadata={"offered_qos_profiles": ""})
        return ch

    def write_bytes(self, topic: str, type_name: str, data: bytes, log_time_ns: int,
                    publish_time_ns: int | None = None) -> None:
        """Record a sample already serialized (XCDR with its encapsulation header, as taken off the
        wire): ``type_name`` is its ROS type, ``pkg/msg/Type``."""
        if self.closed:
            return
        ch = self._channel(topic, type_name)
        self._w.add_message(channel_id=ch, log_time=int(log_time_ns), data=data,
                            publish_time=int(log_time_ns if publish_time_ns is None else publish_time_ns),
                            sequence=self.count)
        self.count += 1
        now = time.monotonic()
        if now - self._last_flush >= self._period:
            self._w.flush()
            self._last_flush = now

    def close(self) -> None:
        if not self.closed:
            self.closed = True
            self._w.finish()
            self._f.close()
