"""Source timestamps of ``/clock`` that let each reader keep only the ticks its timers need.

A node on sim time wakes for every ``/clock`` sample (100 Hz here), although a 50 Hz formation node
acts on every other one and the 10 Hz markers node on every tenth. On this machine a wake-up
costs more than the work it brings (docs/performance.md, "What a message costs"), so those
wake-ups were most of such a node's CPU.

DDS has a reader QoS for this: TIME_BASED_FILTER (``minimum_separation``). Cyclone DDS applies
it in its receive path, before the sample is stored, so a refused sample wakes no one: it drops
a sample whose *source timestamp* is less than ``minimum_separation`` after the last one it
kept. The source timestamp is the writer's to choose. Our clock node (``tsquad_bringup``)
writes tick ``t`` with

    stamp(t) = anchor + sum_L w_L * floor(t / L),      L in LEVELS_NS, w_L = weights()[L]

a staircase that climbs by at least ``w_L`` exactly when ``t`` crosses a multiple of ``L`` and,
inside one ``L`` window, by less than ``w_L``: a reader with ``minimum_separation = w_L`` keeps
the first tick at or after every multiple of ``L`` and no other tick (more only when a coarser
level that ``L`` does not divide is crossed: a harmless extra wake-up). A timer whose period and
deadlines are multiples of ``L`` fires on exactly the ticks it fired on before.

The weights are nanoseconds and small (tens), so a ``/clock`` from anyone else (rclpy, a
simulator, a bag), stamped with the wall time, is never filtered: its samples are microseconds
apart at the least. ``anchor`` is the clock node's wall time at its start, so a restarted clock
stamps after the one before it.
"""
from __future__ import annotations

import math

#: the sim-time periods a reader can subsample /clock to, ns (100, 50, 20, 10 Hz)
LEVELS_NS = (10_000_000, 20_000_000, 50_000_000, 100_000_000)


def weights(levels=LEVELS_NS) -> dict[int, int]:
    """``w_L`` per level, ns: 1 plus the most the finer levels can climb inside one ``L`` window,
    so that a climb of ``w_L`` means an ``L`` boundary was crossed."""
    w: dict[int, int] = {}
    for L in sorted(levels):
        w[L] = 1 + sum(wl * math.ceil(L / lv) for lv, wl in w.items())
    return w


_W = weights()


def source_stamp(anchor_ns: int, t_ns: int) -> int:
    """Source timestamp (ns) of the /clock sample at sim time ``t_ns`` (see module doc)."""
    return int(anchor_ns) + sum(w * (int(t_ns) // L) for L, w in _W.items())


def separation_ns(timers) -> int:
    """``minimum_separation`` (ns) for a /clock reader whose node reads the time only in timers
    ``timers``: ``(period_ns, next_deadline_ns)`` pairs of its sim-time timers. The coarsest level
    that divides every period and every deadline; 0 (keep every tick) when none does or when
    there is no timer."""
    timers = list(timers)
    if not timers:
        return 0
    for L in sorted(_W, reverse=True):
        if all(p % L == 0 and d % L == 0 for p, d in timers):
            return _W[L]
    return 0
