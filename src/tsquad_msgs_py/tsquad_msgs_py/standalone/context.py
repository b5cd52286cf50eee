"""One DDS participant per process (as rmw_cyclonedds_cpp), shared by all nodes in it."""
from __future__ import annotations

import threading

from .. import rosargs
from ..interrupts import c_call
from . import dds_private
from .config import domain_id, ensure_cyclonedds_uri


class Context:
    def __init__(self, args: rosargs.RosArgs, domain: int | None = None):
        ensure_cyclonedds_uri()
        from cyclonedds.core import Policy, Qos
        from cyclonedds.domain import DomainParticipant

        self.args = args
        self.domain_id = domain_id(domain)
        enclave = args.enclave or "/"
        self.participant = DomainParticipant(self.domain_id, qos=Qos(Policy.Userdata(f"enclave={enclave};".encode())))
        from .discovery import GraphAnnouncer
        self.graph = GraphAnnouncer(self.participant)
        from .census import EndpointCensus
        self.census = EndpointCensus(self.participant)
        self._topics: dict = {}
        self._lock = threading.Lock()
        self._ok = True
        self.nodes: list = []
        self.executors: list = []

    def ok(self) -> bool:
        return self._ok

    def topic(self, dds_name: str, msg_type):
        from cyclonedds.topic import Topic
        key = (dds_name, msg_type)
        with self._lock:
            t = self._topics.get(key)
            if t is None:
                for (name, other) in self._topics:
                    if name == dds_name and other is not msg_type:
                        raise TypeError(f"topic {dds_name!r} already exists in this process with type "
                                        f"{other.__name__}, cannot use it with {msg_type.__name__}")
                from .xtypes_cache import prime
                prime(msg_type)         # its XTypes bytes from the cache (0.15 s of start-up otherwise)
                # ddspy_topic_create calls the type's Python key machine: no stop signal inside it
                t = self._topics[key] = c_call(Topic, self.participant, dds_name, msg_type)
            return t

    def shutdown(self):
        self._ok = False
        for ex in list(self.executors):
            ex.wake()
        for n in list(self.nodes):
            try:
                n.destroy_node()
            except Exception:
                pass


_CURRENT: Context | None = None      # the process's context: standalone.init() .. shutdown()


def init(ros_args, domain: int | None = None) -> Context:
    """Make the process's context (``rt.init()``); RuntimeError if one is already running."""
    global _CURRENT
    if _CURRENT is not None and _CURRENT.ok():
        raise RuntimeError("rt.init() called twice without rt.shutdown()")
    _CURRENT = Context(ros_args, domain)
    return _CURRENT


def current() -> Context:
    """The running context; RuntimeError naming the fix when there is none."""
    if _CURRENT is None or not _CURRENT.ok():
        raise RuntimeError("the standalone runtime is not initialized: call rt.init() first")
    return _CURRENT


def ok() -> bool:
    return _CURRENT is not None and _CURRENT.ok()


def shutdown() -> None:
    """Shut the context down: its nodes destroyed, its participant (with every entity) deleted."""
    global _CURRENT
    ctx, _CURRENT = _CURRENT, None
    if ctx is not None:
        ctx.shutdown()
        part, ctx.participant = ctx.participant, None
        dds_private.delete_participant(part)
