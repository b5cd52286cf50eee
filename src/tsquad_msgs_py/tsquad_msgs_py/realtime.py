"""Real-time scheduling for the control chain: SCHED_FIFO for a node process's threads.

On a machine where every node process wakes at every 10 ms step, the control loop (plant ->
odometry -> controller -> command -> plant) waits behind whichever processes the scheduler runs
first; at 4 vehicles one process per node on 2 cores that put p99 latency at 5.7-6.6 ms. The
plant and the controller therefore ask for SCHED_FIFO, as ros2_control's controller_manager does
for its update loop (its ``thread_priority``, 50 by default): a woken control-chain thread then
runs before any normal-priority thread, and p99 fell to 0.9-1.1 ms (docs/runtime.md, "Real-time
priority"). Linux keeps 5 % of each second for normal threads whatever FIFO threads do
(``/proc/sys/kernel/sched_rt_runtime_us``).

No ROS import: plain functions over ``os``.
"""
from __future__ import annotations

import os
import threading

#: the range Linux gives SCHED_FIFO (``sched_get_priority_min/max``)
MIN_PRIORITY, MAX_PRIORITY = 1, 99


def fifo_available() -> bool:
    """Whether this OS has SCHED_FIFO (Linux and most Unixes; not Windows or macOS' Python)."""
    return hasattr(os, "sched_setscheduler") and hasattr(os, "SCHED_FIFO")


def _other_threads() -> list[int]:
    """The ids of this process's threads but the calling one (``/proc/self/task``; none without /proc)."""
    me = threading.get_native_id()
    try:
        return sorted(tid for tid in map(int, os.listdir("/proc/self/task")) if tid != me)
    except OSError:
        return []


def set_fifo(priority: int) -> str | None:
    """Put every thread of this process under SCHED_FIFO at ``priority`` (1-99).

    Every thread, not only the caller: a sample reaches a node through the DDS library's receive
    thread before its callback runs on the spinning one, and a receive thread left at normal
    priority kept p99 latency at 5.1 ms where all threads under FIFO gave 0.9-1.1 ms (docs/runtime.md).
    Threads started afterwards inherit it from their creator. Returns ``None`` when done, else why
    not, in words a user can act on (the threads keep their scheduling)."""
    if not MIN_PRIORITY <= int(priority) <= MAX_PRIORITY:
        raise ValueError(f"priority: must be {MIN_PRIORITY}-{MAX_PRIORITY}, got {priority!r}")
    if not fifo_available():
        return "SCHED_FIFO is not available on this OS"
    param = os.sched_param(int(priority))
    try:
        os.sched_setscheduler(0, os.SCHED_FIFO, param)       # the caller first: its refusal is the answer
        for tid in _other_threads():
            try:
                os.sched_setscheduler(tid, os.SCHED_FIFO, param)
            except ProcessLookupError:                        # a thread that ended meanwhile
                pass
    except PermissionError:
        return ("SCHED_FIFO not permitted: run as root or with CAP_SYS_NICE, or give this user real-time "
                f"priorities (an rtprio limit >= {int(priority)}, e.g. in /etc/security/limits.conf)")
    except OSError as exc:
        return f"SCHED_FIFO refused: {exc}"
    return None


def current_policy(tid: int = 0) -> str:
    """The scheduling policy of thread ``tid`` (0: the calling one) as a name: ``fifo``, ``rr``,
    ``other``, ``batch``, ``idle`` or ``unknown``."""
    if not hasattr(os, "sched_getscheduler"):
        return "unknown"
    names = {getattr(os, f"SCHED_{n.upper()}", None): n for n in ("fifo", "rr", "other", "batch", "idle")}
    return names.get(os.sched_getscheduler(tid), "unknown")
