"""ROS 2 services on the standalone runtime, on rmw_cyclonedds_cpp's wire.

A service ``/a/b`` of type ``pkg/srv/Srv`` is two DDS topics (rmw_node.cpp, ``rmw_init_cs``):

* requests on ``rq/a/bRequest``, type ``pkg::srv::dds_::Srv_Request_``;
* replies on ``rr/a/bReply``, type ``pkg::srv::dds_::Srv_Response_``.

Each sample is XCDR1 with rmw_cyclonedds's ``cdds_request_header_t {uint64 guid; int64 seq}``
injected before the payload (serdata.cpp, ``serialize_top_level``): after the 4-byte
encapsulation header come 8 bytes of guid and 8 of sequence number, then the request or
response fields (their alignment is unchanged: 16 is a multiple of 8). The client puts its
request writer's instance handle in ``guid`` and a counter in ``seq``; the service copies both
into the reply, and the client keeps the replies whose guid is its own.

Every endpoint's USER_DATA is ``serviceid=<id>;typehash=RIHS01_...;`` (service) or
``clientid=<id>;typehash=...;`` (client), the id being the participant's GUID prefix and a
per-process counter, printed as rmw prints it; rclpy's ``wait_for_service`` accepts a server
only when a matched request reader and a matched reply writer carry the same serviceid, and
the service answers only once the client's reply reader (same clientid) is matched, as
rmw_cyclonedds's ``rmw_send_response`` waits for it (100 ms at most).

The request reader / reply reader look like a Subscription to the executor (``_reader``,
``_condition``, ``take()``, ``callback``), so one wait set serves topics and services.
"""
from __future__ import annotations

import itertools
import struct
import threading
import time

from .. import codec, names, typehash
from .. import qos as Q
from ..future import Future
from ..interrupts import c_call
from . import dds_private
from .pubsub import wait_matched

_HDR = struct.Struct("<Qq")
_HDR_BE = struct.Struct(">Qq")
#: rmw_qos_profile_services_default: reliable, volatile, keep-last 10
qos_profile_services_default = Q.QoSProfile(depth=10)
#: how long a reply waits for the client's reply reader to be matched (rmw_send_response: 100 ms)
REPLY_MATCH_TIMEOUT_S = 0.1

_csid_counter = itertools.count(1)
_csid_lock = threading.Lock()


def srv_type_name(srv_type) -> str:
    name = getattr(srv_type, "_ros_type_name", None)
    if name is None or "/srv/" not in name:
        raise TypeError(f"{srv_type!r} is not a tsquad_msgs_py.srv service class for the standalone runtime "
                        "(import services from tsquad_msgs_py.srv)")
    return name


def request_topic(service_name: str) -> str:
    return "rq" + service_name + "Request"


def reply_topic(service_name: str) -> str:
    return "rr" + service_name + "Reply"


def _unique_id(participant) -> str:
    """rmw's client/service id: the participant GUID prefix (12 bytes) + a big-endian counter,
    printed as ``csid_to_string`` does (hex bytes joined by '.', the first padded to 2 digits)."""
    with _csid_lock:
        x = next(_csid_counter)
    data = bytes(participant.guid.bytes)[:12] + x.to_bytes(4, "big")
    return f"{data[0]:02x}" + "".join(f".{b:x}" for b in data[1:])


def user_data_key(qos, key: str) -> str | None:
    """Value of ``key=`` in an endpoint's USER_DATA (``k1=v1;k2=v2;``), or None."""
    from cyclonedds.core import Policy
    if qos is None:
        return None
    for pol in qos:
        if isinstance(pol, Policy.Userdata):
            for item in pol.data.decode("utf-8", "replace").split(";"):
                k, sep, v = item.partition("=")
                if sep and k == key:
                    return v
    return None


def _wire_class(type_name: str):
    """IdlStruct named like the payload type whose instances carry (guid, seq, payload) and
    serialize as rmw_cyclonedds's request wrapper: encapsulation, guid, seq, payload."""
    from cyclonedds.idl import IdlMeta, IdlStruct
    from cyclonedds.idl import types as t

    from .. import defs
    from ..idl import message_class
    ser = codec.serializer(type_name, message_class)
    name = defs.short_name(type_name) + "_Wire"
    # the IDL layout is the real one (guid, seq, then the payload's members), so that a Cyclone peer
    # that sends type information (cyclonedds-python does; rmw_cyclonedds_cpp does not) matches
    ns = IdlMeta.__prepare__(name, (IdlStruct,), typename=defs.dds_type_name(type_name))
    ns["__annotations__"].update({"guid": t.uint64, "seq": t.int64, **message_class(type_name).__annotations__})
    cls = IdlMeta(name, (IdlStruct,), ns, typename=defs.dds_type_name(type_name))

    def serialize(self, buffer=None, endianness=None, use_version_2=None):
        buf = bytearray(codec.HEADER_LE)
        buf += _HDR.pack(self._guid, self._seq)
        try:
            return bytes(ser(self._payload, buf))
        except Exception as exc:
            raise TypeError(f"cannot serialize {type_name}: {exc}") from exc

    cls.serialize = serialize
    cls._xtypes_wire_of = type_name         # its XTypes bytes are cached (xtypes_cache.prime)
    return cls


_WIRE: dict = {}


def wire_class(type_name: str):
    cls = _WIRE.get(type_name)
    if cls is None:
        cls = _WIRE[type_name] = _wire_class(type_name)
    return cls


def wrap(type_name: str, guid: int, seq: int, payload):
    w = object.__new__(wire_class(type_name))
    w._guid, w._seq, w._payload = guid, seq, payload
    return w


def unwrap(type_name: str, data: bytes):
    """(guid, seq, payload) from a request/reply sample; ValueError names the type if malformed."""
    from ..idl import message_class
    if len(data) < 20 or data[0] != 0 or data[1] not in (0, 1):
        raise ValueError(f"{type_name}: sample of {len(data)} bytes is not an XCDR1 request/reply")
    little = data[1] == 1
    guid, seq = (_HDR if little else _HDR_BE).unpack_from(data, 4)
    de = codec.deserializers(type_name, message_class)[0 if little else 1]
    try:
        payload, _ = de(data, 20, len(data))
    except Exception as exc:
        raise ValueError(f"{type_name}: cannot decode sample: {exc}") from exc
    return guid, seq, payload


class _Endpoints:
    """The reader + writer pair shared by Service and Client."""

    def __init__(self, node, srv_type, service_name, qos_profile, is_service):
        from cyclonedds.core import InstanceState, ReadCondition, SampleState, ViewState
        from cyclonedds.pub import DataWriter
        from cyclonedds.sub import DataReader

        self.srv_type = srv_type
        self.srv_name = srv_type_name(srv_type)
        self.service_name = service_name
        self.topic_name = service_name          # what the executor's error messages print
        self.qos_profile = qos_profile
        rq_type, rs_type = srv_type.Request._ros_type_name, srv_type.Response._ros_type_name
        ctx = node._context
        self.id = _unique_id(ctx.participant)
        key = "serviceid" if is_service else "clientid"
        extra = f"{key}={self.id};".encode()
        rq_topic = ctx.topic(request_topic(service_name), wire_class(rq_type))
        rs_topic = ctx.topic(reply_topic(service_name), wire_class(rs_type))
        if is_service:
            self.in_type, self.out_type = rq_type, rs_type
            rd_topic, wr_topic = rq_topic, rs_topic
        else:
            self.in_type, self.out_type = rs_type, rq_type
            rd_topic, wr_topic = rs_topic, rq_topic
        self._writer = DataWriter(ctx.participant, wr_topic,
                                  qos=Q.to_dds(qos_profile, extra + typehash.user_data(self.out_type)))
        self._reader = DataReader(ctx.participant, rd_topic,
                                  qos=Q.to_dds(qos_profile, extra + typehash.user_data(self.in_type)))
        self._condition = ReadCondition(self._reader, SampleState.Any | ViewState.Any | InstanceState.Any)
        self._mask = SampleState.Any | ViewState.Any | InstanceState.Any
        self._node = node

    def _take_raw(self, n=256):
        reader = self._reader
        if reader is None:
            return []
        ret = c_call(dds_private.take_raw, reader, n, self._mask)
        if type(ret) is int:
            from cyclonedds.core import DDSException
            raise DDSException(ret, f"Occurred while taking data on service {self.service_name}")
        return [(data, info) for data, info in ret if info.valid_data]

    def _decode(self, data):
        try:
            return unwrap(self.in_type, data)
        except ValueError as exc:
            self._node.get_logger().warning(f"service {self.service_name}: dropped a sample: {exc}")
            return None

    def _reader_gids(self):
        from .discovery import entity_gid
        return [entity_gid(self, self._reader)] if self._reader is not None else []

    def _writer_gids(self):
        from .discovery import entity_gid
        return [entity_gid(self, self._writer)] if self._writer is not None else []

    def destroy(self):
        self._reader = None
        self._writer = None


class Service(_Endpoints):
    """``node.create_service(srv_type, name, callback)``; ``callback(request, response) -> response``."""

    def __init__(self, node, srv_type, service_name, callback, qos_profile=qos_profile_services_default):
        super().__init__(node, srv_type, service_name, qos_profile, is_service=True)
        self.srv_callback = callback
        self.callback = self._handle
        self._client_ids: dict[int, str | None] = {}    # request writer handle -> clientid

    def take(self, n: int = 256) -> list:
        """[(guid, seq, request, publication_handle)] of the waiting requests."""
        out = []
        for data, info in self._take_raw(n):
            d = self._decode(data)
            if d is not None:
                out.append((*d, info.publication_handle))
        return out

    def _handle(self, item) -> None:
        guid, seq, request, pub_handle = item
        response = self.srv_type.Response()
        try:
            result = self.srv_callback(request, response)
        except Exception as exc:   # as rclpy: the exception propagates out of spin
            raise RuntimeError(f"service {self.service_name}: callback raised {type(exc).__name__}: {exc}") from exc
        if result is None:
            result = response
        if type(result) is not self.srv_type.Response:
            raise TypeError(f"service {self.service_name}: callback must return {self.srv_name} Response, "
                            f"got {type(result).__name__}")
        self.send_response(guid, seq, result, pub_handle)

    def _client_id(self, pub_handle):
        if pub_handle not in self._client_ids:
            ep = None
            try:
                ep = self._reader.get_matched_publication_data(pub_handle)
            except Exception:
                pass
            if ep is None:
                return False                    # the client's request writer is gone
            self._client_ids[pub_handle] = user_data_key(ep.qos, "clientid")
        return self._client_ids[pub_handle]

    def _client_reader_matched(self, clientid) -> bool:
        w = self._writer
        for h in w.get_matched_subscriptions():
            ep = w.get_matched_subscription_data(h)
            if ep is not None and user_data_key(ep.qos, "clientid") == clientid:
                return True
        return False

    def send_response(self, guid, seq, response, pub_handle=None) -> bool:
        """Write the reply; first wait (event-driven, at most REPLY_MATCH_TIMEOUT_S) until the
        requesting client's reply reader is matched, as rmw_send_response does. False if it was
        not (the reply would be lost) or the client is gone."""
        w = self._writer
        if w is None:
            return False
        clientid = self._client_id(pub_handle) if pub_handle is not None else None
        if clientid is False:
            return False
        if clientid:
            if not self._client_reader_matched(clientid) and not wait_matched(
                    w, lambda: self._client_reader_matched(clientid), REPLY_MATCH_TIMEOUT_S):
                self._node.get_logger().warning(
                    f"service {self.service_name}: client {clientid} has no matched reply reader; reply dropped")
                return False
        w.write(wrap(self.out_type, guid, seq, response))
        return True


class Client(_Endpoints):
    """``node.create_client(srv_type, name)``: ``call_async(request) -> Future``, ``wait_for_service``."""

    def __init__(self, node, srv_type, service_name, qos_profile=qos_profile_services_default):
        super().__init__(node, srv_type, service_name, qos_profile, is_service=False)
        # rmw: the request writer's instance handle (uint64; the binding may hand it out signed)
        self._guid = self._writer.get_instance_handle() & 0xFFFF_FFFF_FFFF_FFFF
        self._seq = itertools.count(1)
        self._pending: dict[int, Future] = {}
        self._lock = threading.Lock()
        self.callback = self._complete

    def take(self, n: int = 256) -> list:
        out = []
        for data, _info in self._take_raw(n):
            d = self._decode(data)
            if d is not None and d[0] == self._guid:      # replies to other clients share the topic
                out.append(d)
        return out

    def _complete(self, item) -> None:
        _guid, seq, response = item
        with self._lock:
            fut = self._pending.pop(seq, None)
        if fut is not None and not fut.done():
            fut.set_result(response)

    def call_async(self, request) -> Future:
        if type(request) is not self.srv_type.Request:
            raise TypeError(f"client of {self.service_name} expects a {self.srv_name} Request, "
                            f"got {type(request).__name__}")
        fut = Future()
        with self._lock:
            seq = next(self._seq)
            self._pending[seq] = fut
        fut.add_done_callback(lambda f, s=seq: f.cancelled() and self._forget(s))
        self._writer.write(wrap(self.out_type, self._guid, seq, request))
        return fut

    def call(self, request, timeout_sec: float | None = None):
        """rclpy's blocking call: the reply, or None after ``timeout_sec``. As in rclpy, another
        thread must be spinning this client's node (the caller's thread only waits)."""
        done = threading.Event()
        fut = self.call_async(request)
        fut.add_done_callback(lambda _f: done.set())
        if not done.wait(timeout_sec):
            self.remove_pending_request(fut)
            return None
        return fut.result()

    def _forget(self, seq):
        with self._lock:
            self._pending.pop(seq, None)

    def remove_pending_request(self, future) -> None:
        with self._lock:
            for s, f in list(self._pending.items()):
                if f is future:
                    del self._pending[s]

    def service_is_ready(self) -> bool:
        """rmw's check_for_service_reader_writer: a matched request reader and a matched reply
        writer of the same service (same serviceid; without serviceids, any of both)."""
        w, r = self._writer, self._reader
        if w is None or r is None:
            return False
        rds = w.get_matched_subscriptions()
        wrs = r.get_matched_publications()
        ids = set()
        for h in rds:
            ep = w.get_matched_subscription_data(h)
            sid = user_data_key(ep.qos, "serviceid") if ep is not None else None
            if sid:
                ids.add(sid)
        if not ids:
            return bool(rds) and bool(wrs)
        for h in wrs:
            ep = r.get_matched_publication_data(h)
            if ep is not None and user_data_key(ep.qos, "serviceid") in ids:
                return True
        return False

    def wait_for_service(self, timeout_sec: float | None = None) -> bool:
        """Block until a server is available (woken by matching events), or the timeout."""
        from cyclonedds.core import DDSStatus, WaitSet
        if self.service_is_ready():
            return True
        w, r = self._writer, self._reader
        w.set_status_mask(DDSStatus.PublicationMatched)
        r.set_status_mask(DDSStatus.SubscriptionMatched)
        ws = WaitSet(w.participant)
        ws.attach(w)
        ws.attach(r)
        deadline = None if timeout_sec is None else time.monotonic() + timeout_sec
        try:
            while not self.service_is_ready():
                left = 3600.0 if deadline is None else deadline - time.monotonic()
                if left <= 0:
                    return False
                # every change service_is_ready() depends on is a match of our writer or
                # reader, so the matched statuses wake us
                ws.wait(int(left * 1e9))
                w.take_status()
                r.take_status()
            return True
        finally:
            ws.detach(w)
            ws.detach(r)


def resolve_service_name(node, name: str) -> str:
    """Services expand and remap like topics (``~/get_parameters`` -> ``/ns/node/get_parameters``)."""
    return node.resolve_topic_name(name)


__all__ = ["Service", "Client", "request_topic", "reply_topic", "wrap", "unwrap", "names"]
