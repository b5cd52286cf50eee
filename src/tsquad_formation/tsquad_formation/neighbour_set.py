"""Which neighbours' fast poses a follower listens to: the ones that can reach its repulsion range.

The offset law (docs/readings.md §5, eq. 5.28) adds a repulsion only from followers closer than
r* = min(d, D) (d the spacing, D the sensing range ≥ d): a neighbour farther away adds an exact
0.0 to the force sum. So a follower needs the 50 Hz poses of the followers that are, or may soon
be, within r*, plus the leader — not of all n − 1 (issue 13: the formation inputs grew as n²,
≈ 11,000 messages/s at 16 vehicles). ``formation_node`` keeps a subscription to ``/quadK/pose``
for every follower k in the *kept set* and learns where the others are from a low-rate fleet
summary (``markers_node``'s ``/fleet/poses``, tf2_msgs/TFMessage, 10 Hz, one transform per
vehicle); this class decides the kept set from those positions, with hysteresis:

* k enters when |p_k − p_i| ≤ r* + m (``margin_m``, default 1 m),
* k leaves when |p_k − p_i| > r* + 2m,
* a follower with no known position is kept (unknown means near, never far).

Exactness: the law's result with the kept set equals the all-neighbours result whenever no
follower outside it is within r*, bitwise (``tests/formation/test_neighbour_set.py``). That holds
if no pair closes the margin m between two summaries plus the time a new subscription takes to
deliver: with a summary every 0.1 s, ≤ 0.2 s old, and ~0.1 s to match a new reader and get its
first pose, m = 1 m covers relative speeds |v_i − v_k| up to ~2.5 m/s. Each summary also checks
the invariant: a follower outside the kept set found within r* is counted in ``violations`` (the
node warns) and kept at once. Without a summary for a while the node keeps every neighbour
(``keep_all``), the behaviour before this module.

Positions are sequences of at least three floats in m (x, y, z; a (3,) array or a tuple); only
distances are compared, so the yaw component of eq. 5.13 (when used) can only make a pair farther
apart, never nearer.
"""
from __future__ import annotations

import math
from typing import Iterable, Mapping, Sequence

__all__ = ["DEFAULT_MARGIN_M", "repulsion_reach", "NeighbourSet", "positions_from_transforms"]


#: default hysteresis margin m (see module doc), m
DEFAULT_MARGIN_M = 1.0


def repulsion_reach(spacing: float, sensing_range: float) -> float:
    """r* = min(d, D), m: beyond it a neighbour adds nothing to the law (eq. 5.28 and the sensing range)."""
    return float(min(spacing, sensing_range))


class NeighbourSet:
    """The kept set of one follower (module doc).

    ``candidates``: the other followers' numbers; ``margin_m``: m; ``own`` and ``positions``
    ({k: (3,)}, e.g. the scenario's start positions) give the first kept set, or every candidate
    when ``positions`` is None. ``update`` returns the (added, removed) numbers to subscribe to and
    unsubscribe from; ``kept`` is the current set, ``violations`` the count of invariant breaks.
    """

    def __init__(self, candidates: Iterable[int], reach_m: float, margin_m: float = DEFAULT_MARGIN_M,
                 own=None, positions: Mapping[int, Sequence[float]] | None = None):
        if not margin_m > 0:
            raise ValueError(f"margin_m must be > 0, got {margin_m!r}")
        self.candidates = list(dict.fromkeys(int(k) for k in candidates))
        self.margin = float(margin_m)
        self.reach = float(reach_m)
        self.kept: set[int] = set(self.candidates)
        self.violations = 0
        if positions is not None and own is not None:
            self.kept = {k for k in self.candidates
                         if k not in positions or self._dist(own, positions[k]) <= self.reach + self.margin}

    @staticmethod
    def _dist(a, b) -> float:
        """|a − b| over the first three components, in float arithmetic (the numpy form,
        ``sqrt(((a − b)**2).sum())``, sums three terms in the same order: the same bits)."""
        dx, dy, dz = float(a[0]) - float(b[0]), float(a[1]) - float(b[1]), float(a[2]) - float(b[2])
        return math.sqrt(dx * dx + dy * dy + dz * dz)

    def update(self, own, positions: Mapping[int, Sequence[float]], reach_m: float | None = None):
        """New kept set from this follower's position ``own`` (3,) and the others' ``positions``
        ({k: (3,)}, m); ``reach_m`` r* when the shape changed in flight. -> (added, removed), sorted."""
        if reach_m is not None:
            self.reach = float(reach_m)
        enter, leave = self.reach + self.margin, self.reach + 2.0 * self.margin
        added, removed = [], []
        for k in self.candidates:
            p = positions.get(k)
            if p is None:
                if k not in self.kept:
                    added.append(k)            # unknown: treat as near
                continue
            r = self._dist(own, p)
            if k in self.kept:
                if r > leave:
                    removed.append(k)
            elif r <= enter:
                if r <= self.reach:
                    self.violations += 1       # it came within range while not listened to
                added.append(k)
        self.kept.update(added)
        self.kept.difference_update(removed)
        return sorted(added), sorted(removed)

    def keep_all(self) -> list[int]:
        """Keep every candidate (no summary to select with); -> the added numbers."""
        added = sorted(k for k in self.candidates if k not in self.kept)
        self.kept.update(added)
        return added


def positions_from_transforms(transforms, prefix: str = "quad") -> dict[int, tuple]:
    """{k: (x, y, z) translation, m} of a TFMessage's transforms whose ``child_frame_id`` is ``<prefix>k/base_link``
    (the fleet summary; other frames are ignored). Duck-typed: any objects with ``child_frame_id`` and
    ``transform.translation.{x,y,z}``."""
    out = {}
    p = prefix.strip("/")
    for t in transforms:
        head = t.child_frame_id.split("/", 1)[0]
        if head.startswith(p) and head[len(p):].isdigit():
            tr = t.transform.translation
            x, y, z = float(tr.x), float(tr.y), float(tr.z)
            if math.isfinite(x) and math.isfinite(y) and math.isfinite(z):
                out[int(head[len(p):])] = (x, y, z)
    return out
