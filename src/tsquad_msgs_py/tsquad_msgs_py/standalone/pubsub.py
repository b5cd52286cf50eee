"""Publishers and subscriptions of the standalone runtime: a node's DDS writers and readers.

Shared by ``node`` (a node's topics), ``rosout`` (its /rosout writer) and ``service`` (which waits
for matched readers as publishers do); the raw sample I/O goes through ``dds_private``.
"""
from __future__ import annotations

import time

from .. import names, typehash
from .. import qos as Q
from ..interrupts import SECTION, raise_pending
from . import dds_private


def _ros_type(msg_type) -> str:
    name = getattr(msg_type, "_ros_type_name", None)
    if name is None:
        raise TypeError(f"{msg_type!r} is not a tsquad_msgs_py.msg class for the standalone runtime "
                        "(import messages from tsquad_msgs_py.msg, not from rclpy packages)")
    return name


class Publisher:
    def __init__(self, node, msg_type, topic, qos_profile):
        from cyclonedds.pub import DataWriter
        self.msg_type = msg_type
        self.topic_name = topic
        self.qos_profile = qos_profile
        ctx = node._context
        t = ctx.topic(names.ros_to_dds_topic(topic), msg_type)
        qos = Q.to_dds(qos_profile, typehash.user_data(_ros_type(msg_type)))
        self._writer = DataWriter(ctx.participant, t, qos=qos)
        self._write = self._writer.write
        # the hot path: the generated XCDR1 serializer straight into write_raw, the bytes that
        # DataWriter.write would send (same codec, padded to 4) without its two Python wrappers
        # (~3 µs a message); anything unusual goes through DataWriter.write
        self._ser = None
        if dds_private.writes_xcdr1(self._writer):
            from .. import codec, idl
            self._ser = codec.serializer(_ros_type(msg_type), idl.message_class)
            self._header = codec.HEADER_LE

    def publish(self, msg) -> None:
        """Publish a message, or (as rclpy) an already serialized sample given as bytes."""
        if type(msg) is not self.msg_type:
            if type(msg) is bytes:
                self.publish_serialized(msg)
                return
            if isinstance(msg, (bytes, bytearray, memoryview)):
                self.publish_serialized(bytes(msg))
                return
            raise TypeError(f"publisher on {self.topic_name} expects {self.msg_type.__name__}, "
                            f"got {type(msg).__name__}")
        data = self._serialize(msg)
        if data is None:
            self._write(msg)
        else:
            self._check(dds_private.write_raw(self._writer, data))

    def publish_at(self, msg, source_timestamp_ns: int) -> None:
        """tsquad extension: publish ``msg`` with this DDS source timestamp instead of the wall
        time of the write (the clock node's /clock staircase, ``clock_stamps``)."""
        data = self._serialize(msg)
        if data is None:
            self._write(msg, timestamp=int(source_timestamp_ns))
        else:
            self._check(dds_private.write_raw(self._writer, data, int(source_timestamp_ns)))

    def _serialize(self, msg) -> bytes | None:
        """The bytes DataWriter.write would send (the generated serializer, padded to 4), or None
        where DataWriter.write is to write it: no generated codec, or a message the codec refuses
        (DataWriter.write then raises the explaining TypeError)."""
        ser = self._ser
        if ser is None:
            return None
        try:
            buf = ser(msg, bytearray(self._header))
        except Exception:       # noqa: BLE001
            return None
        if len(buf) & 3:
            buf += b"\x00" * (-len(buf) & 3)
        return bytes(buf)

    def _check(self, rc: int) -> None:
        if rc < 0:
            from cyclonedds.core import DDSException
            raise DDSException(rc, f"Occurred while writing a sample on {self.topic_name}")

    def publish_serialized(self, data: bytes) -> None:
        """Write raw XCDR bytes (encapsulation header included) as one sample, unchecked by tsquad.

        Cyclone DDS itself refuses samples whose structure does not parse (ValueError);
        what it accepts (e.g. strings that are not UTF-8) goes on the wire as given, padded
        with zeros to a multiple of 4 bytes as cyclonedds-python's DataWriter.write does (an unpadded
        payload makes the RTPS submessage that follows it misaligned, and the receiver
        drops the whole packet as malformed)."""
        if len(data) & 3:
            data = data + b"\x00" * (-len(data) & 3)
        rc = dds_private.write_raw(self._writer, data)
        if rc < 0:
            raise ValueError(f"Cyclone DDS refused a {len(data)}-byte serialized sample on "
                             f"{self.topic_name} (rc {rc}: it does not parse as {_ros_type(self.msg_type)})")

    def get_subscription_count(self) -> int:
        return self._writer.get_publication_matched_status().current_count

    def wait_for_subscribers(self, count: int = 1, timeout_sec: float = 5.0) -> bool:
        """tsquad extension: block until ``count`` subscriptions matched (event-driven)."""
        return wait_matched(self._writer, lambda: self.get_subscription_count() >= count, timeout_sec)

    def destroy(self):
        self._writer = None


class Subscription:
    def __init__(self, node, msg_type, topic, callback, qos_profile, raw=False, decoder=None,
                 minimum_separation_ns: int = 0):
        from cyclonedds.core import InstanceState, ReadCondition, SampleState, ViewState
        from cyclonedds.sub import DataReader
        self.msg_type = msg_type
        self.topic_name = topic
        self.callback = callback
        self.qos_profile = qos_profile
        ctx = node._context
        t = ctx.topic(names.ros_to_dds_topic(topic), msg_type)
        self.minimum_separation_ns = int(minimum_separation_ns)
        self._reader = DataReader(ctx.participant, t, qos=Q.to_dds(qos_profile, typehash.user_data(_ros_type(msg_type)),
                                                                   self.minimum_separation_ns))
        self._condition = ReadCondition(self._reader, SampleState.Any | ViewState.Any | InstanceState.Any)
        self._mask = SampleState.Any | ViewState.Any | InstanceState.Any
        self._deserialize = msg_type.deserialize
        #: rclpy's ``raw=True``: the callback gets each sample's serialized bytes (encapsulation
        #: header included), undecoded
        self.raw = bool(raw)
        if self.raw:
            self._deserialize = bytes
        elif decoder is not None:
            # tsquad extension (``nodekit.create_read_subscription``): the callback gets
            # ``decoder(bytes)``; a DecodeError it raises drops the sample as malformed
            self._deserialize = decoder
        elif getattr(msg_type, "generic_deserialize", None) is not None:    # the generated codec (idl.py)
            from .. import codec, idl
            # compiled now (codecs are built per type on first use), not on the first sample of a flight
            codec.decoder(_ros_type(msg_type), idl.message_class)
        # malformed input (issue 12): counted here and in the node's input_diagnostics()
        self.decode_errors = 0
        self.taken = 0              # samples taken (bench/graph.py's messages/s, from the shutdown log)
        self.last_decode_error: str | None = None
        self._diag = node._input_diag.setdefault(topic, {"malformed": 0, "last_reason": None})
        self._node = node           # its logger at warning time (tests swap node._logger)
        # [time of the last warning, samples dropped since]: shared by the node's subscriptions
        # of this topic, so the warning is rate limited per topic
        self._warn = node._input_warn.setdefault(topic, [-1e18, 0])
        #: tsquad extension (``nodekit.TickInputs``): not attached to the executor's wait set, so an
        #: arriving sample wakes nobody; ``drain`` runs the callback on what arrived
        self.passive = False

    def set_passive(self, passive: bool = True) -> None:
        """Passive: samples queue in the reader until :meth:`drain` (the executor does not wake)."""
        self.passive = bool(passive)
        node = self._node
        node.generation += 1            # the executor re-reads its wait set
        if node._executor is not None:
            node._executor.wake()

    def drain(self) -> int:
        """Run the callback on every sample that has arrived; how many."""
        msgs = self.take()
        cb = self.callback
        for m in msgs:
            cb(m)
        return len(msgs)

    def get_publisher_count(self) -> int:
        return self._reader.get_subscription_matched_status().current_count

    def wait_for_publishers(self, count: int = 1, timeout_sec: float = 5.0) -> bool:
        """tsquad extension: block until ``count`` publishers matched (event-driven)."""
        return wait_matched(self._reader, lambda: self.get_publisher_count() >= count, timeout_sec)

    def take(self, n: int = 256) -> list:
        """Every available sample (up to n) with valid data, deserialized (the codec's fast path).

        One raw take (``dds_private.take_raw``) for all of them; no per-sample SampleInfo bookkeeping beyond
        ``valid_data`` (dispose/unregister notifications carry no data).  A sample that
        does not decode is dropped and counted on its own (:meth:`_take_each`); the good
        samples taken with it are still returned."""
        reader = self._reader
        if reader is None:
            return []
        s = SECTION                 # a stop signal inside the take waits for its return (interrupts)
        s.depth += 1
        try:
            ret = dds_private.take_raw(reader, n, self._mask)
        finally:
            s.depth -= 1
        if s.pending:
            raise_pending()
        if type(ret) is int:
            from cyclonedds.core import DDSException
            raise DDSException(ret, f"Occurred while taking data on {self.topic_name}")
        de = self._deserialize
        self.taken += len(ret)
        try:
            return [de(data) for data, info in ret if info.valid_data]
        except Exception:       # rare: redo this batch one sample at a time
            return self._take_each(ret)

    def _take_each(self, ret) -> list:
        from ..codec import DecodeError
        de = self._deserialize
        out = []
        for data, info in ret:
            if not info.valid_data:
                continue
            try:
                out.append(de(data))
            except DecodeError as exc:
                self._malformed(str(exc), info)
            except Exception as exc:   # a decoder bug must not kill the node either
                self._malformed(f"decoder failed on a {len(data)}-byte sample: {exc!r}", info)
        return out

    def _malformed(self, reason: str, info) -> None:
        """Count a dropped sample; warn at most once per second per topic (of this node)."""
        self.decode_errors += 1
        self.last_decode_error = reason
        self._diag["malformed"] += 1
        self._diag["last_reason"] = reason
        now = time.monotonic()
        w = self._warn
        if now - w[0] < 1.0:
            w[1] += 1
            return
        more = f" (+{w[1]} more since the last warning)" if w[1] else ""
        w[0], w[1] = now, 0
        self._node._logger.warning(f"dropped malformed sample on {self.topic_name} from writer "
                             f"{self.writer_guid(info.publication_handle)}: {reason}{more}")

    def writer_guid(self, publication_handle: int) -> str:
        """GUID of the matched writer behind a sample's publication handle (or the handle)."""
        try:
            ep = self._reader.get_matched_publication_data(publication_handle)
            if ep is not None:
                b = ep.key.bytes
                return ".".join(b[i:i + 4].hex() for i in range(0, 16, 4))
        except Exception:
            pass
        return f"handle {publication_handle:#x} (no longer matched)"

    def destroy(self):
        self._reader = None


def wait_matched(entity, done, timeout_sec: float) -> bool:
    """Block until ``done()`` holds, re-checked at each matched-status change of ``entity`` (a
    DataWriter or DataReader), for at most ``timeout_sec`` s; whether it held (event-driven)."""
    from cyclonedds.core import DDSStatus, WaitSet
    from cyclonedds.pub import DataWriter
    entity.set_status_mask(DDSStatus.PublicationMatched if isinstance(entity, DataWriter)
                           else DDSStatus.SubscriptionMatched)
    ws = WaitSet(entity.participant)
    ws.attach(entity)
    deadline = time.monotonic() + timeout_sec
    try:
        while not done():
            left = deadline - time.monotonic()
            if left <= 0:
                return False
            ws.wait(int(left * 1e9))
            entity.take_status()
        return True
    finally:
        ws.detach(entity)
