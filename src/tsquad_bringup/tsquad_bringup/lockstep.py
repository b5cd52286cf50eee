"""Who the lock-step clock waits for (no ROS): the vehicles answering each step, minus the silent ones.

``clock_node`` publishes step t only after every *active* topic answered the previous step (a
command stamped ≥ that step). A topic that has not answered after ``lockstep_timeout_s`` of wall
time is dropped from the active set (the step is counted late and the rest of the fleet flies
on), and is re-added once it has answered ``READMIT_STEPS`` steps in a row again, so a vehicle
that died, froze or was restarted neither stalls the fleet nor stays out of lock-step once it is
back — and a controller that only answers now and then (its 20 Hz watchdog, when its plant is
gone) is not re-added to stall the next step for a whole timeout.

After a hold (the launcher applying a fault or waiting for a respawned node to match its peers)
the topics dropped before it are waited for again from the next step (``readmit_all``): the
launcher has just changed the fleet, and what is alive must answer on its step, whatever the wall
time its first answer takes; a topic still silent is dropped again after one timeout.
"""
from __future__ import annotations


#: consecutive steps a dropped topic must answer before the clock waits for it again
READMIT_STEPS = 3


class LockstepSet:
    def __init__(self, topics):
        self.topics = list(topics)
        self.answered = {t: -1 for t in self.topics}
        self.active = set(self.topics)
        self.streak = {t: 0 for t in self.topics}

    def answer(self, topic: str, stamp_ns: int) -> None:
        if stamp_ns > self.answered.get(topic, -1):
            self.answered[topic] = stamp_ns

    def waiting_for(self, t_ns: int) -> list[str]:
        """Active topics that have not answered step ``t_ns`` yet (sorted)."""
        return sorted(t for t in self.active if self.answered[t] < t_ns)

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
            self.streak[t] = self.streak[t] + 1 if self.answered[t] >= prev_t_ns else 0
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
