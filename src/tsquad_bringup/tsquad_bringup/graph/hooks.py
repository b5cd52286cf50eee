"""What the graph run asks of the hosts and of the fault supervisor: the two hook objects a
``Flight`` carries (``Flight.net``, ``Flight.supervisor``).

The graph run never imports ``net`` or ``faults`` (``scripts/check_layers.py``): the launcher
(``tsquad_bringup.launcher``) makes a ``net.hosts.NetSession`` and a ``faults.supervisor.Supervisor``
and hands them over; the stages (``graph.stages``, ``graph.collect``) call only what is listed here.
"""
from __future__ import annotations

from typing import Protocol


class Hosts(Protocol):
    """Where the nodes run and on which clock (``net.hosts.NetSession``; docs/network.md)."""

    #: every node on its own wall clock (no lock-step /clock; the hosts fly the flight)
    wall: bool

    def argv(self, spec) -> list[str]:
        """The command line of the node process ``spec`` (``fleet.NodeSpec``) on its host."""

    def env(self, spec, base: dict) -> dict:
        """The environment of the node process ``spec`` on its host, from ``base``."""

    def fly(self) -> int:
        """The wall-clock flight stage (``wall`` only): an exit code."""

    def result(self, monitor):
        """The wall-clock flight's ground truth (``wall`` only): a ``fleet_sim.SimResult``."""

    def metrics(self, result) -> dict:
        """The hosts' entries of metrics.json (``network``, ``partitions``; {} on the lock-step clock)."""


class Supervision(Protocol):
    """Faults, respawns and crashes during the flight (``faults.supervisor.Supervisor``; docs/faults.md)."""

    restarts: dict
    crashes: list

    def pause_times(self) -> list[float]:
        """Sim times (s) the lock-step clock holds at until the launcher says it may go on."""

    def poll(self, t_sim: float, clock=None) -> int | None:
        """Apply due faults, respawn, classify exits; an exit code when the flight must end."""

    def write_pids(self) -> None:
        """``logs/pids.json`` and ``logs/pids_history.json``."""

    def metrics(self, graph, offline) -> dict:
        """The fault entries of metrics.json (``faults``, ``restarts``, ``crashes``, ...)."""

    def table(self, metrics: dict) -> str:
        """What ``tsquad launch`` prints about the faults ("" without faults)."""
