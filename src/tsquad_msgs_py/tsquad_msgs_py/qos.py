"""rclpy-named QoS profiles, and their Cyclone DDS translation as rmw_cyclonedds_cpp does it."""
from __future__ import annotations

import enum
from dataclasses import dataclass, replace


class ReliabilityPolicy(enum.IntEnum):
    SYSTEM_DEFAULT = 0
    RELIABLE = 1
    BEST_EFFORT = 2


class DurabilityPolicy(enum.IntEnum):
    SYSTEM_DEFAULT = 0
    TRANSIENT_LOCAL = 1
    VOLATILE = 2


class HistoryPolicy(enum.IntEnum):
    SYSTEM_DEFAULT = 0
    KEEP_LAST = 1
    KEEP_ALL = 2


@dataclass(frozen=True)
class QoSProfile:
    """Same keywords as ``rclpy.qos.QoSProfile`` (the subset tsquad uses)."""
    depth: int = 10
    history: HistoryPolicy = HistoryPolicy.KEEP_LAST
    reliability: ReliabilityPolicy = ReliabilityPolicy.RELIABLE
    durability: DurabilityPolicy = DurabilityPolicy.VOLATILE

    def __post_init__(self):
        if self.history == HistoryPolicy.KEEP_LAST and int(self.depth) < 1:
            raise ValueError(f"QoS depth must be >= 1 for KEEP_LAST, got {self.depth}")

    def replace(self, **kw) -> "QoSProfile":
        return replace(self, **kw)


#: ROS 2 default for topics: reliable, volatile, keep-last 10.
qos_profile_system_default = QoSProfile()
qos_profile_default = QoSProfile()
#: rmw_qos_profile_sensor_data: best effort, volatile, keep-last 5.
qos_profile_sensor_data = QoSProfile(depth=5, reliability=ReliabilityPolicy.BEST_EFFORT)
#: /clock subscription of the time source (rclpy: depth 1, best effort).
qos_profile_clock = QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT)
#: rmw_qos_profile_parameters
qos_profile_parameters = QoSProfile(depth=1000)
#: latched topics (ros_discovery_info, maps...): reliable, transient local, keep-last 1.
qos_profile_latched = QoSProfile(depth=1, durability=DurabilityPolicy.TRANSIENT_LOCAL)


def as_profile(qos) -> QoSProfile:
    """Accept a QoSProfile or an int depth, as rclpy's create_publisher does."""
    if isinstance(qos, QoSProfile):
        return qos
    if isinstance(qos, bool) or not isinstance(qos, int):
        raise TypeError(f"qos_profile must be a QoSProfile or an int depth, got {qos!r}")
    return QoSProfile(depth=qos)


def to_dds(profile: QoSProfile, user_data: bytes | None = None, minimum_separation_ns: int = 0):
    """cyclonedds.core.Qos for an endpoint, as rmw_cyclonedds_cpp builds it; a reader's
    TIME_BASED_FILTER when ``minimum_separation_ns`` > 0 (the /clock readers, clock_stamps)."""
    from cyclonedds.core import Policy, Qos
    from cyclonedds.util import duration

    p = []
    if profile.history == HistoryPolicy.KEEP_ALL:
        p.append(Policy.History.KeepAll)
    else:
        p.append(Policy.History.KeepLast(int(profile.depth)))
    if profile.reliability == ReliabilityPolicy.BEST_EFFORT:
        p.append(Policy.Reliability.BestEffort)
    else:
        p.append(Policy.Reliability.Reliable(duration(seconds=1)))
    if profile.durability == DurabilityPolicy.TRANSIENT_LOCAL:
        p.append(Policy.Durability.TransientLocal)
    else:
        p.append(Policy.Durability.Volatile)
    # ROS 2 uses plain CDR (XCDR1) on the wire
    p.append(Policy.DataRepresentation(use_cdrv0_representation=True))
    if user_data:
        p.append(Policy.Userdata(user_data))
    if minimum_separation_ns > 0:
        p.append(Policy.TimeBasedFilter(int(minimum_separation_ns)))
    return Qos(*p)


def from_dds(qos) -> QoSProfile:
    """Best-effort reverse mapping of a discovered endpoint's Qos (for topic echo / info)."""
    from cyclonedds.core import Policy

    rel, dur, depth, hist = ReliabilityPolicy.RELIABLE, DurabilityPolicy.VOLATILE, 10, HistoryPolicy.KEEP_LAST
    for pol in qos:
        if isinstance(pol, type(Policy.Reliability.BestEffort)) or pol == Policy.Reliability.BestEffort:
            rel = ReliabilityPolicy.BEST_EFFORT
        elif pol == Policy.Durability.TransientLocal:
            dur = DurabilityPolicy.TRANSIENT_LOCAL
        elif isinstance(pol, Policy.History.KeepLast):
            depth = pol.depth
        elif pol == Policy.History.KeepAll:
            hist = HistoryPolicy.KEEP_ALL
    return QoSProfile(depth=depth, history=hist, reliability=rel, durability=dur)
