"""The domain's endpoints per DDS topic, kept up to date from the DDS built-in topics.

``count_publishers``/``count_subscribers`` (rclpy's graph queries) read the built-in
``DCPSPublication``/``DCPSSubscription`` topics. Building a fresh built-in reader per query and
letting cyclonedds-python decode every endpoint into Python objects (QoS and XTypes type
identifier included) cost ~85 µs per endpoint: 35 ms per query at 400 endpoints, and ~1000
endpoints' worth per query in a 40-follower fleet, where every starting node asks a few times a
second — the superlinear part of a large fleet's start-up (docs/performance.md).

Here one pair of readers lives as long as the process's participant; each query takes only the
samples that arrived since the last one, keeps (key → topic name) of the alive endpoints and
decodes nothing but the topic name (no QoS, no type identifier). A disposed or writer-less
endpoint instance removes its key. O(new endpoints) per query, O(1) per count.
"""
from __future__ import annotations

import threading
from collections import Counter

from ..interrupts import c_call
from . import dds_private

#: samples taken per call; the loop takes until the reader is empty
TAKE_BATCH = 512


def _light(keybytes, participant_keybytes, handle, topic_name, type_name, qos, info, typeid_bytes):
    return keybytes, topic_name, info


def _no_qos(pointer):
    return None


class EndpointCensus:
    """Alive endpoints of the domain per DDS topic name (``rt/...``), this process's included."""

    def __init__(self, participant):
        self._participant = participant
        self._lock = threading.Lock()
        self._readers = None
        self._topic_of: tuple[dict, dict] = ({}, {})       # (publications, subscriptions): key -> topic
        self._counts: tuple[Counter, Counter] = (Counter(), Counter())

    def _open(self):
        from cyclonedds.builtin import BuiltinDataReader, BuiltinTopicDcpsPublication, BuiltinTopicDcpsSubscription
        self._readers = (BuiltinDataReader(self._participant, BuiltinTopicDcpsPublication),
                         BuiltinDataReader(self._participant, BuiltinTopicDcpsSubscription))

    def _update(self, which: int) -> None:
        from cyclonedds.core import InstanceState
        reader = self._readers[which]
        topic_of, counts = self._topic_of[which], self._counts[which]
        while True:
            got = c_call(dds_private.take_endpoints, reader, TAKE_BATCH, _light, _no_qos)
            if type(got) is int or not got:
                return
            for key, topic, info in got:
                if info.instance_state == InstanceState.Alive:
                    if key not in topic_of and topic:
                        topic_of[key] = topic
                        counts[topic] += 1
                else:
                    old = topic_of.pop(key, None)
                    if old is not None:
                        counts[old] -= 1
                        if counts[old] <= 0:
                            del counts[old]
            if len(got) < TAKE_BATCH:
                return

    def count(self, dds_topic: str, publications: bool) -> int:
        """Alive publications (or subscriptions) of ``dds_topic`` (``rt/...``) on the domain."""
        which = 0 if publications else 1
        with self._lock:
            if self._readers is None:
                self._open()
            self._update(which)
            return self._counts[which].get(dds_topic, 0)

    def close(self) -> None:
        with self._lock:
            self._readers = None
