"""ROS time for the standalone runtime: ``Time``/``Duration``/``Clock`` as in rclpy.

ROS_TIME is the wall clock unless sim time is active, in which case it is the
last ``/clock`` (rosgraph_msgs/Clock) received (0 until the first one arrives).
"""
from __future__ import annotations

import enum
import threading
import time as _time


class ClockType(enum.IntEnum):
    UNINITIALIZED = 0
    ROS_TIME = 1
    SYSTEM_TIME = 2
    STEADY_TIME = 3


class Duration:
    def __init__(self, *, seconds: float = 0, nanoseconds: int = 0):
        self.nanoseconds = int(round(seconds * 1e9)) + int(nanoseconds)

    def to_msg(self):
        from .msg import Duration as DurationMsg
        sec, nsec = divmod(self.nanoseconds, 1_000_000_000)
        return DurationMsg(sec=int(sec), nanosec=int(nsec))

    @classmethod
    def from_msg(cls, msg) -> "Duration":
        return cls(nanoseconds=msg.sec * 1_000_000_000 + msg.nanosec)

    def __eq__(self, o):
        return isinstance(o, Duration) and o.nanoseconds == self.nanoseconds

    def __lt__(self, o):
        return self.nanoseconds < o.nanoseconds

    def __repr__(self):
        return f"Duration(nanoseconds={self.nanoseconds})"


class Time:
    def __init__(self, *, seconds: float = 0, nanoseconds: int = 0, clock_type: ClockType = ClockType.SYSTEM_TIME):
        self.nanoseconds = int(round(seconds * 1e9)) + int(nanoseconds)
        self.clock_type = clock_type

    def seconds_nanoseconds(self) -> tuple[int, int]:
        return divmod(self.nanoseconds, 1_000_000_000)

    def to_msg(self):
        from .msg import Time as TimeMsg
        sec, nsec = self.seconds_nanoseconds()
        return TimeMsg(sec=int(sec), nanosec=int(nsec))

    @classmethod
    def from_msg(cls, msg, clock_type: ClockType = ClockType.ROS_TIME) -> "Time":
        return cls(nanoseconds=msg.sec * 1_000_000_000 + msg.nanosec, clock_type=clock_type)

    def __add__(self, d: Duration) -> "Time":
        return Time(nanoseconds=self.nanoseconds + d.nanoseconds, clock_type=self.clock_type)

    def __sub__(self, o):
        if isinstance(o, Time):
            return Duration(nanoseconds=self.nanoseconds - o.nanoseconds)
        return Time(nanoseconds=self.nanoseconds - o.nanoseconds, clock_type=self.clock_type)

    def __eq__(self, o):
        return isinstance(o, Time) and o.nanoseconds == self.nanoseconds

    def __lt__(self, o):
        return self.nanoseconds < o.nanoseconds

    def __le__(self, o):
        return self.nanoseconds <= o.nanoseconds

    def __repr__(self):
        return f"Time(nanoseconds={self.nanoseconds}, clock_type={self.clock_type.name})"


class Clock:
    def __init__(self, *, clock_type: ClockType = ClockType.SYSTEM_TIME):
        self.clock_type = clock_type
        self._sim_active = False
        self._sim_ns = 0
        self._cond = threading.Condition()
        self._jump_callbacks: list = []

    @property
    def ros_time_is_active(self) -> bool:
        return self._sim_active

    def now_ns(self) -> int:
        if self.clock_type == ClockType.STEADY_TIME:
            return _time.monotonic_ns()
        if self.clock_type == ClockType.ROS_TIME and self._sim_active:
            return self._sim_ns
        return _time.time_ns()

    def now(self) -> Time:
        return Time(nanoseconds=self.now_ns(), clock_type=self.clock_type)

    # sim time control (the node's time source calls these)
    def _set_ros_time_override_active(self, active: bool):
        with self._cond:
            self._sim_active = bool(active) and self.clock_type == ClockType.ROS_TIME
            self._cond.notify_all()

    def _set_sim_time(self, ns: int):
        with self._cond:
            self._sim_ns = int(ns)
            self._cond.notify_all()
        if self._jump_callbacks:
            for cb in list(self._jump_callbacks):
                cb(ns)

    def wait_until_ns(self, target_ns: int, timeout_sec: float | None = None) -> bool:
        """Block until now_ns() >= target (works for sim time too); False on timeout."""
        deadline = None if timeout_sec is None else _time.monotonic() + timeout_sec
        while self.now_ns() < target_ns:
            if self._sim_active:
                with self._cond:
                    left = None if deadline is None else deadline - _time.monotonic()
                    if left is not None and left <= 0:
                        return False
                    self._cond.wait(timeout=0.05 if left is None else min(left, 0.05))
            else:
                left = (target_ns - self.now_ns()) / 1e9
                if deadline is not None:
                    left = min(left, deadline - _time.monotonic())
                    if left <= 0:
                        return self.now_ns() >= target_ns
                _time.sleep(max(left, 0))
        return True
