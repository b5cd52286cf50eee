"""A formation or leader node's record of the references it published (``reference_record``).

Rows of ``tsquad_dynamics.state_record`` (stamp ns, 0, the 12-state reference), one per
publication. ``tsquad launch`` sets it for an unrecorded lock-step flight and reads the records
after the flight instead of taking every vehicle's 50 Hz reference over DDS
(``tsquad_bringup.graph_monitor``; docs/graph.md).
"""
from __future__ import annotations

from tsquad_msgs_py.nodekit import declare


def reference_record(node):
    """Declare ``reference_record`` on ``node``; its ``StateRecord`` when set, else None."""
    path = declare(node, "reference_record", "", "if set, append every published reference to this file "
                   "(tsquad_formation.reference_record: what tsquad launch measures a flight from)")
    if not path:
        return None
    from tsquad_dynamics.state_record import StateRecord
    return StateRecord(path)
