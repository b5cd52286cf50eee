"""ROS 2 graph announcement: ``ros_discovery_info`` (rmw_dds_common/msg/ParticipantEntitiesInfo).

Like rmw_cyclonedds_cpp: one writer per process (reliable, transient-local,
keep-last 1, DDS topic without ``rt/`` prefix), republished whenever a node,
publisher or subscription is created or destroyed; GIDs are the 16-byte DDS GUIDs.
"""
from __future__ import annotations

import threading

from .. import qos as _qos
from .. import typehash
from ..idl import message_class
from ..interrupts import c_call
from . import dds_private

TOPIC = "ros_discovery_info"
TYPE = "rmw_dds_common/msg/ParticipantEntitiesInfo"


def gid(guid) -> object:
    return message_class("rmw_dds_common/msg/Gid")(data=list(guid.bytes))


def entity_gid(owner, entity) -> object:
    """The Gid of ``entity`` (a DataReader or DataWriter of ``owner``), built once and kept on
    ``owner`` by the entity's DDS handle (not the entity: a destroyed endpoint must not stay alive
    for its cache): the announcement is rebuilt at every endpoint a process creates, and
    cyclonedds's ``guid`` makes a uuid object per call (a composed fleet of 16 vehicles asked
    ~400,000 times)."""
    cache = owner.__dict__.setdefault("_gid_cache", {})
    handle = dds_private.entity_handle(entity)
    got = cache.get(handle)
    if got is None:
        got = cache[handle] = gid(entity.guid)
    return got


class GraphAnnouncer:
    def __init__(self, participant):
        from cyclonedds.pub import DataWriter
        from cyclonedds.sub import DataReader
        from cyclonedds.topic import Topic

        self._participant = participant
        self._lock = threading.Lock()
        self._nodes: dict[int, object] = {}
        qos = _qos.to_dds(_qos.qos_profile_latched, typehash.user_data(TYPE))
        from .xtypes_cache import prime
        prime(message_class(TYPE))
        self._topic = c_call(Topic, participant, TOPIC, message_class(TYPE), qos)
        self._writer = DataWriter(participant, self._topic, qos=qos)
        self._reader = DataReader(participant, self._topic, qos=_qos.to_dds(
            _qos.QoSProfile(depth=100, durability=_qos.DurabilityPolicy.TRANSIENT_LOCAL), typehash.user_data(TYPE)))
        self._remote: dict[bytes, object] = {}
        self.malformed = 0      # ros_discovery_info samples that did not decode

    def register(self, node) -> None:
        with self._lock:
            self._nodes[id(node)] = node
        self.publish()

    def unregister(self, node) -> None:
        with self._lock:
            self._nodes.pop(id(node), None)
        self.publish()

    def publish(self) -> None:
        Info = message_class(TYPE)
        NodeInfo = message_class("rmw_dds_common/msg/NodeEntitiesInfo")
        with self._lock:
            nodes = [NodeInfo(node_namespace=n.get_namespace(), node_name=n.get_name(),
                              reader_gid_seq=n._reader_gids(), writer_gid_seq=n._writer_gids())
                     for n in self._nodes.values()]
            self._writer.write(Info(gid=gid(self._participant.guid), node_entities_info_seq=nodes))

    def graph_nodes(self) -> list[tuple[str, str]]:
        """(name, namespace) of every node announced on the domain (this process included).

        Any participant can write ros_discovery_info: an announcement that does not decode
        is skipped (and counted in ``malformed``), it does not break the graph query."""
        from ..codec import DecodeError
        ret = c_call(dds_private.take_raw, self._reader, 256)
        de = message_class(TYPE).deserialize
        for data, info in ([] if type(ret) is int else ret):
            if not info.valid_data:
                continue
            try:
                s = de(data)
            except DecodeError:
                self.malformed += 1
                continue
            self._remote[bytes(s.gid.data)] = s
        out = []
        for info in self._remote.values():
            out += [(n.node_name, n.node_namespace) for n in info.node_entities_info_seq]
        return sorted(set(out))
