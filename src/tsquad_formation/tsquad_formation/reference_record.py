"""A formation or leader node's record of the references it published (``reference_record``).

Rows of ``tsquad_dynamics.state_record`` (stamp ns, 0, the 12-state reference), one per
publication. ``tsquad launch`` sets it for an unrecorded lock-step flight and reads the records
after the flight instead of taking every vehicle's 50 Hz reference over DDS
(``tsquad_bringup.graph.monitor``; docs/graph.md). No ROS import: the node declares the parameter.
"""
from __future__ import annotations

__all__ = ["HELP", "open_reference_record"]


#: the ``reference_record`` parameter's description (formation_node, leader_node)
HELP = ("if set, append every published reference to this file (tsquad_formation.reference_record: "
        "what tsquad launch measures a flight from)")


def open_reference_record(path: str):
    """The ``StateRecord`` a node appends its references to, or None for an empty path."""
    if not path:
        return None
    from tsquad_dynamics.state_record import StateRecord
    return StateRecord(path)
