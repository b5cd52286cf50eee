"""Fault events in node logs (no ROS): one line per reaction, stamped with the node's (sim) time.

A node that reacts to a fault — a follower dropping a silent neighbour, a plant entering its
failsafe, the clock dropping a vehicle from lock-step — logs ``event(t_ns, kind, subject, text)``;
``tsquad launch`` reads them back from ``logs/*.log`` (``parse_events``) to measure when the fleet
reacted (``faults[].detected_s`` in metrics.json). Log timestamps are wall time; this one is the
node clock's, so it lines up with the flight.
"""
from __future__ import annotations

import re

_EVENT = re.compile(r"event t=(?P<t>-?\d+\.\d+) (?P<kind>[a-z_]+) (?P<subject>\S+)(?: (?P<text>.*))?$")


def event(t_ns: int, kind: str, subject: str, text: str = "") -> str:
    """The log text of one event (``kind``: a lower_case word; ``subject``: whom it is about)."""
    return f"event t={t_ns / 1e9:.3f} {kind} {subject}" + (f" {text}" if text else "")


def parse_events(log_text: str, source: str = "") -> list[dict]:
    """Every event of a log: [{t_s, kind, subject, text, source}], in log order."""
    out = []
    for line in log_text.splitlines():
        i = line.find("event t=")
        if i < 0:
            continue
        m = _EVENT.match(line[i:].rstrip())
        if m:
            out.append({"t_s": float(m["t"]), "kind": m["kind"], "subject": m["subject"],
                        "text": m["text"] or "", "source": source})
    return out
