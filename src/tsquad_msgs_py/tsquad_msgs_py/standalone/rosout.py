"""``/rosout`` (rcl_interfaces/msg/Log) from every standalone node, as rcl's logging_rosout.

Each node gets its own ``/rosout`` writer (rcl creates one per node), with
``rcl_qos_profile_rosout_default``: reliable, transient local, keep-last 1000, lifespan 10 s
(rcl/logging_rosout.h). Every record the node's logger (or a child logger, as rclpy's
sub-loggers) prints also goes out there, with the logger's name, the severity (10/20/30/40/50),
wall-clock stamp, and the caller's file, function and line; records below the logger's level are
neither printed nor published.
"""
from __future__ import annotations

import sys
import time

from .. import names, typehash
from .. import qos as Q
from .logger import LEVELS, Logger
from .pubsub import Publisher

TYPE = "rcl_interfaces/msg/Log"
#: rcl_qos_profile_rosout_default (lifespan 10 s added in to_dds_rosout)
ROSOUT_PROFILE = Q.QoSProfile(depth=1000, durability=Q.DurabilityPolicy.TRANSIENT_LOCAL)
LIFESPAN_S = 10.0
_SEVERITY = {"debug": 10, "info": 20, "warn": 30, "warning": 30, "error": 40, "fatal": 50}


def to_dds_rosout():
    """The DDS QoS rmw_cyclonedds_cpp builds from rcl_qos_profile_rosout_default."""
    from cyclonedds.core import Policy, Qos
    from cyclonedds.util import duration
    base = Q.to_dds(ROSOUT_PROFILE, typehash.user_data(TYPE))
    return Qos(*base, Policy.Lifespan(duration(seconds=LIFESPAN_S)),
               # as rmw for transient local: the history kept for late joiners is the writer's
               Policy.DurabilityService(cleanup_delay=0, history=Policy.History.KeepLast(ROSOUT_PROFILE.depth),
                                        max_samples=-1, max_instances=-1, max_samples_per_instance=-1))


class RosoutPublisher(Publisher):
    """A Publisher on /rosout with rosout's QoS (lifespan is not in tsquad's QoSProfile)."""

    def __init__(self, node):   # no super().__init__: it would build the writer without lifespan
        from cyclonedds.pub import DataWriter

        from ..idl import message_class
        self.msg_type = message_class(TYPE)
        self.topic_name = "/rosout"
        self.qos_profile = ROSOUT_PROFILE
        ctx = node._context
        t = ctx.topic(names.ros_to_dds_topic("/rosout"), self.msg_type)
        self._writer = DataWriter(ctx.participant, t, qos=to_dds_rosout())
        self._write = self._writer.write

    def log(self, severity: int, name: str, text: str, frame) -> None:
        w = self._writer
        if w is None:
            return
        m = self.msg_type()
        sec, nsec = divmod(time.time_ns(), 1_000_000_000)
        m.stamp.sec, m.stamp.nanosec = int(sec), int(nsec)
        m.level, m.name, m.msg = severity, name, text
        if frame is not None:
            m.file, m.function, m.line = frame.f_code.co_filename, frame.f_code.co_name, max(0, frame.f_lineno or 0)
        try:
            w.write(m)
        except Exception:   # logging must never raise (e.g. during shutdown)
            pass


class RosoutLogger(Logger):
    """The standalone Logger, also publishing what it prints to the node's /rosout."""

    def __init__(self, name: str, level="info", sink=None):
        super().__init__(name, level)
        self._sink = sink

    def get_child(self, suffix: str) -> "RosoutLogger":
        child = RosoutLogger(f"{self.name}.{suffix}", self._level_name(), self._sink)
        return child

    def _log(self, lvl: str, msg, **kw):
        printed = super()._log(lvl, msg, **kw)
        if printed and self._sink is not None:
            # the caller of debug()/info()/...: _log <- info <- caller
            try:
                frame = sys._getframe(2)
            except ValueError:
                frame = None
            self._sink(_SEVERITY[lvl], self.name, str(msg), frame)
        return printed


def attach(node, logger: Logger, enable: bool = True) -> Logger:
    """Give ``node`` a /rosout writer and return its logger publishing there (or ``logger``
    unchanged when ``enable_rosout=False``)."""
    if not enable:
        return logger
    pub = RosoutPublisher(node)
    with node._lock:
        node.publishers.append(pub)
    node._changed()
    level = next(k for k, v in LEVELS.items() if v == logger.level)
    return RosoutLogger(logger.name, level, pub.log)
