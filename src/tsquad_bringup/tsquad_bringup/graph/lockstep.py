"""Who the lock-step clock waits for (no ROS): the vehicles answering each step, minus the silent ones.

``clock_node`` publishes step t only after every *active* topic answered the previous step (a
command stamped ≥ that step). A topic that has not answered after ``lockstep_timeout_s`` of wall
time is dropped from the active set (the step is counted late and the rest of the fleet flies
on), and is re-added once it has answered ``READMIT_STEPS`` steps in a row again, so a vehicle
that died, froze or was restarted neither stalls the fleet nor stays out of lock-step once it is
back — and a controller that only answers now and then (its 20 Hz watchdog, when its plant is
gone) is not re-added to stall the next step for a whole timeout.

A topic may answer more slowly than the step: the formation and leader references (50 Hz against
the 100 Hz step) are waited for at their own period P, and the rule is phase-free: at step t the clock
waits for a sample stamped ≥ t − (P − step), so a node whose ticks fall on odd steps (restarted
mid-flight) is waited for as one on even steps is. With them in the lock-step, every input a node
reads at its tick was published before the /clock step that starts it, however slow a process is
(docs/performance.md, "Lock-step determinism").

After a hold (the launcher applying a fault or waiting for a respawned node to match its peers)
the topics dropped before it are waited for again from the next step (``readmit_all``): the
launcher has just changed the fleet, and what is alive must answer on its step, whatever the wall
time its first answer takes; a topic still silent is dropped again after one timeout.
"""
from __future__ import annotations

#: consecutive steps a dropped topic must answer before the clock waits for it again
READMIT_STEPS = 3


class LockstepSet:
    """``topics``: those that answer every step; ``periodic``: {topic: its period} of those that
    answer every ``period`` (a whole multiple of ``step``; same units as the stamps)."""

    def __init__(self, topics, periodic=None, step: int = 0):
        periodic = dict(periodic or {})
        self.topics = list(topics) + [t for t in periodic if t not in topics]
        #: how far back the answer to a step may be stamped: 0 for every-step topics
        self.slack = {t: max(0, int(periodic[t]) - int(step)) if t in periodic else 0 for t in self.topics}
        # a periodic node's timer first fires one period after t = 0: count t = 0 as answered, or
        # the step before that first tick would wait for it
        self.answered = {t: 0 if self.slack[t] else -1 for t in self.topics}
        self.active = set(self.topics)
        self.streak = {t: 0 for t in self.topics}

    def answer(self, topic: str, stamp_ns: int) -> None:
        if stamp_ns > self.answered.get(topic, -1):
            self.answered[topic] = stamp_ns

    def _answered(self, topic: str, t_ns: int) -> bool:
        return self.answered[topic] >= t_ns - self.slack[topic]

    def waiting_for(self, t_ns: int) -> list[str]:
        """Active topics that have not answered step ``t_ns`` yet (sorted)."""
        return sorted(t for t in self.active if not self._answered(t, t_ns))

    def drop_late(self, t_ns: int) -> list[str]:
        """Drop the active topics that have not answered step ``t_ns``; returns them."""
        late = self.waiting_for(t_ns)
        self.active.difference_update(late)
        return late

    def readmit(self, prev_t_ns: int) -> list[str]:
        """Called once per step with the step before: count the dropped topics' answers to it and
        re-add those that answered ``READMIT_STEPS`` steps in a row; returns them."""
        back = []
        for t in self.topics:
            if t in self.active:
                continue
            self.streak[t] = self.streak[t] + 1 if self._answered(t, prev_t_ns) else 0
            if self.streak[t] >= READMIT_STEPS:
                self.streak[t] = 0
                back.append(t)
        self.active.update(back)
        return sorted(back)

    def readmit_all(self, topics) -> list[str]:
        """Wait for ``topics`` again if they are dropped (the step after a hold); returns those re-added."""
        back = sorted(t for t in topics if t not in self.active)
        self.active.update(back)
        for t in back:
            self.streak[t] = 0
        return back

    @property
    def dropped(self) -> list[str]:
        return sorted(set(self.topics) - self.active)
