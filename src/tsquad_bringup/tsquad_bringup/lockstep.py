"""Who the lock-step clock waits for (no ROS): the vehicles answering each step, minus the silent ones.

``clock_node`` publishes step t only after every *active* topic answered the previous step (a
command stamped ≥ that step). A topic that has not answered after ``lockstep_timeout_s`` of wall
time is dropped from the active set (the step is counted late and the rest of the fleet flies
on), and is re-added as soon as it answers a step this clock published again (stamp ≥ the
previous step), so a vehicle that died, froze or was restarted neither stalls the fleet nor
stays out of lock-step once it is back.
"""
from __future__ import annotations


class LockstepSet:
    def __init__(self, topics):
        self.topics = list(topics)
        self.answered = {t: -1 for t in self.topics}
        self.active = set(self.topics)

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
        """Re-add the dropped topics that answered a step ≥ ``prev_t_ns``; returns them."""
        back = sorted(t for t in self.topics if t not in self.active and self.answered[t] >= prev_t_ns)
        self.active.update(back)
        return back

    @property
    def dropped(self) -> list[str]:
        return sorted(set(self.topics) - self.active)
